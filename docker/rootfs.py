"""Assemble the runtime image's root filesystem from the base image: only what the service runs on.

Run in the Dockerfile's rootfs stage, with the base image's Python, after the virtualenv was copied in:

    python3 docker/rootfs.py /rootfs /opt/unigrasp

It copies, with their owners and modes, and every symlink on the way (``/lib -> usr/lib``, ``python3 ->
python3.11``, ``libx.so.1 -> libx.so.1.2``):

- the Python interpreter and its standard library, less the parts for developing rather than running
  (ensurepip, idlelib, lib2to3, tkinter, turtledemo, the test suite, the static library in config-*) and the
  base's own site-packages (pip); without its bytecode, which the runtime stage writes for the modules the
  server imports (as for the virtualenv: slim_venv.py);
- the virtualenv (``/opt/unigrasp``) as it is;
- a shell and the few tools the Dockerfile's runtime stage, Kubernetes' preStop hook and an operator's
  ``exec`` need (``sh``, ``env``, ``mkdir``, ``chown``, ``sleep``, ``ls``, ``cat``);
- every shared library those executables and the virtualenv's shared objects load (``ldd``, transitively; the
  dynamic loader included);
- the system files a process reads: users and groups, the name-service and loader configuration, the CA
  certificates and OpenSSL's configuration, the OS release, the C.UTF-8 locale, Python's Debian
  configuration;
- empty ``/tmp`` and ``/var/tmp`` (sticky, world-writable), ``/dev``, ``/proc``, ``/sys``, ``/run``;
- dpkg's status entries of the packages whose files it took (``/var/lib/dpkg/status``), so that image scanners
  still see what is inside.

Not copied: apt, dpkg, perl, coreutils but those tools, documentation, man pages, translations, caches, logs.
Prints what it took.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

# developing, not running; site-packages is the base's own (pip), the service runs from its virtualenv
STDLIB_DROP = {"ensurepip", "idlelib", "lib2to3", "tkinter", "turtledemo", "test", "site-packages", "dist-packages",
               f"config-{sys.version_info[0]}.{sys.version_info[1]}-x86_64-linux-gnu"}
# sh for RUN, env for a clean environment, mkdir and chown for the runtime stage, sleep for Kubernetes' preStop
# hook (docker/k8s/deployment.yaml), ls and cat for someone who execs into a container
TOOLS = ("sh", "env", "mkdir", "chown", "sleep", "ls", "cat")
SYSTEM = (
    "/etc/passwd", "/etc/group", "/etc/nsswitch.conf", "/etc/host.conf", "/etc/hosts", "/etc/ld.so.cache",
    "/etc/ld.so.conf", "/etc/ld.so.conf.d", "/etc/ssl", "/usr/lib/ssl", "/usr/share/ca-certificates",
    "/etc/os-release", "/usr/lib/os-release", "/etc/debian_version", "/usr/lib/locale/C.utf8",
    "/usr/lib/locale/C.UTF-8", "/etc/python3", "/etc/python3.11", "/etc/mime.types",
)
EMPTY = {"/tmp": 0o1777, "/var/tmp": 0o1777, "/dev": 0o755, "/proc": 0o555, "/sys": 0o555, "/run": 0o755}
LDD_LINE = re.compile(r"(?:=>\s*)?(/\S+)\s+\(0x")


class Rootfs:
    def __init__(self, dest: Path) -> None:
        self.dest = dest
        self.seen: set[str] = set()
        self.elf: list[str] = []
        self.bytes = 0

    def _mkdirs(self, real_dir: str) -> None:
        """DEST/real_dir and its parents, with the source's owner and mode (real_dir has no symlinks)."""
        parts = Path(real_dir).parts
        for i in range(2, len(parts) + 1):
            src = os.path.join(*parts[:i])
            dst = self.dest / src.lstrip("/")
            if not dst.is_dir():
                dst.mkdir()
                st = os.stat(src)
                os.chown(dst, st.st_uid, st.st_gid)
                os.chmod(dst, st.st_mode & 0o7777)

    def _link(self, at: str, target: str) -> None:
        self._mkdirs(os.path.dirname(at))
        dst = self.dest / at.lstrip("/")
        if not dst.is_symlink():
            os.symlink(target, dst)

    def _links_along(self, path: str) -> str:
        """The real path of the folder ``path``; the symlinks on the way are recreated."""
        cur = "/"
        for comp in Path(path).parts[1:]:
            cand = os.path.join(os.path.realpath(cur), comp)
            if os.path.islink(cand):
                self.add(cand)
            cur = os.path.join(cur, comp)
        return os.path.realpath(path)

    def add(self, path: str) -> None:
        """One file, symlink (and what it points at) or folder (itself, not its contents)."""
        path = os.path.abspath(path)
        if path in self.seen or not os.path.lexists(path):
            return
        self.seen.add(path)
        here = os.path.join(self._links_along(os.path.dirname(path)), os.path.basename(path))
        if os.path.islink(here):
            target = os.readlink(here)
            self._link(here, target)
            self.add(target if os.path.isabs(target) else os.path.join(os.path.dirname(here), target))
        elif os.path.isdir(here):
            self._mkdirs(here)
        elif here not in self.seen or here == path:
            self.seen.add(here)
            self._mkdirs(os.path.dirname(here))
            dst = self.dest / here.lstrip("/")
            shutil.copy2(here, dst, follow_symlinks=False)
            st = os.stat(here)
            os.chown(dst, st.st_uid, st.st_gid)
            self.bytes += st.st_size
            with open(here, "rb") as f:
                if f.read(4) == b"\x7fELF":
                    self.elf.append(here)

    def tree(self, root: str, drop: set[str] | None = None, bytecode: bool = True) -> None:
        if not os.path.lexists(root):
            return
        self.add(root)
        real = os.path.realpath(root)
        for folder, dirs, files in os.walk(real):
            if folder == real and drop:
                dirs[:] = [d for d in dirs if d not in drop]
            if not bytecode:
                dirs[:] = [d for d in dirs if d != "__pycache__"]
            self.add(folder)
            for name in sorted(dirs + files):
                p = os.path.join(folder, name)
                if os.path.islink(p) or not os.path.isdir(p):
                    self.add(p)

    def libraries(self) -> int:
        """Add what the ELF files load, until nothing new comes in; returns how many libraries."""
        done: set[str] = set()
        n = 0
        while batch := [f for f in self.elf if f not in done]:
            done.update(batch)
            for f in batch:
                out = subprocess.run(["ldd", f], capture_output=True, text=True).stdout
                for lib in LDD_LINE.findall(out):
                    if os.path.abspath(lib) not in self.seen:
                        n += 1
                        self.add(lib)
        return n

    def dpkg_status(self) -> int:
        """dpkg's status entries of the packages that own a copied file; how many."""
        info = Path("/var/lib/dpkg/info")
        status = Path("/var/lib/dpkg/status")
        if not info.is_dir() or not status.is_file():
            return 0
        real = {os.path.realpath(p) for p in self.seen}
        owners = set()
        for lst in info.glob("*.list"):
            for line in lst.read_text(errors="replace").splitlines():
                if line and not os.path.isdir(line) and os.path.realpath(line) in real:
                    owners.add(lst.stem.split(":")[0])
                    break
        stanzas = [s for s in status.read_text().split("\n\n") if s.strip()]
        kept = [s for s in stanzas if re.search(r"^Package: (\S+)", s, re.M)
                and re.search(r"^Package: (\S+)", s, re.M).group(1) in owners]  # type: ignore[union-attr]
        out = self.dest / "var/lib/dpkg"
        out.mkdir(parents=True, exist_ok=True)
        (out / "status").write_text("\n\n".join(kept) + "\n")
        return len(kept)


def main(dest: str, app: str) -> None:
    fs = Rootfs(Path(dest))
    fs.dest.mkdir(parents=True, exist_ok=True)
    for top in ("/bin", "/sbin", "/lib", "/lib64"):  # the merged-/usr symlinks, where the base has them
        if os.path.islink(top):
            fs.add(top)
    exe = os.path.realpath(sys.executable)
    for name in {"python3", f"python3.{sys.version_info[1]}", "python"}:
        for d in ("/usr/local/bin", "/usr/bin"):
            fs.add(os.path.join(d, name))
    fs.add(exe)
    paths = sysconfig.get_paths()
    fs.tree(paths["stdlib"], STDLIB_DROP, bytecode=False)
    if not paths["platstdlib"].startswith(paths["stdlib"]):
        fs.tree(paths["platstdlib"], STDLIB_DROP, bytecode=False)
    for tool in TOOLS:
        found = shutil.which(tool)
        if found is None:
            sys.exit(f"rootfs: no {tool} in the base image")
        fs.add(found)
    fs.tree(app)
    for p in SYSTEM:
        if os.path.isdir(p) and not os.path.islink(p):
            fs.tree(p)
        else:
            fs.add(p)
    for home in Path("/home").iterdir():
        fs.tree(str(home))
    libs = fs.libraries()
    for p, mode in EMPTY.items():
        d = fs.dest / p.lstrip("/")
        d.mkdir(parents=True, exist_ok=True)
        os.chmod(d, mode)
    packages = fs.dpkg_status()
    print(f"rootfs: {len(fs.seen)} paths, {fs.bytes / 1048576:.0f} MiB ({libs} shared libraries found by ldd, "
          f"{len(fs.elf)} ELF files; dpkg status of {packages} packages)")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
