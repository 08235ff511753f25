"""Verify ranked contact sets in rank order with the validity oracle, until enough are valid or time is up.

Every grasp path is "rank contact sets, then verify them in rank order": the ranker is the analytic
baseline (:mod:`unigrasp.grasp.baseline`) or the network (:mod:`unigrasp.inference`), the verifier is
this module. Force closure is decided for the whole ranked list at once (it is cheap and vectorised);
IK and collision (:func:`unigrasp.grasp.oracle.validate`) run on the sets in force closure, a batch at
a time, best ranked first. The counts of what each stage let through are returned as
:class:`VerifyStats`, so a caller that gets no grasps can say why.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field, fields

import numpy as np

from unigrasp.constants import CONTACT_TOL_M
from unigrasp.geometry import unit_plane
from unigrasp.grasp.clearance import clears_support
from unigrasp.grasp.force_closure import force_closure
from unigrasp.grasp.ik import RETRY_SEEDS as IK_RETRY_SEEDS
from unigrasp.grasp.ik import pad_offsets
from unigrasp.grasp.oracle import COLLISION_RETRIES, Cloud, validate
from unigrasp.grasp.response import Grasp
from unigrasp.hands.model.hand import Hand

#: Candidates handed to the oracle per batch, at most.
BATCH = 64
#: The service's first batch (``first_batch``): FIRST_BATCH_PER_GRASP x top_k sets, at least MIN_FIRST_BATCH; each
#: next one twice the last, up to the batch size. The compiled IK costs per candidate, and a good ranking's first
#: sets are often enough (a fixed 64 checks 64 sets for a request that needs its first 12).
FIRST_BATCH_PER_GRASP, MIN_FIRST_BATCH = 2, 8


@dataclass(frozen=True)
class Effort:
    """How hard the oracle searches for a valid solution of each set (:func:`unigrasp.grasp.oracle.validate`)."""

    ik_retry_seeds: int = IK_RETRY_SEEDS
    collision_retries: int = COLLISION_RETRIES
    #: The IK's finger orders (``solve_ik``'s ``orders``; they matter from 4 fingers on).
    ik_orders: str = "both"


#: The oracle's own effort: its definition of valid.
FULL_EFFORT = Effort()
#: The quick pass of ``verify_ranked(quick_first=True)``: the IK's first seeds (every finger-to-contact
#: assignment, from 4 fingers in one pass over every order) and no collision retries
#: (:func:`unigrasp.grasp.oracle.validate`). Every grasp it finds is a real solution; what it misses goes to
#: the full search.
QUICK_EFFORT = Effort(ik_retry_seeds=0, collision_retries=0, ik_orders="union")


#: The full search after the quick pass takes first the sets whose quick attempt brought every fingertip within
#: this of its contact (the IK's best attempt's ``residual``: solved but colliding, or missed by the normals or
#: by little), each group in rank order; 0 keeps plain rank order. Measured on the service benchmark's clouds
#: (docs/RESULTS.md "Full search order"): most of the full search's valid sets are among them.
NEAR_MISS_M = CONTACT_TOL_M


#: An unmeasured effort's seconds per set are estimated at this many times the IK problems' ratio
#: (:meth:`Pace.of`): a retry starts from a drawn seed, farther off than the first seeds, and runs more
#: iterations; the full search also tries each finger order apart where the quick pass takes their union.
ESTIMATE_MARGIN = 2.0
#: Near the deadline a batch takes at most this share of the sets that fit in the time left at the pace
#: (at least one), so a pace that is off (a set's cost varies severalfold) is corrected by the next batch's
#: measure before the deadline, not after it.
SHARE_OF_TIME_LEFT = 0.5


@dataclass
class Pace:
    """Seconds per set of each :class:`Effort`, the least batch rate measured so far in one request; its
    verification passes share it (``verify_ranked(pace=...)``), so the first batch of a later pass is cut to the
    time left too.

    An effort not yet measured in the request is estimated from one that was, times the ratio of the IK
    problems each poses a set that fails (:func:`problems`) and ESTIMATE_MARGIN: the full search after the quick
    pass costs 15 to 26 times as much per set (the Shadow and the allegro at a 1 s budget, docs/RESULTS.md
    "Verification pace"), so its first batch, uncut, could run far past the deadline.
    """

    per_set: dict[Effort, float] = field(default_factory=dict)

    def of(self, effort: Effort) -> float | None:
        """The known or estimated seconds per set of ``effort``; None when nothing has been measured yet.

        A measured effort's least rate is floored at what an effort with fewer IK problems measured, times
        their ratio: the full search takes the quick pass's near misses first, which it solves at once, so its
        first batch can cost a fifth of what the sets after it do (2.8 against 14 ms a set on the Inspire
        hand)."""
        floor = max((s * problems(effort) / problems(e) for e, s in self.per_set.items()
                     if problems(e) < problems(effort)), default=None)
        if effort in self.per_set:
            return self.per_set[effort] if floor is None else max(self.per_set[effort], floor)
        return None if floor is None else floor * ESTIMATE_MARGIN

    def sets_before(self, effort: Effort, seconds_left: float) -> int | None:
        """How many sets of ``effort`` end within ``seconds_left`` at this pace (0: not even one, so none is
        begun); None when nothing has been measured yet."""
        per_set = self.of(effort)
        return None if per_set is None else int(seconds_left / max(per_set, 1e-9))

    def record(self, effort: Effort, seconds_per_set: float) -> None:
        known = self.per_set.get(effort)
        self.per_set[effort] = seconds_per_set if known is None else min(known, seconds_per_set)


def problems(effort: Effort) -> int:
    """IK problems an effort may pose a set that fails: its first seeds and each IK retry, again in each collision
    retry round. A cost ratio between efforts, not a count (the oracle stops at the first valid solution)."""
    return (1 + effort.ik_retry_seeds) * (1 + effort.collision_retries)


def first_batch_for(top_k: int) -> int:
    """The service's first batch size for a request of ``top_k`` grasps."""
    return max(MIN_FIRST_BATCH, FIRST_BATCH_PER_GRASP * top_k)


def _first_size(batch: int, first: int | None) -> int:
    """The first batch's size: ``batch``, or ``first`` clipped to 1..batch; each next one doubles, up to ``batch``."""
    return batch if first is None else max(1, min(batch, first))


def batch_sizes(total: int, batch: int = BATCH, first: int | None = None) -> list[int]:
    """The sizes of the successive batches that cover ``total`` ranked sets: all ``batch``, or from ``first``
    doubling up to ``batch``."""
    sizes: list[int] = []
    size = _first_size(batch, first)
    done = 0
    while done < total:
        sizes.append(min(size, total - done))
        done += sizes[-1]
        size = min(batch, 2 * size)
    return sizes


@dataclass
class VerifyStats:
    """What each stage let through (API.md ``stats``).

    candidates : ranked sets; force_closure : of them, in force closure; ik_solved, collision_free :
    of the sets the oracle reached before stopping; timed_out : the time budget ran out first.
    below_support : of the sets in force closure, those with a contact more than CONTACT_TOL_M below
    the support plane (no hand reaches it without entering the table); too_low : of them, those with a
    contact too close to the plane for any of this hand's fingers (:mod:`unigrasp.grasp.clearance`), not
    given to the oracle. Neither is part of API.md ``stats``; they feed the hints of
    :mod:`unigrasp.grasp.explain`.
    """

    candidates: int = 0
    force_closure: int = 0
    ik_solved: int = 0
    collision_free: int = 0
    timed_out: bool = False
    below_support: int = 0
    too_low: int = 0

    def merged(self, other: VerifyStats) -> VerifyStats:
        """The counts of two verifications of disjoint candidate lists, one after the other (``timed_out``:
        the later one's)."""
        counts = {f.name: getattr(self, f.name) + getattr(other, f.name) for f in fields(self) if f.name != "timed_out"}
        return VerifyStats(**counts, timed_out=other.timed_out)

    def as_dict(self) -> dict[str, int | bool]:
        """The API's ``stats`` object (API.md): exactly its five keys."""
        return {k: v for k, v in asdict(self).items() if k in API_STATS}


#: The keys of API.md ``stats``.
API_STATS = ("candidates", "force_closure", "ik_solved", "collision_free", "timed_out")


def below_support(cloud: Cloud, sets: np.ndarray, support_plane: tuple[np.ndarray, float] | None) -> np.ndarray:
    """(K,) bool: the (K, k) index sets with a contact more than CONTACT_TOL_M below the support plane."""
    if support_plane is None or not len(sets):
        return np.zeros(len(sets), dtype=bool)
    normal, offset = unit_plane(support_plane)
    height = cloud.points[sets] @ normal - offset  # (K, k)
    return (height < -CONTACT_TOL_M).any(axis=1)


@dataclass
class Verified:
    """Valid grasps in rank order, how many sets the oracle checked, the stage counts, the time (ms)."""

    grasps: list[Grasp]
    evaluated: int
    stats: VerifyStats
    ms: float = 0.0
    order: list[int] = field(default_factory=list)
    #: With ``verify_ranked(full_search=False)``: the sets (indices into those given) the quick pass rejected, in the
    #: order the full search would take them (near misses first, each part in rank order), for the caller's.
    deferred: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))


def closure_of(cloud: Cloud, sets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Force closure and quality of (K, k) index sets on the cloud -> fc : (K,) bool, quality : (K,)."""
    if not len(sets):
        return np.zeros(0, dtype=bool), np.zeros(0)
    return force_closure(cloud.points[sets], cloud.normals[sets], centroid=cloud.centroid, radius=cloud.radius)


def verify_ranked(
    hand: Hand,
    cloud: Cloud,
    sets: np.ndarray,
    scores: np.ndarray,
    *,
    top_k: int,
    deadline: float,
    support_plane: tuple[np.ndarray, float] | None = None,
    seed: int = 0,
    batch: int = BATCH,
    closure: tuple[np.ndarray, np.ndarray] | None = None,
    first_batch: int | None = None,
    quick_first: bool = False,
    search_unreached: bool = True,
    pace: Pace | None = None,
    full_search: bool = True,
) -> Verified:
    """Check ranked sets best first until ``top_k`` are valid or ``time.perf_counter()`` passes ``deadline``.

    sets : (K, k) cloud indices in rank order (finger order is free: IK tries the assignments);
    scores : (K,) the ranker's scores; closure : (fc, quality) for the sets if the ranker already has them.
    Batches hold ``batch`` sets, or start at ``first_batch`` and double up to ``batch`` (:func:`batch_sizes`).
    Each returned :class:`Grasp` has its contacts in finger order (``indices[i]`` is touched by finger i).

    ``quick_first`` (the service): the first pass checks each set with the IK's first seeds only, no
    retries (:data:`QUICK_EFFORT`); only when the list runs out before ``top_k`` are valid do the sets it
    rejected get the oracle's full search, in rank order, while time remains. A set the quick pass
    rejects costs the full search dozens of IK problems; with a ranked list of hundreds, the next sets
    are the cheaper place to look. The full search takes the quick pass's near misses first (NEAR_MISS_M).
    The grasps come back in rank order either way.

    ``search_unreached=False`` (the service's network list): no full search where the quick pass's IK solved
    none of the list's sets. Such a list is out of the hand's reach: the network's lists for hands unlike
    the ones it was trained on (the held-out Inspire, Fourier and PSYONIC hands: 0 of 256 sets solved on each
    of 18 clouds, and the full search then solved none either, in 1.1-3.0 s each), where the sets the baseline
    ranks next, the hand's own, are the place to look.

    Each batch is cut to SHARE_OF_TIME_LEFT of what fits before the deadline at the request's :class:`Pace`
    (``pace``: shared by the calls of one request; a new one by default), and no set is begun that would not
    end before it.

    ``full_search=False``: the quick pass alone; the sets the full search would take come back as
    ``Verified.deferred``, in its order, for the caller to search later (:func:`unigrasp.grasp.baseline.verify_rankings`
    checks the next rankings' quick passes first).
    """
    t0 = time.perf_counter()
    pace = Pace() if pace is None else pace
    sets = np.asarray(sets, dtype=int).reshape(-1, hand.n_fingers)
    fc, quality = closure if closure is not None else closure_of(cloud, sets)
    stats = VerifyStats(candidates=len(sets), force_closure=int(np.count_nonzero(fc)))
    todo = np.flatnonzero(fc)  # rank order is kept: flatnonzero is ascending
    stats.below_support = int(np.count_nonzero(below_support(cloud, sets[todo], support_plane)))
    # Sets with a contact too close to the table for any finger skip the oracle (it would reject them).
    clear = clears_support(hand, cloud.points, cloud.normals, sets[todo], support_plane)
    stats.too_low = int(np.count_nonzero(~clear))
    todo = todo[clear]
    found: dict[int, Grasp] = {}  # ranked set -> its grasp
    solved = np.zeros(len(sets), dtype=bool)  # sets some pass solved by IK (counted once in stats)

    def check(queue: np.ndarray, effort: Effort) -> tuple[int, np.ndarray, np.ndarray]:
        """Verify ``queue`` in batches until top_k are found or time is up -> (sets checked, those not valid,
        their IK's best attempt's largest tip-to-contact miss in metres)."""
        missed: list[np.ndarray] = []
        misses: list[np.ndarray] = []
        checked = start = 0
        size = _first_size(batch, first_batch)  # batch_sizes' schedule, each batch cut to the time left
        while start < len(queue):
            now = time.perf_counter()
            # at the request's pace (each effort's least seconds per set so far: a small batch's share of the call's
            # fixed cost makes it look dearer; or estimated from another effort's) a batch is cut to what fits
            fit = pace.sets_before(effort, deadline - now)
            if now > deadline or fit == 0:
                stats.timed_out = True
                break
            n = min(size, len(queue) - start, len(queue) if fit is None else max(1, int(SHARE_OF_TIME_LEFT * fit)))
            chunk = queue[start:start + n]
            verdict = validate(hand, cloud, sets[chunk], support_plane=support_plane, seed=seed + start,
                               closure=(fc[chunk], quality[chunk]), ik_retry_seeds=effort.ik_retry_seeds,
                               collision_retries=effort.collision_retries, ik_orders=effort.ik_orders)
            pace.record(effort, (time.perf_counter() - now) / len(chunk))
            start += len(chunk)
            size = min(batch, 2 * size)
            checked += len(chunk)
            missed.append(chunk[~verdict.valid])
            miss = np.full(len(chunk), np.inf)
            if verdict.ik is not None:
                miss[verdict.ik_index] = verdict.ik.residual
            misses.append(miss[~verdict.valid])
            stats.ik_solved += int(np.count_nonzero(verdict.ik_success & ~solved[chunk]))
            solved[chunk] |= verdict.ik_success
            stats.collision_free += int(np.count_nonzero(verdict.valid))
            for b in np.flatnonzero(verdict.valid):
                sol = verdict.solution(int(b))
                assert sol is not None  # valid implies an IK solution
                R, t, x, assign, residual, pad = sol
                c = int(chunk[b])
                found[c] = Grasp(indices=sets[c][assign], R=R, t=t, x=x, quality=float(quality[c]),
                                 score=float(scores[c]), ik_error_m=residual, pads=pad_offsets(hand, pad))
                if len(found) >= top_k:
                    return checked, np.zeros(0, dtype=int), np.zeros(0)
        if not missed:
            missed, misses = [np.zeros(0, dtype=int)], [np.zeros(0)]
        return checked, np.concatenate(missed), np.concatenate(misses)

    deferred = np.zeros(0, dtype=int)
    evaluated, missed, miss_m = check(todo, QUICK_EFFORT if quick_first else FULL_EFFORT)
    reached = search_unreached or bool(solved.any())
    if quick_first and len(found) < top_k and not stats.timed_out and len(missed) and reached:
        # the full search, where the quick one failed: its near misses first (NEAR_MISS_M), each part in rank order
        queue = missed[np.argsort(~(miss_m < NEAR_MISS_M), kind="stable")]
        if full_search:
            check(queue, FULL_EFFORT)
        else:
            deferred = queue
    order = sorted(found)
    return Verified([found[c] for c in order], evaluated, stats, (time.perf_counter() - t0) * 1e3, order, deferred)


def unverified(sets: np.ndarray, scores: np.ndarray, quality: np.ndarray, top_k: int) -> list[Grasp]:
    """The first ``top_k`` ranked sets as grasps without IK (API ``ik: false``: no pose, no joints)."""
    n = min(top_k, len(sets))
    return [Grasp(indices=np.asarray(sets[i], dtype=int), R=None, t=None, x=None, quality=float(quality[i]),
                  score=float(scores[i]), ik_error_m=None) for i in range(n)]
