"""Reading training samples from the dataset's HDF5 shards: the one place that knows the shard schema.

A sample is one (object instance, hand): the cloud with its ground-truth normals and, per PSSN stage,
the positive sets (stage 1: points in some valid set; stage 2: pairs in some valid set; stage 3: the
valid triplets). Schema 1 (training/data/shards.py) is read now; schema 2 (the corrected dataset) gets its
branch in :func:`_read_positives` and nowhere else.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from training.data.shards import _attr, _h5py

#: Shard schema versions this reader understands.
SUPPORTED_SCHEMAS = (1,)


@dataclass(frozen=True)
class SampleRef:
    """Where one sample lives: the pair shard and hand group, its instance shard, its finger count."""

    pair_path: str
    hand: str
    instance_path: str
    instance: str
    n_fingers: int


@dataclass
class GraspSample:
    """points, normals : (L, 3) float32; positives[s] : (P_s, s + 1) int64 cloud indices of stage s + 1."""

    ref: SampleRef
    points: np.ndarray
    normals: np.ndarray
    positives: list[np.ndarray]


def _check_schema(f: Any, path: Path) -> int:
    version = _attr(f.attrs.get("schema_version"))
    if version not in SUPPORTED_SCHEMAS:
        raise ValueError(f"{path}: shard schema {version!r}; this reader knows {SUPPORTED_SCHEMAS}")
    if not f.attrs.get("complete"):
        raise ValueError(f"{path}: an unfinished shard")
    return int(version)


def index_samples(root: str | Path, split: str = "train", n_fingers: int | None = None) -> list[SampleRef]:
    """Every (instance, hand) sample of ``split`` under the dataset folder ``root`` (sorted), optionally
    only the hands with ``n_fingers`` fingers; hands without positive sets are skipped."""
    h5py = _h5py()
    root = Path(root)
    refs = []
    for pair in sorted((root / "pairs" / split).glob("*/*.h5")):
        with h5py.File(pair, "r") as f:
            _check_schema(f, pair)
            instance = pair.parent.name
            for hand in _attr(f.attrs.get("hands", [])):
                g = f[hand]
                k = int(_attr(g.attrs["k"]))
                if (n_fingers is None or k == n_fingers) and int(np.count_nonzero(g["stage1_points"][()])):
                    refs.append(SampleRef(str(pair), hand, str(root / "instances" / split / f"{instance}.h5"),
                                          instance, k))
    return refs


def _read_positives(g: Any, version: int, k: int) -> list[np.ndarray]:
    """The positive sets per stage from a hand group of a pair shard (schema ``version``)."""
    pts = np.flatnonzero(g["stage1_points"][()]).astype(np.int64)[:, None]
    pos = [pts, g["stage2_pairs"][()].astype(np.int64).reshape(-1, 2)]
    if k >= 3:
        pos.append(g["stage3_triplets"][()].astype(np.int64).reshape(-1, 3))
    if k >= 4:  # schema 1 labels 2- and 3-finger hands only: the valid sets are the last stage's list
        valid = g["valid"]["sets"][()].astype(np.int64)
        pos += [np.zeros((0, n), dtype=np.int64) for n in range(4, k)] + [valid]
    return pos


def load_sample(ref: SampleRef) -> GraspSample:
    """Read one sample (points and ground-truth normals from the instance shard, labels from the pair shard)."""
    h5py = _h5py()
    with h5py.File(ref.instance_path, "r") as f:
        _check_schema(f, Path(ref.instance_path))
        points = f["points"][()].astype(np.float32)
        normals = f["normals"][()].astype(np.float32)
    with h5py.File(ref.pair_path, "r") as f:
        version = _check_schema(f, Path(ref.pair_path))
        positives = _read_positives(f[ref.hand], version, ref.n_fingers)
    return GraspSample(ref, points, normals, positives)
