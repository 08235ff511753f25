"""Hand-driven contact proposals: contact sets of a cloud shaped like the hand's own fingertip triangles.

Random force-closure triplets almost never fit a hand with few joints (each fingertip of the Robotiq
3-finger moves on a curve): the oracle then rejects nearly all of them. Here the hand proposes.
For S sampled configurations, its tips form a triangle with side lengths d_ij and pad normals n_i;
rigid motions keep the lengths and the cosines c_ij = n_i . (t_j - t_i) / d_ij. On the cloud (FPS to
SEARCH_POINTS, normals m outward, so a pad pressing at point i has normal -m_i) the same quantities form
matrices D and E, and an object triplet (i, j, k) matches configuration s when every side and every
cosine agree within tolerances. Per configuration, the pairs that match each side are boolean matrices;
one matrix product counts, for every (i, j), the k that close the triangle. No loop over candidates.

Proposals are candidates, not grasps: the validity oracle still decides.
"""

from __future__ import annotations

import numpy as np

from unigrasp.clouds.fps import farthest_point_sample
from unigrasp.constants import CONTACT_TOL_M
from unigrasp.hands.model.hand import Hand

#: Cloud points searched (an FPS subset); their spacing is about 4 mm on a 10 cm object.
SEARCH_POINTS = 512
#: Hand configurations whose tip shapes are matched.
CONFIGS = 96
#: Side lengths match within this (twice the contact tolerance: both ends may be off by 5 mm).
DIST_TOL_M = 2 * CONTACT_TOL_M
#: Normal-edge cosines match within this.
COS_TOL = 0.3
#: Proposals kept per configuration, at most.
PER_CONFIG = 64


def _edge_cosines(p: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pairwise distances D (..., L, L) and cosines E[i, j] = n_i . (p_j - p_i) / D_ij of points p, normals n."""
    diff = p[..., None, :, :] - p[..., :, None, :]  # [i, j] = p_j - p_i
    D = np.linalg.norm(diff, axis=-1)
    E = np.einsum("...id,...ijd->...ij", n, diff) / np.maximum(D, 1e-9)
    return D, E


def hand_shapes(hand: Hand, n: int = CONFIGS, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Tip distances (n, k, k) and pad cosines (n, k, k) of n configurations: central, the corners and
    seeded random ones (the hand's fingertip triangles, up to rigid motion)."""
    rng = np.random.default_rng(seed)
    C = hand.configurations()
    X = np.vstack([C, rng.uniform(hand.lower, hand.upper, size=(max(n - len(C), 0), hand.dof))])[:n]
    p, pad = hand.tip_frames(X)
    return _edge_cosines(p, pad)


def propose(hand: Hand, points: np.ndarray, normals: np.ndarray, *, seed: int = 0,
            max_sets: int = 2000) -> np.ndarray:
    """Contact sets (M, k) of cloud indices, in finger order, shaped like the hand's tips; k = 2 or 3.

    points, normals : (P, 3), normals outward. Returns at most ``max_sets`` distinct sets (seeded).
    """
    k = hand.n_fingers
    if k not in (2, 3):
        raise ValueError(f"proposals are made for 2 and 3 fingers, this hand has {k}")
    pts = np.asarray(points, dtype=float)
    nrm = np.asarray(normals, dtype=float)
    sub = farthest_point_sample(pts, min(SEARCH_POINTS, len(pts)))
    D, E = _edge_cosines(pts[sub], -nrm[sub])  # a pad at i presses along -m_i
    Dh, Eh = hand_shapes(hand, seed=seed)
    rng = np.random.default_rng(seed)

    def side(s: int, a: int, b: int) -> np.ndarray:
        """(L, L) bool: point pairs (i, j) that can take fingers (a, b) of configuration s."""
        return ((np.abs(D - Dh[s, a, b]) < DIST_TOL_M) & (np.abs(E - Eh[s, a, b]) < COS_TOL)
                & (np.abs(E.T - Eh[s, b, a]) < COS_TOL))

    found = []
    for s in range(len(Dh)):  # configurations, not candidates: tens of matrix passes
        A01 = side(s, 0, 1)
        if k == 2:
            i, j = np.nonzero(A01)
            pick = rng.permutation(len(i))[:PER_CONFIG]
            found.append(np.stack([i[pick], j[pick]], axis=1))
            continue
        A02 = side(s, 0, 2).astype(np.float32)
        A12 = side(s, 1, 2).astype(np.float32)
        closes = A01 & ((A02 @ A12.T) > 0)  # some k closes (i, j) into a triangle
        i, j = np.nonzero(closes)
        if not len(i):
            continue
        pick = rng.permutation(len(i))[:PER_CONFIG]
        i, j = i[pick], j[pick]
        third = (A02[i] * A12[j]) * rng.random((len(i), A02.shape[1]))  # a random valid k per (i, j)
        found.append(np.stack([i, j, np.argmax(third, axis=1)], axis=1))
    if not found:
        return np.zeros((0, k), dtype=np.int64)
    sets = np.unique(np.concatenate(found), axis=0)
    sets = sets[rng.permutation(len(sets))[:max_sets]]
    return sub[sets].astype(np.int64)
