"""Reading training samples from the dataset's HDF5 shards: the one place that knows the shard schema.

A sample is one (object instance, hand): the cloud with its ground-truth normals and, per PSSN stage,
the positive sets (stage 1: points in some valid set; stage 2: pairs in some valid set; stage 3: the
valid triplets). Schema 2 (training/data/shards.py: per-hand proposals, ``origin`` and ``verified`` per
set) is read; a schema 1 shard is refused with what to do (rebuild). ``verified_only`` keeps only the
positives the oracle itself checked (the relaxation's are not).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from training.data.labels import stage_labels, sub_sets
from training.data.shards import _attr, _h5py

#: Shard schema versions this reader understands.
SUPPORTED_SCHEMAS = (2,)
#: Why older schemas are refused, and what to do.
_OLD_SCHEMAS = {1: "schema 1 has neither the hands' proposals nor a verified flag (relaxation positives would "
                   "pass as checked grasps)"}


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
    """points, normals : (L, 3) float32; positives[s] : (P_s, s + 1) int64 cloud indices of stage s + 1;
    negatives : (M, k) int64, the sets the oracle checked and found invalid (read with ``verified_only``;
    empty otherwise): plausible sets, in force closure by the filters, that the hand cannot reach or that
    collide."""

    ref: SampleRef
    points: np.ndarray
    normals: np.ndarray
    positives: list[np.ndarray]
    negatives: np.ndarray


def _check_schema(f: Any, path: Path) -> int:
    version = _attr(f.attrs.get("schema_version"))
    if version not in SUPPORTED_SCHEMAS:
        why = _OLD_SCHEMAS.get(version, "an unknown schema") if isinstance(version, int) else "no schema version"
        raise ValueError(
            f"{path}: dataset shard schema version {version!r}, this reader reads version "
            f"{', '.join(map(str, SUPPORTED_SCHEMAS))} only ({why}). Rebuild the dataset with this code: "
            "`unigrasp dataset build --config <name>` recomputes every shard of another schema in place")
    if not f.attrs.get("complete"):
        raise ValueError(f"{path}: an unfinished shard")
    return int(version)


def index_samples(root: str | Path, split: str = "train", n_fingers: int | None = None, *,
                  verified_only: bool = False, pads: tuple[int, ...] | None = None) -> list[SampleRef]:
    """Every (instance, hand) sample of ``split`` under the dataset folder ``root`` (sorted), optionally
    only the hands with ``n_fingers`` fingers; hands without positive sets are skipped (with
    ``verified_only``, hands without a positive the oracle checked; with ``pads`` too, without one of
    those pad kinds)."""
    h5py = _h5py()
    root = Path(root)
    refs = []
    for pair in sorted((root / "pairs" / split).glob("*/*.h5")):
        with h5py.File(pair, "r") as f:
            _check_schema(f, pair)
            if "skipped" in f.attrs:  # a defective instance: the shard lists its hands and holds none
                continue
            instance = pair.parent.name
            for hand in _attr(f.attrs.get("hands", [])):
                g = f[hand]
                k = int(_attr(g.attrs["k"]))
                if verified_only:
                    rows = np.flatnonzero((g["label"][()] == 1) & (g["verified"][()] == 1))
                    has = bool(len(rows)) and (pads is None or bool(np.isin(pad_kinds(g, rows), pads).any()))
                else:
                    has = bool(np.count_nonzero(g["stage1_points"][()]))
                if (n_fingers is None or k == n_fingers) and has:
                    refs.append(SampleRef(str(pair), hand, str(root / "instances" / split / f"{instance}.h5"),
                                          instance, k))
    return refs


def candidate_sets(instance_sets: np.ndarray, g: Any, k: int) -> np.ndarray:
    """A hand's candidate rows (M + N, k) (schema 2): the instance's ``fc/k<k>/sets`` then ``<hand>/extra/sets``."""
    heur = np.asarray(instance_sets, dtype=np.int64).reshape(-1, k)
    extra = g["extra"]["sets"][()].astype(np.int64).reshape(-1, k) if "extra" in g else np.zeros((0, k), np.int64)
    return np.concatenate([heur, extra])


def pad_kinds(g: Any, rows: np.ndarray) -> np.ndarray:
    """(len(rows),) int: the pad kind of each candidate row of hand group ``g`` (``valid/pad``: 0 contact
    offsets, 1 distal points, 2 rolled tips), -1 for a row the shard did not store among its valid sets."""
    out = np.full(len(rows), -1, dtype=np.int64)
    if "valid" not in g or "pad" not in g["valid"]:
        return out
    stored = np.asarray(g["valid"]["rows"][()], dtype=np.int64)
    pad = np.asarray(g["valid"]["pad"][()], dtype=np.int64)
    order = np.argsort(stored)
    at = np.clip(np.searchsorted(stored[order], rows), 0, max(len(stored) - 1, 0))
    hit = (stored[order][at] == rows) if len(stored) else np.zeros(len(rows), bool)
    out[hit] = pad[order][at[hit]]
    return out


def _read_positives(g: Any, version: int, k: int, sets: np.ndarray | None = None,
                    pads: tuple[int, ...] | None = None) -> list[np.ndarray]:
    """The positive sets per stage from a hand group of a pair shard (schema ``version``). With ``sets`` (the
    hand's candidate rows), only the oracle-verified positives, with the stage arrays made from them; with
    ``pads`` too, only those whose stored pad kind is one of ``pads`` (:func:`pad_kinds`; a verified set
    the shard did not store has no known kind and is left out)."""
    valid: np.ndarray | None
    if sets is not None:
        rows = np.flatnonzero((g["label"][()] == 1) & (g["verified"][()] == 1))
        if pads is not None:
            rows = rows[np.isin(pad_kinds(g, rows), pads)]
        st = stage_labels(sets[rows].reshape(-1, k), len(g["stage1_points"]))
        stage1, stage2 = st["stage1_points"], st["stage2_pairs"]
        stage3 = st.get("stage3_triplets", np.zeros((0, 3), np.int32))
        valid = sets[rows]
    else:
        stage1, stage2 = g["stage1_points"][()], g["stage2_pairs"][()]
        stage3 = g["stage3_triplets"][()] if "stage3_triplets" in g else np.zeros((0, 3), np.int32)
        valid = g["valid"]["sets"][()] if k >= 4 else None
    pts = np.flatnonzero(stage1).astype(np.int64)[:, None]
    pos = [pts, np.asarray(stage2).astype(np.int64).reshape(-1, 2)]
    if k >= 3:
        pos.append(np.asarray(stage3).astype(np.int64).reshape(-1, 3))
    if k >= 4:  # the stage arrays stop at triplets: every stage's positives are sub-sets of the valid sets
        assert valid is not None
        valid = np.asarray(valid, dtype=np.int64).reshape(-1, k)
        pos = pos[:2] + [sub_sets(valid, n) for n in range(3, k)] + [valid]
    return pos


def load_sample(ref: SampleRef, *, verified_only: bool = False,
                pads: tuple[int, ...] | None = None) -> GraspSample:
    """Read one sample (points and ground-truth normals from the instance shard, labels from the pair shard).

    ``verified_only``: the positives are the sets the oracle checked and found valid (no relaxation labels).
    ``pads`` (with ``verified_only`` only): of those, the sets whose pad kind is one of these
    (:func:`pad_kinds`).
    """
    if pads is not None and not verified_only:
        raise ValueError("pads filters the oracle-verified positives: it needs verified_only")
    h5py = _h5py()
    with h5py.File(ref.instance_path, "r") as f:
        _check_schema(f, Path(ref.instance_path))
        points = f["points"][()].astype(np.float32)
        normals = f["normals"][()].astype(np.float32)
        key = f"fc/k{ref.n_fingers}/sets"
        instance_sets = f[key][()] if verified_only and key in f else np.zeros((0, ref.n_fingers), np.int64)
    with h5py.File(ref.pair_path, "r") as f:
        version = _check_schema(f, Path(ref.pair_path))
        g = f[ref.hand]
        sets = candidate_sets(instance_sets, g, ref.n_fingers) if verified_only else None
        positives = _read_positives(g, version, ref.n_fingers, sets, pads)
        if sets is not None:
            negatives = sets[np.flatnonzero((g["label"][()] == 0) & (g["verified"][()] == 1))]
        else:
            negatives = np.zeros((0, ref.n_fingers), np.int64)
    return GraspSample(ref, points, normals, positives, negatives.reshape(-1, ref.n_fingers))
