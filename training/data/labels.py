"""Labels of contact sets: the 5 mm relaxation, the spread sample of valid sets, the per-stage arrays.

Conventions: a contact set is a row of k cloud indices (sorted, as ``enumerate_candidates`` makes them, or in
finger order for the hand's proposals);
``P`` are their points (M, k, 3). Every positive label comes from the oracle (``unigrasp.grasp.oracle``),
directly for the checked sets or through the relaxation for the others: an unchecked set is positive
iff a stored valid set lies within ``tol`` of it point by point (under some matching of its points,
since a set has no order) -- the paper's own 5 mm relaxation.
"""

from __future__ import annotations

from itertools import combinations, permutations

import numpy as np

from unigrasp.constants import CONTACT_TOL_M

_CHUNK = 4096


def relaxed_match(P: np.ndarray, V: np.ndarray, tol: float = CONTACT_TOL_M) -> np.ndarray:
    """match : (M,) bool, True where some set of V : (S, k, 3) is within ``tol`` of P : (M, k, 3) point by point."""
    return relaxed_witness(P, V, tol) >= 0


def relaxed_witness(P: np.ndarray, V: np.ndarray, tol: float = CONTACT_TOL_M) -> np.ndarray:
    """witness : (M,) int64, for each set of P : (M, k, 3) the index of the set of V : (S, k, 3) nearest to it
    (worst point under the best matching of its points) if that is within ``tol``, else -1."""
    if P.ndim != 3 or V.ndim != 3 or P.shape[1:] != V.shape[1:]:
        raise ValueError(f"P and V must be (M, k, 3) and (S, k, 3) alike, got {P.shape} and {V.shape}")
    out = np.full(len(P), -1, dtype=np.int64)
    if not len(P) or not len(V):
        return out
    k = P.shape[1]
    for s in range(0, len(P), _CHUNK):
        c = P[s:s + _CHUNK]
        best = np.full((len(c), len(V)), np.inf)
        for perm in permutations(range(k)):
            # worst point of the matching c[:, perm[i]] <-> V[:, i]: (m, S)
            best = np.minimum(best, np.linalg.norm(c[:, None, list(perm)] - V[None], axis=-1).max(-1))
        j = np.argmin(best, axis=1)
        ok = best[np.arange(len(c)), j] <= tol
        out[s:s + _CHUNK] = np.where(ok, j, -1)
    return out


def spread_sample(P: np.ndarray, cap: int) -> np.ndarray:
    """idx : (min(M, cap),) indices of P : (M, k, 3) chosen by farthest-point sampling of the sets'
    concatenated coordinates (starting at row 0): a spatially spread, deterministic sample, in pick order."""
    n = len(P)
    if n <= cap:
        return np.arange(n)
    F = P.reshape(n, -1)
    idx = np.zeros(cap, dtype=np.int64)
    d = np.linalg.norm(F - F[0], axis=1)
    for i in range(1, cap):  # a loop over picks (<= cap), each vectorised over all sets
        idx[i] = int(np.argmax(d))
        d = np.minimum(d, np.linalg.norm(F - F[idx[i]], axis=1))
    return idx


def stage_labels(positives: np.ndarray, n_points: int) -> dict[str, np.ndarray]:
    """The arrays the training stages need, from the positive sets (M+, k) of one (instance, hand).

    stage1_points : (L,) uint8, 1 where a point belongs to some positive set (stage 1 picks a first contact).
    stage2_pairs : (Q, 2) int32, sorted unique pairs a < b contained in some positive set (stage 2 picks a
    second contact given the first: (a, b) and (b, a) are both positive). For 2 fingers these are the sets.
    stage3_triplets : (T, 3) int32, the positive triplets (3 fingers only; absent for 2).
    """
    pos = np.asarray(positives, dtype=np.int64).reshape(-1, positives.shape[1] if positives.ndim == 2 else 2)
    k = pos.shape[1]
    pts = np.zeros(n_points, dtype=np.uint8)
    pts[pos.ravel()] = 1
    pairs = np.concatenate([np.sort(pos[:, [i, j]], axis=1) for i in range(k) for j in range(i + 1, k)]) \
        if len(pos) else np.zeros((0, 2), np.int64)
    out: dict[str, np.ndarray] = {"stage1_points": pts,
                                  "stage2_pairs": np.unique(pairs, axis=0).reshape(-1, 2).astype(np.int32)}
    if k == 3:
        out["stage3_triplets"] = np.unique(np.sort(pos, axis=1), axis=0).reshape(-1, 3).astype(np.int32)
    return out


def sub_sets(positives: np.ndarray, n: int) -> np.ndarray:
    """The unique sorted n-member sub-sets (M, n) int64 of the positive sets (P, k), n <= k: stage n's
    positives of a k-finger hand (its first n contacts, in any order, are part of a valid set)."""
    if len(positives) == 0:
        return np.zeros((0, n), np.int64)
    pos = np.sort(np.asarray(positives, dtype=np.int64).reshape(len(positives), -1), axis=1)
    subs = np.concatenate([pos[:, list(c)] for c in combinations(range(pos.shape[1]), n)])
    return np.unique(subs, axis=0).reshape(-1, n)
