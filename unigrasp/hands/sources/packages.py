"""``package://`` references on the command line: a search path the user gives, then installed packages.

A URDF written for ROS names its meshes ``package://<pkg>/meshes/x.stl``. A bundle resolves such a
reference inside itself first (:meth:`Bundle.resolve`); on the command line the user may also point at
their ROS workspace or at installed packages, like ``ROS_PACKAGE_PATH``. :func:`package_resolver` builds
the name -> folder function the CLI hands to :func:`unigrasp.hands.upload.bundle.open_bundle`. The service never
builds one: uploads stay confined to their bundle.

This module reads no environment variable: the CLI reads ``UNIGRASP_PACKAGE_PATH`` and passes its
entries in ``search_path``.
"""

from __future__ import annotations

import importlib.util
import os
import site
import sys
from collections.abc import Sequence
from pathlib import Path

from lxml import etree

from unigrasp.hands.upload.bundle import PackageResolver

#: Folders this deep below a search-path entry are looked at for a package (a workspace's ``src/a/b/pkg``).
MAX_DEPTH = 3


def _manifest_name(folder: Path) -> str | None:
    """The ``<name>`` of a ROS ``package.xml`` in ``folder`` (read without entities or network)."""
    path = folder / "package.xml"
    if not path.is_file():
        return None
    try:
        parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False)
        return etree.parse(str(path), parser).findtext("name")
    except (etree.XMLSyntaxError, OSError):
        return None


def _in_entry(entry: Path, pkg: str) -> Path | None:
    """``pkg`` in a search-path entry: the entry itself, ``entry/pkg``, or a folder of that name (or whose
    package.xml names it) at most MAX_DEPTH levels down; the shallowest wins."""
    if entry.name == pkg or _manifest_name(entry) == pkg:
        return entry
    level = [entry]
    for _ in range(MAX_DEPTH):
        nxt = []
        for folder in level:
            try:
                subs = sorted(p for p in folder.iterdir() if p.is_dir() and not p.name.startswith("."))
            except OSError:
                continue
            for sub in subs:
                if sub.name == pkg or _manifest_name(sub) == pkg:
                    return sub
            nxt += subs
        level = nxt
    return None


def _share_dirs() -> list[Path]:
    """``share`` folders of this Python environment (data-only wheels such as example-robot-data's)."""
    bases = [Path(sys.prefix)] + [Path(p) / "cmeel.prefix" for p in site.getsitepackages()]
    return [b / "share" for b in bases if (b / "share").is_dir()]


def _installed(pkg: str) -> Path | None:
    """An installed package called ``pkg``: a Python package (``-`` read as ``_``), else ``share/pkg``."""
    for name in dict.fromkeys((pkg, pkg.replace("-", "_"))):
        try:
            spec = importlib.util.find_spec(name)
        except (ImportError, ValueError):
            spec = None
        if spec is not None and spec.submodule_search_locations:
            return Path(next(iter(spec.submodule_search_locations)))
    for share in _share_dirs():
        if (share / pkg).is_dir():
            return share / pkg
    return None


def split_search_path(text: str | None) -> list[Path]:
    """Entries of an ``os.pathsep``-separated path list (``UNIGRASP_PACKAGE_PATH``); empty ones dropped."""
    return [Path(p).expanduser() for p in (text or "").split(os.pathsep) if p.strip()]


def package_resolver(search_path: Sequence[Path | str] = (), installed: bool = True) -> PackageResolver:
    """package name -> folder: the first ``search_path`` entry that holds it, else (``installed``) an
    installed package of that name. Results are cached per name."""
    entries = [Path(p).expanduser().resolve() for p in search_path]
    cache: dict[str, Path | None] = {}

    def resolve(pkg: str) -> Path | None:
        if pkg not in cache:
            found = next((f for f in (_in_entry(e, pkg) for e in entries if e.is_dir()) if f is not None), None)
            cache[pkg] = found if found is not None or not installed else _installed(pkg)
        return cache[pkg]

    return resolve
