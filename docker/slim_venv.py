"""Trim an installed virtualenv for the runtime image (run in the Dockerfile's build stage, with pip still in it).

Each step removes only what a running service never reads, and prints what it saved:

1. **distributions nothing needs**: yourdfpy requires ``trimesh[easy]``, whose extras (embreex, pillow, shapely,
   manifold3d, xxhash, jsonschema, httpx, ...) trimesh imports only when present, for features the service does
   not use (ray casting, textures, 2D paths, booleans; meshes load with ``skip_materials``). What remains is the
   requirement closure of ``unigrasp[redis]`` with that one extra not followed; the rest is uninstalled with pip;
2. the C++ headers, static libraries, CMake files, docs and command-line tools the cmeel wheels (pinocchio, coal,
   boost, eigenpy, assimp) install for building against them, onnxruntime's offline tooling (conversion,
   quantization, transformer optimisers), C/C++/Cython sources and headers and type stubs elsewhere (numpy's,
   pybind11's), and the test suites of third-party packages;
3. identical copies of one shared library in a folder (wheels cannot hold symlinks: ``libx.so``,
   ``libx.so.6``, ``libx.so.6.0.5``) become symlinks to one of them;
4. cmeel shared libraries that no shared object in the venv links (``DT_NEEDED``, transitively): boost's log,
   wave, unit-test, locale, ... libraries ship with every boost wheel, pinocchio and coal link a few of them;
   and onnxruntime's C API library (33 MiB), which its Python binding, a full copy of the runtime, never loads;
5. bytecode: every ``__pycache__`` (pip compiles every module it installs). The Dockerfile's runtime stage then
   imports what the server imports, as root, which writes bytecode for exactly those modules;
6. symbols: ``strip --strip-unneeded`` on every ELF shared object (when ``strip`` is installed), kept only where
   the result still loads: strip mis-lays the segments of some auditwheel-patched libraries (numpy's and scipy's
   OpenBLAS and libgfortran: "ELF load command address/offset not page-aligned"), which keep their symbols.

    python docker/slim_venv.py /opt/unigrasp/venv
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile
from collections import defaultdict
from importlib.metadata import distributions
from pathlib import Path

OWN = ("unigrasp", "service")  # this project's packages: never trimmed
ROOT_REQUIREMENT = ("unigrasp", {"redis"})  # what the image installs: `pip install .[redis]`
NOT_FOLLOWED = {"trimesh": {"easy"}}  # extras a dependency asks for that the service never uses (see step 1)
# model conversion, quantization and transformer graph optimisers, for preparing models: an InferenceSession
# never imports them
ONNXRUNTIME_TOOLING = ("transformers", "quantization", "tools")
# read when building against a package (numpy's and pybind11's headers, Cython declarations) or type-checking
# it, never when running it
BUILD_ONLY = {".h", ".hpp", ".c", ".cc", ".cpp", ".pyx", ".pxd", ".pxi", ".pyi"}
MIN_DEDUPE = 64 * 1024
MIB = 1024 * 1024


def _size(path: Path) -> int:
    if path.is_symlink() or path.is_file():
        return path.lstat().st_size
    return sum(p.lstat().st_size for p in path.rglob("*") if p.is_file() and not p.is_symlink())


def _remove(path: Path) -> int:
    n = _size(path)
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    else:
        path.unlink()
    return n


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


# ---- 1. distributions -------------------------------------------------------------------------------------


def unneeded_distributions(site: Path) -> list[str]:
    """Installed distributions outside the requirement closure of ROOT_REQUIREMENT (pip, setuptools excepted:
    the Dockerfile removes them itself once this script is done)."""
    try:
        from packaging.requirements import Requirement
    except ImportError:  # pip's own copy
        from pip._vendor.packaging.requirements import Requirement  # type: ignore[no-redef]

    installed = {_norm(d.metadata["Name"]): d for d in distributions(path=[str(site)])}
    needed: set[tuple[str, frozenset[str]]] = set()
    todo = [(ROOT_REQUIREMENT[0], frozenset(ROOT_REQUIREMENT[1]))]
    while todo:
        name, extras = todo.pop()
        if (name, extras) in needed or name not in installed:
            continue
        needed.add((name, extras))
        for text in installed[name].requires or []:
            req = Requirement(text)
            if req.marker is None or any(req.marker.evaluate({"extra": e}) for e in (*extras, "")):
                dep = _norm(req.name)
                todo.append((dep, frozenset(set(req.extras) - NOT_FOLLOWED.get(dep, set()))))
    keep = {n for n, _ in needed} | {"pip", "setuptools", "wheel"}
    return sorted(set(installed) - keep)


def drop_distributions(site: Path, names: list[str]) -> int:
    if not names:
        return 0
    before = _size(site)
    subprocess.run([sys.executable, "-m", "pip", "uninstall", "--yes", "--quiet", *names], check=True)
    return before - _size(site)


# ---- 2. build-only files -------------------------------------------------------------------------------------


def trim(site: Path) -> dict[str, int]:
    saved: dict[str, int] = defaultdict(int)
    prefix = site / "cmeel.prefix"
    for rel in ("include", "lib/cmake", "lib/pkgconfig", "share/doc", "share/man", "bin"):
        if (prefix / rel).exists():
            saved["cmeel headers, cmake, docs, tools"] += _remove(prefix / rel)
    for rel in ONNXRUNTIME_TOOLING:
        if (site / "onnxruntime" / rel).is_dir():
            saved["onnxruntime's offline tooling"] += _remove(site / "onnxruntime" / rel)
    for a in list(site.rglob("*.a")):
        saved["static libraries"] += _remove(a)
    for f in [f for f in site.rglob("*") if f.suffix in BUILD_ONLY and f.is_file()]:
        if f.relative_to(site).parts[0] not in OWN:
            saved["C, C++ and Cython sources and headers, type stubs"] += _remove(f)
    for tests in sorted(site.glob("*/**/tests")):
        if tests.is_dir() and tests.relative_to(site).parts[0] not in OWN and tests.exists():
            saved["third-party test suites"] += _remove(tests)
    return saved


# ---- ELF: program headers and DT_NEEDED, read with struct (no binutils needed) -------------------------------


def _elf(data: bytes) -> list[tuple[int, int, int, int, int, int]] | None:
    """(p_type, p_offset, p_vaddr, p_filesz, p_memsz, p_align) of a little-endian ELF64 file; None otherwise."""
    if data[:4] != b"\x7fELF" or data[4] != 2 or data[5] != 1:
        return None
    (phoff,) = struct.unpack_from("<Q", data, 0x20)
    phentsize, phnum = struct.unpack_from("<HH", data, 0x36)
    out = []
    for i in range(phnum):
        p_type, _flags, off, vaddr, _paddr, filesz, memsz, align = struct.unpack_from(
            "<IIQQQQQQ", data, phoff + i * phentsize)
        out.append((p_type, off, vaddr, filesz, memsz, align))
    return out


def _loadable(data: bytes) -> bool:
    """What the dynamic loader checks first: every PT_LOAD segment's address and offset agree modulo its
    alignment (glibc: "ELF load command address/offset not page-aligned")."""
    ph = _elf(data)
    return ph is not None and all(
        align <= 1 or (vaddr - off) % align == 0 for t, off, vaddr, _fs, _ms, align in ph if t == 1)


def needed(data: bytes) -> list[str]:
    """The DT_NEEDED names of an ELF64 shared object."""
    ph = _elf(data)
    if ph is None:
        return []

    def at(vaddr: int) -> int:  # virtual address -> file offset
        for t, off, va, filesz, _ms, _al in ph:
            if t == 1 and va <= vaddr < va + filesz:
                return off + vaddr - va
        raise ValueError(vaddr)

    dyn = [(off, filesz) for t, off, _va, filesz, _ms, _al in ph if t == 2]
    if not dyn:
        return []
    off, filesz = dyn[0]
    entries = [struct.unpack_from("<qQ", data, off + i) for i in range(0, filesz, 16)]
    strtab = next((v for tag, v in entries if tag == 5), None)
    if strtab is None:
        return []
    base = at(strtab)
    return [data[base + v: data.index(b"\0", base + v)].decode() for tag, v in entries if tag == 1]


def _shared_objects(site: Path) -> list[Path]:
    return [p for p in site.rglob("*.so*") if p.is_file() and not p.is_symlink() and ".so" in p.name]


# ---- 4. cmeel libraries nothing links --------------------------------------------------------------------------


def unlinked_cmeel_libraries(site: Path) -> int:
    lib = site / "cmeel.prefix" / "lib"
    if not lib.is_dir():
        return 0
    candidates = {p.name: p for p in lib.iterdir() if p.name.startswith("lib") and ".so" in p.name}
    todo = [p for p in _shared_objects(site) if p.parent != lib]
    seen: set[str] = set()
    while todo:
        for name in needed(todo.pop().read_bytes()):
            p = candidates.get(name)
            while p is not None and name not in seen:  # the name, and what its symlink chain points at
                seen.add(name)
                if p.is_symlink():
                    name = os.readlink(p)
                    p = candidates.get(name)
                else:
                    todo.append(p)
                    p = None
    return sum(_remove(p) for name, p in candidates.items() if name not in seen)


def unlinked_onnxruntime_c_api(site: Path) -> int:
    """onnxruntime's C API library (``capi/libonnxruntime.so.X``, for programs written against the C API):
    the Python binding carries its own copy of the runtime and does not load it. Removed only when no shared
    object in the venv names it in ``DT_NEEDED``."""
    capi = site / "onnxruntime" / "capi"
    libs = [p for p in capi.glob("libonnxruntime.so*") if p.is_file() or p.is_symlink()]
    if not libs:
        return 0
    names = {p.name for p in libs} | {"libonnxruntime.so", "libonnxruntime.so.1"}
    for so in _shared_objects(site):
        if so.parent == capi and so.name in names:
            continue
        if names & set(needed(so.read_bytes())):
            return 0
    return sum(_remove(p) for p in libs)


# ---- 5. bytecode -------------------------------------------------------------------------------------------------


def bytecode(site: Path) -> int:
    return sum(_remove(d) for d in list(site.rglob("__pycache__")) if d.is_dir())


# ---- 6. symbols --------------------------------------------------------------------------------------------------


def strip(site: Path) -> tuple[int, list[str]]:
    """Bytes saved and the libraries kept unstripped (strip made them unloadable)."""
    exe = shutil.which("strip")
    if exe is None:
        print("slim_venv: no strip (binutils) here: shared objects keep their symbols")
        return 0, []
    saved, kept = 0, []
    with tempfile.TemporaryDirectory() as tmp:
        for p in _shared_objects(site):
            data = p.read_bytes()
            if _elf(data) is None:
                continue
            out = Path(tmp) / "lib.so"
            out.write_bytes(data)
            if subprocess.run([exe, "--strip-unneeded", str(out)], capture_output=True).returncode != 0:
                kept.append(p.name)
                continue
            stripped = out.read_bytes()
            if not _loadable(stripped) or needed(stripped) != needed(data):
                kept.append(p.name)
                continue
            if len(stripped) < len(data):
                mode = p.stat().st_mode
                p.write_bytes(stripped)
                os.chmod(p, mode)
                saved += len(data) - len(stripped)
    return saved, kept


# ---- 3. duplicates -----------------------------------------------------------------------------------------------


def dedupe(site: Path) -> int:
    """Identical regular files in one folder -> one file and relative symlinks to it; bytes saved."""
    saved = 0
    for folder, _dirs, files in os.walk(site):
        groups: dict[tuple[int, str], list[Path]] = defaultdict(list)
        for name in files:
            p = Path(folder) / name
            if p.is_symlink() or ".so" not in name or p.stat().st_size < MIN_DEDUPE:
                continue
            digest = hashlib.sha256(p.read_bytes()).hexdigest()
            groups[(p.stat().st_size, digest)].append(p)
        for (size, _digest), paths in groups.items():
            if len(paths) < 2:
                continue
            keep = max(paths, key=lambda p: (len(p.name), p.name))  # the fully versioned name
            for p in paths:
                if p != keep:
                    p.unlink()
                    p.symlink_to(keep.name)
                    saved += size
    return saved


def main(venv: str) -> None:
    [site] = Path(venv).glob("lib/python3*/site-packages")
    before = _size(site)
    saved: dict[str, int] = {}
    drop = unneeded_distributions(site)
    saved[f"distributions nothing needs ({', '.join(drop)})"] = drop_distributions(site, drop)
    saved.update(trim(site))
    saved["identical shared libraries"] = dedupe(site)
    saved["cmeel libraries nothing links"] = unlinked_cmeel_libraries(site)
    saved["onnxruntime's C API library (the Python binding has its own)"] = unlinked_onnxruntime_c_api(site)
    saved["bytecode (the runtime stage compiles what the server imports)"] = bytecode(site)
    saved["symbols (strip --strip-unneeded)"], kept = strip(site)
    for what, n in saved.items():
        print(f"slim_venv: {what}: {n / MIB:.0f} MiB")
    if kept:
        print(f"slim_venv: kept unstripped (strip would break their loading): {', '.join(sorted(kept))}")
    print(f"slim_venv: {before / MIB:.0f} -> {_size(site) / MIB:.0f} MiB")


if __name__ == "__main__":
    main(sys.argv[1])
