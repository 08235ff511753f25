"""The paper's filters on contact sets (section III-B, after Borst et al. 2003), vectorised, and candidate enumeration.

Normals are OUTWARD unit vectors (a finger pushes along ``-n``); points in metres.

* 2 fingers: the angle between the two contact normals is larger than 120 deg.
* 3 fingers: every side of the contact triangle is longer than 1 cm, the largest inner angle is smaller
  than 120 deg, and at each contact the normal makes less than 90 deg with both incident edges taken in
  the direction pointing out of the triangle, ``n_i . (p_i - p_j) > 0`` for both other contacts ``j`` (the
  paper: "the point normal is pointing outwards of the triangle"). With outward normals this is the
  reading that keeps the classic grasps (three contacts around a sphere's equator pass; three contacts on
  one face fail).
"""

from __future__ import annotations

import math
from itertools import combinations

import numpy as np

__all__ = [
    "MAX_INNER_ANGLE_DEG",
    "MIN_NORMAL_ANGLE_DEG",
    "MIN_SIDE_M",
    "enumerate_candidates",
    "pair_ok",
    "triplet_ok",
]

#: 2 fingers: the angle between the two normals must exceed this.
MIN_NORMAL_ANGLE_DEG = 120.0
#: 3 fingers: every triangle side must exceed this (1 cm).
MIN_SIDE_M = 0.01
#: 3 fingers: the largest inner angle must stay below this.
MAX_INNER_ANGLE_DEG = 120.0

_EXHAUSTIVE_MAX = 20_000_000  # enumerate every k-subset when there are at most this many, else sample


def _check(p: np.ndarray, n: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    p = np.asarray(p, dtype=np.float64)
    n = np.asarray(n, dtype=np.float64)
    if p.ndim != 3 or p.shape[1:] != (k, 3):
        raise ValueError(f"points must have shape (B, {k}, 3), got {p.shape}")
    if n.shape != p.shape:
        raise ValueError(f"normals must have the shape of the points {p.shape}, got {n.shape}")
    return p, n


def pair_ok(p: np.ndarray, n: np.ndarray) -> np.ndarray:
    """2-finger filter. p, n : (B, 2, 3). Returns ok : (B,) bool, angle(n1, n2) > 120 deg."""
    p, n = _check(p, n, 2)
    return np.einsum("bi,bi->b", n[:, 0], n[:, 1]) < math.cos(math.radians(MIN_NORMAL_ANGLE_DEG))


def triplet_ok(p: np.ndarray, n: np.ndarray) -> np.ndarray:
    """3-finger filter. p, n : (B, 3, 3). Returns ok : (B,) bool (sides, largest angle, normals out)."""
    p, n = _check(p, n, 3)
    e = p[:, [1, 2, 0]] - p  # e[:, i] = p_{i+1} - p_i
    # outward edges at vertex i: p_i - p_{i+1} = -e[:, i] and p_i - p_{i-1} = e[:, i-1]. Few drawn sets pass
    # these, so the sides and angles are computed for those only (each row's tests as over all rows).
    ok = (np.einsum("bki,bki->bk", n, -e) > 0).all(axis=1)
    ok &= (np.einsum("bki,bki->bk", n, e[:, [2, 0, 1]]) > 0).all(axis=1)
    rows = np.flatnonzero(ok)
    es = e[rows]
    side = np.linalg.norm(es, axis=-1)
    keep = (side > MIN_SIDE_M).all(axis=1)
    # inner angle at vertex i between (p_{i+1} - p_i) and (p_{i-1} - p_i) = -e[:, i-1]
    u = es / np.where(side > 0, side, 1.0)[..., None]
    cos_in = -np.einsum("bki,bki->bk", u, u[:, [2, 0, 1]])
    keep &= (cos_in > math.cos(math.radians(MAX_INNER_ANGLE_DEG))).all(axis=1)
    ok[rows] = keep
    return ok


def _filter(points: np.ndarray, normals: np.ndarray, idx: np.ndarray) -> np.ndarray:
    fn = pair_ok if idx.shape[1] == 2 else triplet_ok
    return idx[fn(points[idx], normals[idx])]


def _all_subsets(L: int, k: int, chunk: int) -> list[np.ndarray]:
    """Every sorted k-subset of range(L), in chunks of about ``chunk`` rows (k = 2 or 3)."""
    out: list[np.ndarray] = []
    if k == 2:
        idx = np.stack(np.triu_indices(L, 1), axis=1)
        return [idx[s:s + chunk] for s in range(0, len(idx), chunk)]
    for first in range(L - 2):  # one chunk of (j, l) pairs per first index: not a loop over candidates' maths
        j, m = np.triu_indices(L - first - 1, 1)
        out.append(np.stack([np.full(len(j), first), j + first + 1, m + first + 1], axis=1))
    return out


def enumerate_candidates(points: np.ndarray, normals: np.ndarray, k: int, max_candidates: int = 100_000,
                         seed: int = 0, chunk: int = 250_000, max_draws: int = 50_000_000) -> np.ndarray:
    """Index sets of a cloud that pass the paper's heuristics, idx : (M, k) int64, rows sorted, M <= max_candidates.

    points, normals : (L, 3). k = 2 or 3. When there are at most 2e7 k-subsets they are all checked (in
    chunks) and, if more than ``max_candidates`` pass, a seeded uniform subsample is kept. Otherwise k-subsets
    are drawn uniformly at random (seeded) in chunks, filtered and deduplicated until ``max_candidates`` pass
    or ``max_draws`` have been drawn: a uniform sample of the passing sets, without materialising C(L, k).
    """
    points = np.asarray(points, dtype=np.float64)
    normals = np.asarray(normals, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or normals.shape != points.shape:
        raise ValueError(f"points and normals must both have shape (L, 3), got {points.shape} and {normals.shape}")
    if k not in (2, 3):
        raise ValueError(f"the paper's heuristics exist for k = 2 or 3 contacts, got {k}")
    if max_candidates < 1 or chunk < 1:
        raise ValueError("max_candidates and chunk must be positive")
    L = len(points)
    rng = np.random.default_rng(seed)
    if k > L:
        return np.zeros((0, k), np.int64)
    if math.comb(L, k) <= _EXHAUSTIVE_MAX:
        found = [_filter(points, normals, c) for c in _all_subsets(L, k, chunk)]
        idx = np.concatenate(found) if found else np.zeros((0, k), np.int64)
        if len(idx) > max_candidates:
            idx = idx[np.sort(rng.choice(len(idx), max_candidates, replace=False))]
        return idx.astype(np.int64)
    keys = np.zeros(0, np.int64)
    drawn = 0
    while len(keys) < max_candidates and drawn < max_draws:
        draw = np.sort(rng.integers(0, L, size=(chunk, k)), axis=1)
        drawn += chunk
        draw = draw[(np.diff(draw, axis=1) > 0).all(axis=1)]
        ok = _filter(points, normals, draw)
        key = ok[:, 0] * L * L + ok[:, 1] * L + ok[:, -1] if k == 3 else ok[:, 0] * L + ok[:, 1]
        keys = np.union1d(keys, key)  # sorted, unique
    if len(keys) > max_candidates:
        keys = np.sort(rng.choice(keys, max_candidates, replace=False))
    cols = [keys // (L * L), keys // L % L, keys % L] if k == 3 else [keys // L, keys % L]
    return np.stack(cols, axis=1).astype(np.int64)


def _brute_force(points: np.ndarray, normals: np.ndarray, k: int) -> np.ndarray:
    """Reference for the tests: every passing k-subset by itertools (small clouds only)."""
    idx = np.array(list(combinations(range(len(points)), k)), dtype=np.int64).reshape(-1, k)
    return _filter(points, normals, idx)
