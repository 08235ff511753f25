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
from unigrasp.grasp.heuristics import enumerate_candidates
from unigrasp.grasp.oracle import Cloud
from unigrasp.grasp.response import Grasp
from unigrasp.grasp.verify import BATCH, VerifyStats, closure_of, verify_ranked
from unigrasp.hands.model.hand import Hand

#: The paper's time budget per object.
TIMEOUT_S = 10.0
#: Candidate sets enumerated per cloud.
MAX_CANDIDATES = 20_000


@dataclass
class PlanResult:
    """Grasps best first, how many candidates the oracle checked, the stage counts, and the time (ms)."""

    grasps: list[Grasp]
    candidates_evaluated: int
    candidates_in_closure: int
    timed_out: bool
    timing_ms: dict[str, float] = field(default_factory=dict)
    stats: VerifyStats = field(default_factory=VerifyStats)


@dataclass
class Ranking:
    """Contact sets best first. sets : (K, k) cloud indices; scores : (K,); fc, quality : (K,) force closure."""

    sets: np.ndarray
    scores: np.ndarray
    fc: np.ndarray
    quality: np.ndarray
    enumerated: int


def _draw_sets(L: int, k: int, n: int, seed: int) -> np.ndarray:
    """n distinct-index k-sets drawn uniformly (for hands beyond the paper's heuristics)."""
    rng = np.random.default_rng(seed)
    sets = np.sort(rng.integers(0, L, size=(n * 2, k)), axis=1)
    sets = np.unique(sets[(np.diff(sets, axis=1) > 0).all(axis=1)], axis=0)
    return sets[rng.permutation(len(sets))[:n]]


def rank_baseline(hand: Hand, cloud: Cloud, *, seed: int = 0, max_candidates: int = MAX_CANDIDATES) -> Ranking:
    """The baseline's ranking: sets that pass the heuristics and are in force closure, by quality, best first.

    ``enumerated`` counts the sets that passed the heuristics (API ``stats.candidates``).
    """
    k = hand.n_fingers
    # Draw chunks sized to the need: a small candidate budget is met by one small chunk of draws.
    chunk = int(min(250_000, max(50_000, 50 * max_candidates)))
    sets = (enumerate_candidates(cloud.points, cloud.normals, k, max_candidates=max_candidates, seed=seed,
                                 chunk=chunk) if k <= 3 else _draw_sets(len(cloud.points), k, max_candidates, seed))
    fc, quality = closure_of(cloud, sets)
    order = np.flatnonzero(fc)[np.argsort(-quality[fc], kind="stable")]
    return Ranking(sets[order], quality[order], fc[order], quality[order], len(sets))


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
    ranking = rank_baseline(hand, cloud, seed=seed, max_candidates=max_candidates)
    t_cand = time.perf_counter()
    done = verify_ranked(hand, cloud, ranking.sets, ranking.scores, top_k=top_k, deadline=t0 + timeout_s,
                         support_plane=support_plane, seed=seed, batch=batch,
                         closure=(ranking.fc, ranking.quality))
    done.stats.candidates = ranking.enumerated
    t_end = time.perf_counter()
    timing = {"preprocess": (t_pre - t0) * 1e3, "candidates": (t_cand - t_pre) * 1e3, "ik": (t_end - t_cand) * 1e3,
              "total": (t_end - t0) * 1e3}
    return PlanResult(done.grasps, done.evaluated, len(ranking.sets), done.stats.timed_out, timing, done.stats)
