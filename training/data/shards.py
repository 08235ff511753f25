"""HDF5 shards: the schema, atomic writes, checks that find corrupt or stale files, and reading.

A shard is a tree: numpy arrays are datasets, dicts are groups, scalars / strings / lists of strings
are attributes (of the group holding them). Every shard's root carries ``schema_version``, ``kind``
("instance" or "pair"), ``key`` (a hash of the config fields that decide its contents) and
``complete`` (written last). A shard is written to a hidden temporary name in the same folder,
fsynced and renamed into place, so a file at the final name is either whole or was damaged after the
fact -- and :func:`shard_problem` tells which. Reading returns numpy arrays and Python scalars only
(no pickles: string attributes are HDF5 strings).

Instance shard ``instances/<split>/<object>@<scale>.h5`` (hand independent)::

    points (L, 3) f4, normals (L, 3) f4 (ground truth, outward), normals_est (L, 3) f4 (PCA, k = 30)
    partial/points (L, 3) f4, partial/normals (L, 3) f4, partial/normals_est (L, 3) f4 (one camera)
    fc/k2/sets (M2, 2) i4, fc/k2/quality (M2,) f4, attr mu = 0.5    force-closure pairs on the GT normals
    fc/k3/sets (M3, 3) i4, fc/k3/quality (M3,) f4, attr mu = 0.65   force-closure triplets
    attrs: instance_id, object_id, scale_index, scale_m, split, seconds (or skipped = reason, nothing else)

Pair shard ``pairs/<split>/<object>@<scale>/<group>.h5`` (one instance, a group of hands), schema 2::

    attrs: instance_id, hands (list), seconds
    <hand>/extra/{sets (N, k) i4, quality (N,) f4}   the hand's own candidate sets, in force closure and
                                 not rows of the instance's fc/k<k>/sets: its proposals (unigrasp.grasp.
                                 proposals, finger order) and, for 4 and 5 fingers (no instance rows),
                                 uniformly drawn sets
    The hand's candidate rows are the instance's M = |fc/k<k>/sets| rows, then the N extra rows; every
    per-row array below has M + N rows and every ``rows`` array indexes them.
    <hand>/origin (M+N,) u1      0 = heuristic (instance row), 1 = proposal, 2 = random draw, 3 = closing
                                 sweep (extra rows)
    <hand>/label (M+N,) u1       1 = valid (oracle or relaxation)
    <hand>/source (M+N,) u1      0 = rejected by the tip-distance filter, 1 = oracle, 2 = 5 mm relaxation
    <hand>/verified (M+N,) u1    1 = the label is the oracle's own verdict on this set (source 1); 0 = it is
                                 not (filter or relaxation): a relaxation positive is NOT a checked grasp
    <hand>/ranges (k, k, 2) f8   tip-distance ranges of the filter
    <hand>/valid/{rows (S,) i4, sets (S, k) i4, R (S, 3, 3) f8, t (S, 3) f8, x (S, d) f8,
                  assignment (S, k) i4, residual (S,) f8, pad (S,) u1}   the stored (spread, capped) valid
                                 sets + IK; pad 1 = the pads' distal points touch (Hand.distal_offsets),
                                 2 = the round tips rolled (Hand.rolled_frames, labels revision 6),
                                 0 = the contact offsets (absent before labels revision 3: all 0)
    <hand>/relaxed_positive/{rows (R,) i4, witness (R,) i4}   the relaxation's positives (verified 0) and
                                 for each the index into valid/ of the stored set within 5 mm that labelled
                                 it (its pose and joints are the witness's, not checked on this set)
    <hand>/stage1_points (L,) u1, stage2_pairs (Q, 2) i4, stage3_triplets (T, 3) i4 (3 fingers)
    <hand>/audit/{rows (A,) i4, oracle (A,) u1}   unchecked sets re-checked by the oracle (not used as labels)
    <hand> attrs: k, dof, oracle_seed, n_candidates (M + N), n_heuristic (M), n_proposals (N), n_filter_pass,
                  n_checked, n_checked_proposals, n_valid_checked, n_valid_checked_proposals, n_stored,
                  n_relaxed, n_relaxed_positive, seconds

Schema 1 (before 2026-12-17) had no extra/, origin, verified or relaxed_positive: only the instance's rows.
Readers of schema 2 refuse it (training/data/samples.py); ``unigrasp dataset build`` recomputes every
shard of another schema, so rebuilding in place is the migration.
"""

from __future__ import annotations

import os
import uuid
from pathlib import Path
from typing import Any

import numpy as np

SCHEMA_VERSION = 2
TMP_PREFIX = "."
TMP_MARK = ".tmp-"

Tree = dict[str, Any]


def _h5py() -> Any:
    try:
        import h5py
    except ImportError as e:  # an optional dependency fails on first use, with the fix
        raise ImportError("the dataset needs h5py: pip install 'unigrasp[data]'") from e
    return h5py


def _write_tree(g: Any, tree: Tree) -> None:
    for key, value in tree.items():
        if isinstance(value, dict):
            _write_tree(g.create_group(key), value)
        elif isinstance(value, np.ndarray):
            opts: dict[str, Any] = {"compression": "gzip", "compression_opts": 4, "shuffle": True} \
                if value.size >= 256 else {}
            g.create_dataset(key, data=value, track_times=False, **opts)
        elif isinstance(value, (list, tuple)):
            g.attrs[key] = [str(v) for v in value]
        elif isinstance(value, (bool, np.bool_)):
            g.attrs[key] = bool(value)
        elif isinstance(value, (int, float, str, np.integer, np.floating)):
            g.attrs[key] = value
        else:
            raise TypeError(f"cannot store {key!r} of type {type(value).__name__} in a shard")


def _attr(v: Any) -> Any:
    if isinstance(v, bytes):
        return v.decode()
    if isinstance(v, np.ndarray):
        return [x.decode() if isinstance(x, bytes) else str(x) for x in v.tolist()]
    if isinstance(v, np.generic):
        return v.item()
    return v


def _read_tree(g: Any) -> Tree:
    h5py = _h5py()
    out: Tree = {k: _attr(v) for k, v in g.attrs.items()}
    for key, item in g.items():
        out[key] = _read_tree(item) if isinstance(item, h5py.Group) else item[()]
    return out


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_shard(path: Path, kind: str, key: str, tree: Tree) -> Path:
    """Write ``tree`` atomically to ``path`` (temp name, fsync, rename); the root gets the schema attributes."""
    h5py = _h5py()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{TMP_PREFIX}{path.name}{TMP_MARK}{os.getpid()}-{uuid.uuid4().hex[:8]}")
    try:
        with h5py.File(tmp, "w") as f:
            f.attrs["schema_version"] = SCHEMA_VERSION
            f.attrs["kind"] = kind
            f.attrs["key"] = key
            _write_tree(f, tree)
            f.attrs["complete"] = True  # last: a file without it never finished
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, path)
        _fsync_dir(path.parent)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def shard_problem(path: Path, kind: str, key: str, expect: dict[str, Any] | None = None) -> str | None:
    """None if ``path`` is a finished shard of this schema, kind and key (and root attributes ``expect``),
    else why it must be (re)computed: missing, unreadable (corrupt, truncated), other schema or config."""
    h5py = _h5py()
    path = Path(path)
    if not path.is_file():
        return "missing"
    try:
        with h5py.File(path, "r") as f:
            a = {k: _attr(v) for k, v in f.attrs.items()}
            if a.get("schema_version") != SCHEMA_VERSION:
                return f"schema version {a.get('schema_version')} != {SCHEMA_VERSION}"
            if a.get("kind") != kind:
                return f"kind {a.get('kind')!r} != {kind!r}"
            if not a.get("complete"):
                return "incomplete"
            if a.get("key") != key:
                return "made with another configuration"
            for k, v in (expect or {}).items():
                if a.get(k) != v:
                    return f"{k} {a.get(k)!r} != {v!r}"
            f.visititems(lambda _name, item: item[()] if isinstance(item, h5py.Dataset) else None)
    except Exception as e:  # h5py raises OSError, KeyError, RuntimeError... on damaged files
        return f"unreadable: {type(e).__name__}: {e}"
    return None


def read_shard(path: Path) -> Tree:
    """The whole shard as a tree of numpy arrays (datasets) and Python values (attributes)."""
    with _h5py().File(Path(path), "r") as f:
        return _read_tree(f)


def stale_temporaries(root: Path) -> list[Path]:
    """Temporary files left by interrupted writes under ``root`` (safe to delete when no build runs)."""
    return sorted(p for p in Path(root).rglob(f"{TMP_PREFIX}*{TMP_MARK}*") if p.is_file())
