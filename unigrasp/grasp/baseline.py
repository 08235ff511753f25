"""The paper's analytic baseline (its "B" rows): no learning.

Normals are estimated (PCA of 30 neighbours, oriented away from the centroid) unless given. Candidate
sets come from two sources: the paper's heuristics on the object (:mod:`unigrasp.grasp.heuristics`; for 4
and 5 fingers, which the paper does not cover, uniformly drawn sets) and the hand itself: sets shaped like
its own tips (:func:`unigrasp.grasp.proposals.propose`, 2 to 5 fingers), which are what makes hands with
few joints (Robotiq 3-finger, Jaco) reachable at all -- where the hand's usual shapes propose few sets in
force closure, more of its configurations are matched (MORE_CONFIGS) -- and, for 3 to 5 fingers, the
points where it touches when it closes on the cloud (:func:`unigrasp.grasp.closing.closing_sets`). They
are merged (a heuristic set that is a hand-driven set's points is dropped: the hand's keeps its finger
order), filtered by force closure and ranked: each source by quality, best first, the two interleaved
one for one (a quality-only order would put the hand's sets behind thousands of heuristic ones of higher
quality that the hand cannot reach); for 4 and 5 fingers the hand's sets come first. The validity oracle
then checks them in batches, in that order, until ``top_k`` are valid or the time runs out (10 s, as in
the paper).

A 3-finger hand's first ranking has FIRST_HEURISTICS heuristic sets; the whole ``max_candidates`` are ranked
after it only when it runs out first (a plan that succeeds verifies tens of sets). For 4 and 5 fingers, when
the first ranking leaves grasps to find, :func:`plan_baseline` closes the hand
on the cloud again from new poses (up to SWEEP_ROUNDS sweeps of 2048 poses, each ranked by quality and
verified before the next), and only when the sweeps stop finding grasps (SWEEP_PATIENCE rounds in a row
with none) ranks the drawn sets. A 5-finger sweep gives a few dozen sets in force closure of which a
tenth or less are valid, so five grasps take several sweeps; the drawn sets are rarely reachable by a
5-finger hand (on the Shadow's held-out plans, 10 s of them gave 0-2 grasps).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from itertools import pairwise
from typing import Protocol

import numpy as np

from unigrasp.clouds.normals import estimate_normals
from unigrasp.grasp.closing import MAX_FINGERS as CLOSING_MAX
from unigrasp.grasp.closing import MIN_FINGERS as CLOSING_MIN
from unigrasp.grasp.closing import closing_sets
from unigrasp.grasp.heuristics import enumerate_candidates
from unigrasp.grasp.oracle import Cloud
from unigrasp.grasp.proposals import MAX_FINGERS, MIN_FINGERS, propose
from unigrasp.grasp.response import Grasp
from unigrasp.grasp.verify import BATCH, Pace, VerifyStats, closure_of, verify_ranked
from unigrasp.hands.model.hand import Hand

#: A ranking may take this share of the time left, where it can stop part way: each later one of
#: :func:`verify_rankings`, and the service's first baseline ranking (``unigrasp.inference.predictor.predict``).
#: The baseline's ranking after the network's list takes 0.45-0.75 s for a 5-finger hand (its proposals and
#: closing sweep), and begun with half a second left it ran up to 0.44 s past the budget, with no time left to
#: verify what it ranked (docs/RESULTS.md "Verification pace").
LATER_SHARE = 0.5


def ranking_stop(now: float, deadline: float) -> float:
    """When a ranking begun at ``now`` should stop (``time.perf_counter()`` seconds): LATER_SHARE of the time left
    before ``deadline`` is its, the rest is for verifying what it ranked."""
    return now + LATER_SHARE * (deadline - now)

#: The paper's time budget per object.
TIMEOUT_S = 10.0
#: Candidate sets enumerated per cloud.
MAX_CANDIDATES = 20_000
#: Hand-driven proposals per cloud, at most (and at most half of ``max_candidates``, so the force-closure
#: cost of a small candidate budget, the service's 2000 triplets or 500 five-finger sets, grows by half).
MAX_PROPOSALS = 2000
#: When fewer than MIN_CLOSED_PROPOSALS proposals are in force closure, the hand's shapes are matched again
#: over MORE_CONFIGS configurations (issue 9: on held-out objects where a 3-finger hand found none, 96
#: configurations proposed 0-15 sets in closure and 256 proposed 7-45, at 0.3-0.7 s more).
MIN_CLOSED_PROPOSALS = 32
MORE_CONFIGS = 256
#: Heuristic sets in a 3-finger hand's first ranking, interleaved with the hand's own; the whole
#: ``max_candidates`` come as a later ranking, only when the first runs out before ``top_k`` grasps are valid.
#: A plan verifies tens of sets when it succeeds, and ranking 20 000 heuristic triplets costs 0.6-0.8 s
#: (the Shadow's three fingers, 2026-12-21) of which 4000 cost a quarter.
FIRST_HEURISTICS = 4000
#: Closing sweeps after the first ranking, at most, for hands of 4 and 5 fingers, while grasps are left to find
#: and time to find them: each its own POSES poses (closing.POSES), verified before the next is drawn. (On 20
#: failed 3-finger plans -- robotiq-3f, jaco-3f, procedural -- 12 more sweeps found no grasp: not used there.)
SWEEP_ROUNDS = 12
#: The sweeps stop after this many rounds in a row found no grasp (the cloud is not one they serve; for 4 and
#: 5 fingers the drawn sets come next).
SWEEP_PATIENCE = 3
#: With ``shape_order`` (and in the service's baseline), this many of the first ranking's sets are put in the hand's
#: shape order (:func:`unigrasp.grasp.reach.in_shape_order`).
SHAPE_HEAD = 256
#: Sets whose force closure is computed at a time when a ranking has a deadline (about 0.13 s for five fingers):
#: the drawn phase's 20 000 five-finger sets take 2.6 s, more than it may have left.
CLOSURE_CHUNK = 1000


@dataclass
class PlanResult:
    """Grasps best first, how many candidates the oracle checked, the stage counts, and the time (ms)."""

    grasps: list[Grasp]
    candidates_evaluated: int
    candidates_in_closure: int
    timed_out: bool
    timing_ms: dict[str, float] = field(default_factory=dict)
    stats: VerifyStats = field(default_factory=VerifyStats)


#: The ``source`` of every ranking this module makes (the response's per-grasp ``source``).
SOURCE = "baseline"


@dataclass
class Ranking:
    """Contact sets best first. sets : (K, k) cloud indices; scores : (K,); fc, quality : (K,) force closure;
    source : the ranker that made it, given to its grasps by :func:`verify_rankings` ("" leaves them as they are);
    point_scores : (L,) a score per cloud point where the ranker has one (the network's stage 1), else None."""

    sets: np.ndarray
    scores: np.ndarray
    fc: np.ndarray
    quality: np.ndarray
    enumerated: int
    source: str = ""
    point_scores: np.ndarray | None = None

    def reordered(self, order: np.ndarray) -> Ranking:
        """The sets at ``order`` (indices into this ranking, all or some of them), the scores made non-increasing
        along it (a running minimum), as every ranker's."""
        return Ranking(self.sets[order], np.minimum.accumulate(self.scores[order]), self.fc[order],
                       self.quality[order], self.enumerated, self.source)


def draw_sets(L: int, k: int, n: int, seed: int) -> np.ndarray:
    """n distinct-index k-sets drawn uniformly (for hands beyond the paper's heuristics)."""
    rng = np.random.default_rng(seed)
    sets = np.sort(rng.integers(0, L, size=(n * 2, k)), axis=1)
    sets = np.unique(sets[(np.diff(sets, axis=1) > 0).all(axis=1)], axis=0)
    return sets[rng.permutation(len(sets))[:n]]


def _interleave(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """first[0], second[0], first[1], second[1], ... then the rest of the longer one (1-D index arrays)."""
    rank = np.concatenate([2 * np.arange(len(first)), 2 * np.arange(len(second)) + 1])
    return np.concatenate([first, second])[np.argsort(rank, kind="stable")]


def unranked(sets: np.ndarray, ranked: np.ndarray) -> np.ndarray:
    """Indices, ascending, of the rows of ``sets`` (K, k) whose points are no row of ``ranked`` (R, k) and no
    earlier row of ``sets``."""
    k = sets.shape[1]
    both = np.concatenate([ranked.reshape(-1, k), sets]).astype(np.int64)
    _, first = np.unique(np.sort(both, axis=1), axis=0, return_index=True)
    return np.sort(first[first >= len(both) - len(sets)]) - (len(both) - len(sets))


def merge_candidates(proposed: np.ndarray, heuristic: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Proposals (P, k) then the heuristic sets (H, k) whose points are not a proposal's, and the source of
    each row (True = proposal). Proposals keep their finger order; duplicates among them are dropped too."""
    k = heuristic.shape[1] if heuristic.ndim == 2 else proposed.shape[1]
    sets = np.concatenate([proposed.reshape(-1, k), heuristic.reshape(-1, k)]).astype(np.int64)
    keep = unranked(sets, sets[:0])  # the first occurrence of each point set: proposals come first
    return sets[keep], keep < len(proposed)


def baseline_proposals(hand: Hand, cloud: Cloud, max_sets: int, *, seed: int = 0,
                       support_plane: tuple[np.ndarray, float] | None = None, deadline: float | None = None,
                       shape_seed: int | None = None) -> np.ndarray:
    """The baseline's hand-driven sets (M, k), at most ``max_sets`` (and the closing sweeps' on top):
    :func:`propose` over its usual shapes, and (2 and 3 fingers; 4 and 5 get more closing sweeps in
    :func:`plan_baseline` instead) when fewer than MIN_CLOSED_PROPOSALS of those are in force closure, then
    over MORE_CONFIGS shapes too (appended; a set both find appears twice, the merge drops the
    second); then, for 3 to 5 fingers, the sets where the hand closed on the cloud
    (:func:`unigrasp.grasp.closing.closing_sets`). ``deadline`` (``time.perf_counter()`` seconds): the
    proposals stop there between two configurations and the sweep between two chunks of poses, and a step not
    begun by then is left out. ``shape_seed``: :func:`propose`'s."""
    def before() -> bool:
        return deadline is None or time.perf_counter() < deadline

    prop = propose(hand, cloud.points, cloud.normals, seed=seed, max_sets=max_sets, support_plane=support_plane,
                   deadline=deadline, shape_seed=shape_seed)
    if (before() and hand.n_fingers <= 3 and len(prop) < max_sets
            and np.count_nonzero(closure_of(cloud, prop)[0]) < MIN_CLOSED_PROPOSALS):
        more = propose(hand, cloud.points, cloud.normals, seed=seed, max_sets=max_sets, support_plane=support_plane,
                       configs=MORE_CONFIGS, deadline=deadline, shape_seed=shape_seed)
        prop = np.concatenate([prop, more])[:max_sets]
    if before() and CLOSING_MIN <= hand.n_fingers <= CLOSING_MAX:
        swept = closing_sets(hand, cloud.points, cloud.normals, seed=seed, support_plane=support_plane,
                             deadline=deadline)
        prop = np.concatenate([prop, swept[:max_sets]])
    return prop


def rank_baseline(hand: Hand, cloud: Cloud, *, seed: int = 0, max_candidates: int = MAX_CANDIDATES,
                  proposals: bool = True, heuristics: bool = True,
                  support_plane: tuple[np.ndarray, float] | None = None, deadline: float | None = None,
                  shape_seed: int | None = None) -> Ranking:
    """The baseline's ranking: heuristic (or, for 4 and 5 fingers, drawn) sets and the hand's own sets
    (:func:`baseline_proposals`) in force closure, each by quality, interleaved -- for 4 and 5 fingers the
    hand's first (see the module docstring). ``proposals=False``: the heuristics alone, by quality;
    ``heuristics=False``: the hand's sets alone. The scores are the qualities' running minimum along the
    ranking (non-increasing, as a ranker's scores).

    ``enumerated`` counts the sets of both sources after the merge (API ``stats.candidates``). With a
    ``support_plane`` the proposals are only those the hand can take from above it (see ``propose``).
    ``deadline`` (``time.perf_counter()`` seconds): the hand's sets stop there (:func:`baseline_proposals`), and the
    force closure runs CLOSURE_CHUNK sets at a time and stops there; the sets it did not reach are left out (and
    not counted in ``enumerated``). ``shape_seed``: the hand's configurations' seed (:func:`propose`; None:
    ``seed``).
    """
    k = hand.n_fingers
    # Draw chunks sized to the need: a small candidate budget is met by one small chunk of draws.
    chunk = int(min(250_000, max(50_000, 50 * max_candidates)))
    heur = (np.zeros((0, k), dtype=np.int64) if not heuristics
            else enumerate_candidates(cloud.points, cloud.normals, k, max_candidates=max_candidates, seed=seed,
                                      chunk=chunk) if k <= 3 else draw_sets(len(cloud.points), k, max_candidates, seed))
    n_prop = min(MAX_PROPOSALS, max(max_candidates // 2, 1))
    prop = (baseline_proposals(hand, cloud, n_prop, seed=seed, support_plane=support_plane, deadline=deadline,
                               shape_seed=shape_seed)
            if proposals and MIN_FINGERS <= k <= MAX_FINGERS else np.zeros((0, k), dtype=np.int64))
    sets, from_hand = merge_candidates(prop, heur)
    if deadline is None:
        fc, quality = closure_of(cloud, sets)
    else:
        sets, from_hand, fc, quality = _closure_until(cloud, sets, from_hand, deadline)
    by_quality = np.flatnonzero(fc)[np.argsort(-quality[fc], kind="stable")]
    hand_first, other = by_quality[from_hand[by_quality]], by_quality[~from_hand[by_quality]]
    order = _interleave(hand_first, other) if k <= 3 else np.concatenate([hand_first, other])
    # The score falls with the rank, as for every ranker (responses are best score first): the quality, made
    # non-increasing along the interleaved order (a running minimum); without proposals it is the quality.
    scores = np.minimum.accumulate(quality[order]) if len(order) else quality[order]
    return Ranking(sets[order], scores, fc[order], quality[order], len(sets), SOURCE)


def _closure_until(cloud: Cloud, sets: np.ndarray, from_hand: np.ndarray, deadline: float
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The sets (and their from_hand flags) whose force closure was computed before ``deadline``, with it: the
    hand's sets (first, from :func:`merge_candidates`) whatever the time, since they are few (a 5-finger hand's
    750 take about 25 ms) and the ranking was made for them; then the drawn or heuristic ones a chunk at a time."""
    n_hand = int(np.count_nonzero(from_hand))
    fc, q = closure_of(cloud, sets[:n_hand]) if n_hand else (np.zeros(0, dtype=bool), np.zeros(0))
    fcs, qs = [fc], [q]
    done = n_hand
    while done < len(sets) and time.perf_counter() < deadline:  # chunks of sets, not candidates one by one
        fc, q = closure_of(cloud, sets[done:done + CLOSURE_CHUNK])
        fcs.append(fc)
        qs.append(q)
        done += len(fc)
    return sets[:done], from_hand[:done], np.concatenate(fcs), np.concatenate(qs)


def rank_sweeps(hand: Hand, cloud: Cloud, *, seed: int, support_plane: tuple[np.ndarray, float] | None = None,
                exclude: np.ndarray | None = None, deadline: float | None = None) -> Ranking:
    """One more closing sweep (:func:`unigrasp.grasp.closing.closing_sets` with its own ``seed``, stopped between
    chunks of poses at ``deadline``): its sets in force closure by quality, less those whose points are a row of
    ``exclude`` (sets already ranked)."""
    k = hand.n_fingers
    swept = closing_sets(hand, cloud.points, cloud.normals, seed=seed, support_plane=support_plane, deadline=deadline)
    if exclude is not None and len(swept):
        swept = swept[unranked(swept, exclude)]
    fc, quality = closure_of(cloud, swept) if len(swept) else (np.zeros(0, dtype=bool), np.zeros(0))
    order = np.flatnonzero(fc)[np.argsort(-quality[fc], kind="stable")]
    scores = np.minimum.accumulate(quality[order]) if len(order) else quality[order]
    return Ranking(swept[order].reshape(-1, k), scores, fc[order], quality[order], len(swept), SOURCE)


@dataclass
class LaterRankings:
    """The rankings after the first (module docstring). For 4 and 5 fingers: up to ``rounds`` more closing
    sweeps (:func:`rank_sweeps`, seeds ``seed + 1``, ``seed + 2``, ...) while they find grasps -- they stop
    after SWEEP_PATIENCE in a row found none -- then, with ``drawn``, the uniformly drawn sets
    (:func:`rank_baseline` without proposals). For 3 fingers, with ``drawn``: the object's heuristic sets,
    ``max_candidates`` of them, less those ranked already (the first ranking has FIRST_HEURISTICS). Hands of
    2 fingers get none. A caller verifies each ranking and asks for the next with :meth:`next` while it has
    grasps left to find and time."""

    hand: Hand
    cloud: Cloud
    seed: int = 0
    max_candidates: int = MAX_CANDIDATES
    support_plane: tuple[np.ndarray, float] | None = None
    rounds: int = SWEEP_ROUNDS
    drawn: bool = True
    #: ``time.perf_counter()`` seconds by which the drawn sets' force closure stops (None: it runs to the end)
    deadline: float | None = None
    _ranked: list[np.ndarray] = field(default_factory=list)
    _round: int = 0
    _idle: int = 0

    def _sweeps_left(self) -> bool:
        k = self.hand.n_fingers
        return 3 < k <= CLOSING_MAX and self._round < self.rounds and self._idle < SWEEP_PATIENCE

    def left(self) -> bool:
        """May :meth:`next` still give a ranking?"""
        return self.hand.n_fingers >= 3 and (self.drawn or self._sweeps_left())

    def next(self, last: Ranking, found: int, until: float | None = None) -> Ranking | None:
        """The next ranking after ``last`` (the one before, which gave ``found`` valid grasps), or None; the drawn
        sets' force closure and a sweep stop at ``until`` or the plan's ``deadline``, the earlier."""
        k = self.hand.n_fingers
        if k < 3:
            return None
        self._ranked.append(last.sets)
        self._idle = self._idle + 1 if self._round and not found else 0
        stop = min((t for t in (until, self.deadline) if t is not None), default=None)
        if self._sweeps_left():
            self._round += 1
            return rank_sweeps(self.hand, self.cloud, seed=self.seed + self._round, support_plane=self.support_plane,
                               exclude=np.concatenate(self._ranked), deadline=stop)
        if self.drawn:
            self.drawn = False
            rest = rank_baseline(self.hand, self.cloud, seed=self.seed, max_candidates=self.max_candidates,
                                 support_plane=self.support_plane, proposals=False, deadline=stop)
            return excluding(rest, np.concatenate(self._ranked)) if k == 3 else rest
        return None


def excluding(ranking: Ranking, ranked: np.ndarray) -> Ranking:
    """``ranking`` less the sets whose points are a row of ``ranked``, in the same order, its scores the running
    minimum of the qualities kept."""
    keep = unranked(ranking.sets, ranked)
    q = ranking.quality[keep]
    return Ranking(ranking.sets[keep], np.minimum.accumulate(q) if len(q) else q, ranking.fc[keep], q,
                   ranking.enumerated, ranking.source)


def by_point_scores(ranking: Ranking, point_scores: np.ndarray, head: int) -> Ranking:
    """``ranking`` with its first ``head`` sets in force closure (and those not in closure among them) in the
    order of the sum of their points' ``point_scores`` (L,), highest first (stable), the rest after them as
    they were; the scores made non-increasing along it (a running minimum), as every ranker's."""
    closed = np.flatnonzero(ranking.fc)
    if len(closed) < 2 or head < 2:
        return ranking
    n = int(closed[min(head, len(closed)) - 1]) + 1
    total = np.asarray(point_scores, dtype=float)[ranking.sets[:n]].sum(axis=1)
    return ranking.reordered(np.concatenate([np.argsort(-total, kind="stable"), np.arange(n, len(ranking.sets))]))


class Later(Protocol):
    """Rankings to verify after a first one (:class:`LaterRankings`; the service's network has its own)."""

    def left(self) -> bool: ...

    def next(self, last: Ranking, found: int, until: float | None = None) -> Ranking | None:
        """The ranking after ``last``, or None; ``until``: a ``time.perf_counter()`` time its ranking should stop
        by, where it can (a ranking that cannot stop part way ignores it)."""
        ...


#: :func:`verify_rankings` gives every ranking its quick pass before any ranking's full search (the oracle's, on the
#: sets a quick pass rejected). A set's full search costs about 13 quick checks, and where a list's quick pass
#: leaves grasps missing its rejects seldom hold many: on one of the Shadow's clouds the network list's full search
#: found 2 valid sets in 4.4 s, where the quick pass over the baseline's ranking after it found 8 in 0.6 s
#: (docs/RESULTS.md "Code A/B", session 31).
DEFER_FULL_SEARCH = True


@dataclass
class Chained:
    """What :func:`verify_rankings` found: grasps best first (scores falling along all the rankings), sets
    checked, the stage counts, sets enumerated and ranked over all rankings, and the time spent ranking the
    later ones and verifying (ms)."""

    grasps: list[Grasp]
    evaluated: int
    stats: VerifyStats
    enumerated: int
    ranked: int
    rank_ms: float
    verify_ms: float


def verify_rankings(hand: Hand, cloud: Cloud, first: Ranking, later: Later | None, *, top_k: int,
                    deadline: float, support_plane: tuple[np.ndarray, float] | None = None, seed: int = 0,
                    batch: int = BATCH, first_batch: int | None = None, quick_first: bool = True,
                    search_unreached_first: bool = True, defer_full_search: bool | None = None) -> Chained:
    """Verify ``first`` (:func:`unigrasp.grasp.verify.verify_ranked`), then while fewer than ``top_k`` are
    valid and there is time for it before ``deadline`` (as long as the last later ranking took), each next
    ranking of ``later``, which may take LATER_SHARE of the time left (``Later.next(until=...)``; the rest is
    for verifying what it ranked). A grasp's score is at most the one before it (the baseline's score is the
    quality's running minimum along all its rankings). ``search_unreached_first=False``: ``first`` gets no
    full search if its quick pass's IK solved none of its sets (``verify_ranked(search_unreached=False)``).

    ``defer_full_search`` (with ``later``; None: :data:`DEFER_FULL_SEARCH`): each ranking gets its quick pass only,
    and the sets they reject get the full search after the last ranking, ranking by ranking in their order (each
    in ``verify_ranked``'s order: near misses first), while time is left."""
    grasps: list[Grasp] = []
    stats = VerifyStats()
    evaluated = enumerated = ranked = 0
    rank_ms = verify_ms = 0.0
    ranking: Ranking | None = first
    last_s = 0.0  # how long the last later ranking took: one that would not end before the deadline is not begun
    pace = Pace()  # the oracle's seconds per set, measured by each verification for the next
    defer = (DEFER_FULL_SEARCH if defer_full_search is None else defer_full_search) and later is not None
    deferred: list[tuple[Ranking, np.ndarray]] = []  # each ranking's quick rejects, not searched yet
    while ranking is not None:  # a few rankings, not candidates
        t0 = time.perf_counter()
        done = verify_ranked(hand, cloud, ranking.sets, ranking.scores, top_k=top_k - len(grasps), deadline=deadline,
                             support_plane=support_plane, seed=seed, batch=batch, closure=(ranking.fc, ranking.quality),
                             first_batch=first_batch, quick_first=quick_first,
                             search_unreached=search_unreached_first or ranking is not first, pace=pace,
                             full_search=not defer)
        t1 = time.perf_counter()
        verify_ms += (t1 - t0) * 1e3
        for g in done.grasps:
            g.source = ranking.source or g.source
        grasps += done.grasps
        evaluated += done.evaluated
        enumerated += ranking.enumerated
        ranked += len(ranking.sets)
        stats = stats.merged(done.stats)
        if len(done.deferred):
            deferred.append((ranking, done.deferred))
        if later is None or len(grasps) >= top_k or stats.timed_out:
            break
        if t1 + last_s > deadline:
            stats.timed_out = later.left()
            break
        ranking = later.next(ranking, len(done.grasps), until=ranking_stop(t1, deadline))
        last_s = time.perf_counter() - t1
        rank_ms += last_s * 1e3
    for r, idx in deferred:  # the full searches, ranking by ranking
        if len(grasps) >= top_k or time.perf_counter() >= deadline:
            break
        t0 = time.perf_counter()
        done = verify_ranked(hand, cloud, r.sets[idx], r.scores[idx], top_k=top_k - len(grasps), deadline=deadline,
                             support_plane=support_plane, seed=seed, batch=batch, closure=(r.fc[idx], r.quality[idx]),
                             quick_first=False, pace=pace)
        verify_ms += (time.perf_counter() - t0) * 1e3
        for g in done.grasps:
            g.source = r.source or g.source
        grasps += done.grasps
        # the sets were counted with their ranking: only what the full search adds to them
        stats = stats.merged(VerifyStats(ik_solved=done.stats.ik_solved, collision_free=done.stats.collision_free,
                                         timed_out=done.stats.timed_out or stats.timed_out))
    for a, b in pairwise(grasps):
        b.score = min(b.score, a.score)
    return Chained(grasps, evaluated, stats, enumerated, ranked, rank_ms, verify_ms)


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
    quick_first: bool = True,
    sweep_rounds: int | None = None,
    shape_order: bool = False,
) -> PlanResult:
    """Plan up to ``top_k`` IK-verified grasps of one cloud. points : (P, 3); normals : (P, 3) outward or None.

    ``quick_first``: the sets are checked with the IK's first seeds, and the oracle's full search only runs on
    those that fail, once the ranking runs out (``unigrasp.grasp.verify.verify_ranked``). ``sweep_rounds``:
    closing sweeps after the first ranking, at most (default SWEEP_ROUNDS; 0: none). ``shape_order``: the first
    ranking's first SHAPE_HEAD sets in the hand's shape order, as the service's baseline
    (:func:`unigrasp.grasp.reach.in_shape_order`; 3 fingers)."""
    t0 = time.perf_counter()
    pts = np.asarray(points, dtype=float)
    nrm = estimate_normals(pts) if normals is None else np.asarray(normals, dtype=float)
    cloud = Cloud(pts, nrm)
    t_pre = time.perf_counter()
    # The first ranking (for 4 and 5 fingers the hand's sets alone; for 3 with FIRST_HEURISTICS heuristic sets),
    # then the later ones while grasps are left to find: for 4 and 5 fingers more closing sweeps, each verified
    # before the next is drawn, and last the drawn sets (their force closure costs ~2.6 s for 20 000 five-finger
    # sets, and they are rarely reachable); for 3 the rest of the heuristic sets.
    later = LaterRankings(hand, cloud, seed=seed, max_candidates=max_candidates, support_plane=support_plane,
                          rounds=SWEEP_ROUNDS if sweep_rounds is None else sweep_rounds, deadline=t0 + timeout_s)
    k = hand.n_fingers
    first = rank_baseline(hand, cloud, seed=seed, max_candidates=min(max_candidates, FIRST_HEURISTICS) if k == 3
                          else max_candidates, support_plane=support_plane, heuristics=k <= 3)
    if shape_order:
        from unigrasp.grasp.reach import in_shape_order  # reach builds on this module's Ranking

        first = in_shape_order(hand, cloud, first, SHAPE_HEAD, drop=True)
    t_rank = time.perf_counter()
    done = verify_rankings(hand, cloud, first, later, top_k=top_k, deadline=t0 + timeout_s,
                           support_plane=support_plane, seed=seed, batch=batch, quick_first=quick_first)
    done.stats.candidates = done.enumerated
    t_end = time.perf_counter()
    timing = {"preprocess": (t_pre - t0) * 1e3, "candidates": (t_rank - t_pre) * 1e3 + done.rank_ms,
              "ik": done.verify_ms, "total": (t_end - t0) * 1e3}
    return PlanResult(done.grasps, done.evaluated, done.ranked, done.stats.timed_out, timing, done.stats)
