"""``manifest.json``: what a models folder holds, with the facts needed to trust and use each file.

Per model: name, role (gripper_encoder | pssn | weights), file, sha256, bytes, version (the package version plus
the first 12 hex digits of the file's sha256: a different file is a different version; a graph whose weights
are partly in a shared file, ``external_data``, adds 12 digits of that file's), its I/O and
settings (n_fingers, ks, npoints), whether it was trained and the training config. For the folder: the
software versions, the commands that made the models, the dataset card (None until a dataset is named)
and the measured metrics (None where not measured).
"""

from __future__ import annotations

import datetime as dt
import hashlib
import json
from pathlib import Path
from typing import Any

import unigrasp
from unigrasp.inference.sessions import sha256_file

FORMAT = 1


def model_entry(path: Path, name: str, role: str, *, external_data: list[Path] | None = None,
                **facts: Any) -> dict[str, Any]:
    """The entry of one file. ``external_data``: the files beside it that hold some of its weights
    (:mod:`model_export.shared`); the version then names their bytes too, since the graph file alone does not."""
    digest = sha256_file(path)
    version = f"{unigrasp.__version__}+{digest[:12]}"
    entry: dict[str, Any] = {"name": name, "role": role, "file": path.name, "sha256": digest,
                             "bytes": path.stat().st_size, "version": version}
    if external_data:
        data = hashlib.sha256("".join(sha256_file(p) for p in external_data).encode()).hexdigest()
        entry["version"] = f"{version}.{data[:12]}"
        entry["external_data"] = [p.name for p in external_data]
    return {**entry, **facts}


def software_versions() -> dict[str, str]:
    import onnx
    import onnxruntime
    import torch

    return {"unigrasp": unigrasp.__version__, "torch": torch.__version__, "onnx": onnx.__version__,
            "onnxruntime": onnxruntime.__version__}


def write_manifest(folder: Path, models: list[dict[str, Any]], *, opset: int, dataset_card: Any | None,
                   metrics: dict[str, Any], commands: list[str] | None = None) -> Path:
    manifest = {"format": FORMAT, "created": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
                "opset": opset, "versions": software_versions(), "commands": commands or [], "models": models,
                "dataset_card": dataset_card, "metrics": metrics}
    path = Path(folder) / "manifest.json"
    path.write_text(json.dumps(manifest, indent=2) + "\n")
    return path
