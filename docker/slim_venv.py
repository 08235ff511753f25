"""Trim an installed virtualenv for the runtime image (run in the Dockerfile's build stage).

Removes what no running service reads: the C++ headers, static libraries and CMake files the cmeel wheels
(pinocchio, coal, boost, eigenpy, assimp) install for building against them, their docs and man pages,
the test suites of third-party packages, and pip/setuptools' caches; and replaces identical copies of one
shared library in a folder (wheels cannot hold symlinks: ``libx.so``, ``libx.so.6``, ``libx.so.6.0.5``)
with symlinks to one of them. Prints what it saved.

    python docker/slim_venv.py /opt/unigrasp/venv
"""

from __future__ import annotations

import hashlib
import os
import shutil
import sys
from collections import defaultdict
from pathlib import Path

OWN = ("unigrasp", "service")  # this project's packages: never trimmed
MIN_DEDUPE = 64 * 1024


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


def trim(site: Path) -> dict[str, int]:
    saved: dict[str, int] = defaultdict(int)
    prefix = site / "cmeel.prefix"
    for rel in ("include", "lib/cmake", "lib/pkgconfig", "share/doc", "share/man"):
        if (prefix / rel).exists():
            saved["cmeel headers, cmake, docs"] += _remove(prefix / rel)
    for a in list(site.rglob("*.a")):
        saved["static libraries"] += _remove(a)
    for tests in sorted(site.glob("*/**/tests")):
        if tests.is_dir() and tests.relative_to(site).parts[0] not in OWN and tests.exists():
            saved["third-party test suites"] += _remove(tests)
    return saved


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
    saved = dict(trim(site))
    saved["identical shared libraries"] = dedupe(site)
    mib = 1024 * 1024
    parts = ", ".join(f"{k} {v / mib:.0f} MiB" for k, v in saved.items())
    print(f"slim_venv: {before / mib:.0f} -> {_size(site) / mib:.0f} MiB ({parts})")


if __name__ == "__main__":
    main(sys.argv[1])
