"""``manifest.json``: what a models folder holds, with the facts needed to trust and use each file.

Per model: name, role (gripper_encoder | pssn), file, sha256, bytes, version (the package version plus
the first 12 hex digits of the file's sha256: a different file is a different version), its I/O and
settings (n_fingers, ks, npoints), whether it was trained and the training config. For the folder: the
software versions, the commands that made the models, the dataset card (None until a dataset is named)
and the measured metrics (None where not measured).
"""

from __future__ import annotations

import datetime as dt
import json
from pathlib import Path
from typing import Any

import unigrasp
from unigrasp.inference.sessions import sha256_file

FORMAT = 1


def model_entry(path: Path, name: str, role: str, **facts: Any) -> dict[str, Any]:
    digest = sha256_file(path)
    return {"name": name, "role": role, "file": path.name, "sha256": digest, "bytes": path.stat().st_size,
            "version": f"{unigrasp.__version__}+{digest[:12]}", **facts}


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
