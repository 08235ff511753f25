"""ONNX Runtime sessions and the models folder's manifest (onnxruntime and numpy only, never torch).

Threads: a session uses as many intra-op threads as this process may run on (its CPU affinity, which a
container's cpuset or ``taskset`` narrows), not the host's core count. A service that runs several requests at
once gives each session its share of them, and may open each graph a second time with all of them
(:class:`SessionPair`) for a request that runs alone.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np


def cpu_threads() -> int:
    """CPUs this process may use (``os.sched_getaffinity``), at least 1."""
    return max(1, len(os.sched_getaffinity(0)))


def open_session(path: Path, threads: int | None = None) -> Any:
    """An ``onnxruntime.InferenceSession`` on the CPU with ``threads`` intra-op threads (default: affinity)."""
    import onnxruntime as ort

    so = ort.SessionOptions()
    so.intra_op_num_threads = threads or cpu_threads()
    so.inter_op_num_threads = 1
    so.log_severity_level = 3  # errors only: the load-time constant-folding notes are not problems
    so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    return ort.InferenceSession(str(path), so, providers=["CPUExecutionProvider"])


@dataclass
class SessionPair:
    """One graph opened twice: ``narrow`` with a request's share of the CPUs, ``wide`` with all of them. ``run``
    (an ``InferenceSession``'s) takes the wide one while ``alone()`` says no other request is doing CPU work,
    the narrow one otherwise, so a lone request's network runs on every CPU and concurrent ones do not run
    more threads than there are CPUs (a request that starts while a wide run is under way shares the CPUs
    with it until that run ends)."""

    narrow: Any
    wide: Any
    alone: Callable[[], bool]

    def run(self, outputs: list[str] | None, feeds: dict[str, Any]) -> list[Any]:
        session = self.wide if self.alone() else self.narrow
        out: list[Any] = session.run(outputs, feeds)
        return out


def open_sessions(path: Path, threads: int | None = None, wide_threads: int | None = None,
                  alone: Callable[[], bool] | None = None) -> Any:
    """:func:`open_session` with ``threads``; with ``wide_threads`` above them and an ``alone`` test, a
    :class:`SessionPair` of the two."""
    narrow = open_session(path, threads)
    if wide_threads is None or alone is None or wide_threads <= (threads or cpu_threads()):
        return narrow
    return SessionPair(narrow, open_session(path, wide_threads), alone)


class ManifestError(ValueError):
    """The models folder does not hold what its manifest says (missing file, other hash, bad entry)."""


@dataclass
class ModelFile:
    """One manifest entry whose file exists and matches its sha256."""

    name: str
    version: str
    role: str
    path: Path
    entry: dict[str, Any]


def sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with Path(path).open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def read_manifest(folder: Path) -> tuple[dict[str, Any], list[ModelFile], list[str]]:
    """The manifest, the entries whose files check out, and one problem line per entry that does not."""
    folder = Path(folder)
    manifest = json.loads((folder / "manifest.json").read_text())
    good, problems = [], []
    for entry in manifest.get("models", []):
        try:
            name, role, file, digest = entry["name"], entry["role"], entry["file"], entry["sha256"]
        except (KeyError, TypeError):
            problems.append(f"manifest entry without name/role/file/sha256: {entry!r:.200}")
            continue
        path = folder / Path(file).name  # a manifest names files in its own folder only
        if not path.is_file():
            problems.append(f"{name}: {path.name} is missing")
        elif sha256_file(path) != digest:
            problems.append(f"{name}: {path.name} does not match its sha256 in the manifest")
        else:
            good.append(ModelFile(name, str(entry.get("version", "")), role, path, entry))
    # a graph whose weights are partly in another file (model_export.shared) needs that file checked too
    checked = {f.path.name for f in good}
    for f in list(good):
        missing = [d for d in f.entry.get("external_data", []) if Path(d).name not in checked]
        if missing:
            good.remove(f)
            problems.append(f"{f.name}: its weights file {', '.join(missing)} is missing or does not match "
                            "the manifest")
    return manifest, good, problems


def run(session: Any, feeds: dict[str, np.ndarray]) -> list[np.ndarray]:
    return list(session.run(None, feeds))
