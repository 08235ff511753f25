"""The paper's analytic baseline (its "B" rows): no learning.

Normals are estimated (PCA of 30 neighbours, oriented away from the centroid) unless given; candidate
sets pass the paper's heuristics (:mod:`unigrasp.grasp.heuristics`; for 4 and 5 fingers, which the
paper does not cover, uniformly drawn sets); those in force closure are sorted by quality, best
first, and checked by the validity oracle in batches, in that order, until ``top_k`` are valid or the
time runs out (10 s, as in the paper).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from unigrasp.clouds.normals import estimate_normals
from unigrasp.grasp.force_closure import force_closure
from unigrasp.grasp.heuristics import enumerate_candidates
from unigrasp.grasp.oracle import Cloud, validate
from unigrasp.grasp.response import Grasp
from unigrasp.hands.hand import Hand

#: The paper's time budget per object.
TIMEOUT_S = 10.0
#: Candidates handed to the oracle per batch, and candidate sets enumerated per cloud.
BATCH = 64
MAX_CANDIDATES = 20_000


@dataclass
class PlanResult:
    """Grasps best first, how many candidates the oracle checked, and where the time went (ms)."""

    grasps: list[Grasp]
    candidates_evaluated: int
    candidates_in_closure: int
    timed_out: bool
    timing_ms: dict[str, float] = field(default_factory=dict)


def _draw_sets(L: int, k: int, n: int, seed: int) -> np.ndarray:
    """n distinct-index k-sets drawn uniformly (for hands beyond the paper's heuristics)."""
    rng = np.random.default_rng(seed)
    sets = np.sort(rng.integers(0, L, size=(n * 2, k)), axis=1)
    sets = np.unique(sets[(np.diff(sets, axis=1) > 0).all(axis=1)], axis=0)
    return sets[rng.permutation(len(sets))[:n]]


def plan_baseline(
    hand: Hand,
    points: np.ndarray,
    normals: np.ndarray | None = None,
    *,
    top_k: int = 1,
    support_plane: tuple[np.ndarray, float] | None = None,
    timeout_s: float = TIMEOUT_S,
    seed: int = 0,
    batch: int = BATCH,
    max_candidates: int = MAX_CANDIDATES,
) -> PlanResult:
    """Plan up to ``top_k`` IK-verified grasps of one cloud. points : (P, 3); normals : (P, 3) outward or None."""
    t0 = time.perf_counter()
    pts = np.asarray(points, dtype=float)
    nrm = estimate_normals(pts) if normals is None else np.asarray(normals, dtype=float)
    cloud = Cloud(pts, nrm)
    t_pre = time.perf_counter()
    k = hand.n_fingers
    sets = (enumerate_candidates(cloud.points, cloud.normals, k, max_candidates=max_candidates, seed=seed)
            if k <= 3 else _draw_sets(len(pts), k, max_candidates, seed))
    if len(sets):
        fc, quality = force_closure(cloud.points[sets], cloud.normals[sets], centroid=cloud.centroid,
                                    radius=cloud.radius)
    else:
        fc, quality = np.zeros(0, dtype=bool), np.zeros(0)
    order = np.flatnonzero(fc)[np.argsort(-quality[fc], kind="stable")]
    t_cand = time.perf_counter()
    grasps: list[Grasp] = []
    evaluated = 0
    timed_out = False
    for start in range(0, len(order), batch):
        if time.perf_counter() - t0 > timeout_s:
            timed_out = True
            break
        chunk = order[start:start + batch]
        verdict = validate(hand, cloud, sets[chunk], support_plane=support_plane, seed=seed + start)
        evaluated += len(chunk)
        for b in np.flatnonzero(verdict.valid):
            sol = verdict.solution(int(b))
            assert sol is not None
            R, t, x, assign, residual = sol
            grasps.append(Grasp(indices=sets[chunk[b]][assign], R=R, t=t, x=x, quality=float(quality[chunk[b]]),
                                score=float(quality[chunk[b]]), ik_error_m=residual))
            if len(grasps) >= top_k:
                break
        if len(grasps) >= top_k:
            break
    t_end = time.perf_counter()
    timing = {"preprocess": (t_pre - t0) * 1e3, "candidates": (t_cand - t_pre) * 1e3, "ik": (t_end - t_cand) * 1e3,
              "total": (t_end - t0) * 1e3}
    return PlanResult(grasps, evaluated, int(fc.sum()), timed_out, timing)
