"""The grasp predictor: clean the cloud, rank contact sets, verify them in rank order.

    cloud -> check, units check, FPS to L, normals if absent -> ranker -> verify_ranked (IK filter)

The ranker is the network (:class:`unigrasp.inference.pssn.PSSNRanker`) or the analytic baseline
(:class:`BaselineRanker`), behind the same :class:`Ranker` protocol. Contact indices in the result
refer to the points as the caller gave them, whatever the cloud was reduced to.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

import unigrasp
from unigrasp.clouds.check import check_cloud, check_units
from unigrasp.clouds.fps import farthest_point_sample
from unigrasp.clouds.normals import estimate_normals
from unigrasp.constants import MAX_CLOUD_POINTS, N_POINTS
from unigrasp.grasp.baseline import (
    SHAPE_HEAD,
    LaterRankings,
    Ranking,
    by_point_scores,
    excluding,
    rank_baseline,
    ranking_stop,
    verify_rankings,
)
from unigrasp.grasp.oracle import Cloud
from unigrasp.grasp.proposals import SERVICE_SHAPE_SEED
from unigrasp.grasp.reach import in_shape_order
from unigrasp.grasp.response import Grasp
from unigrasp.grasp.verify import VerifyStats, closure_of, first_batch_for, unverified
from unigrasp.inference.hands import PreparedHand


class Ranker(Protocol):
    """Ranks contact sets of one cloud for one hand, best first."""

    name: str
    version: str

    def rank(self, prepared: PreparedHand, cloud: Cloud, *, seed: int,
             support_plane: tuple[np.ndarray, float] | None = None, deadline: float | None = None) -> Ranking:
        """``deadline``: a ``time.perf_counter()`` time the ranking should stop by, where it can stop part way
        (the baseline's can; a network's graph runs whole)."""
        ...


#: Candidate sets the service's baseline enumerates per cloud, by finger count. Two contacts: the antipodal
#: test is closed form (20 000 pairs in about 20 ms). Three and more: the force-closure quality of 20 000
#: triplets alone takes seconds on one core, 5-contact sets cost more still, and the verifier rarely
#: reaches past the best few hundred.
SERVICE_CANDIDATES = {2: 20_000, 3: 2000}
SERVICE_CANDIDATES_MANY = 500
#: The service's baseline gives the request's support plane to its hand-driven sets (proposals, closing
#: sweeps) from this many fingers on. Measured 2026-12-18, both ways in consecutive runs of
#: benchmarks/service.py: the 5-finger Shadow found 10 grasps on 50 % of requests with it against 33 %
#: without (p50 2034 against 2617 ms); panda-hand (p50 609 against 435 ms) and allegro-3f (1088 against
#: 960 ms) paid for the table test in their ranking and found as many (the verifier sees the plane anyway).
PLANE_AWARE_FINGERS = 4
#: After the network's list, the baseline's first NETWORK_ORDER_HEAD sets in force closure go in the order of
#: the network's stage-1 point scores summed over each set's points (:func:`by_point_scores`; for 3 fingers then
#: in shape order), from NETWORK_ORDER_FINGERS fingers on (a graph without point scores, the 2-finger one, leaves
#: the baseline's order). Chosen on the catalog hands of the choosing builds (docs/RESULTS.md "Network order of
#: the baseline's sets"), Top1 of the first set: allegro-3f 13.5 -> 63.1 %, jaco-3f 9.4 -> 20.8, robotiq-3f
#: 10.8 -> 21.6 (in shape order both ways), the allegro 13.3 -> 36.7, the Shadow 3.8 -> 15.4.
NETWORK_ORDER_FINGERS = 3
NETWORK_ORDER_HEAD = 256


@dataclass
class BaselineRanker:
    """The paper's analytic planner as a ranker: heuristics, force closure, sorted by quality."""

    name: str = "unigrasp-baseline"
    version: str = unigrasp.__version__
    max_candidates: int | None = None  # None: SERVICE_CANDIDATES for the hand's finger count
    # the first SHAPE_HEAD sets in the hand's shape order (3 fingers): the verifier rarely reaches past them, and
    # the query costs about 0.1 ms a set for the densest shape index (jaco-3f)
    shape_order: bool = True
    drop_misfits: bool = True  # and those that do not fit left out, where the shape index covers the hand

    def rank(self, prepared: PreparedHand, cloud: Cloud, *, seed: int,
             support_plane: tuple[np.ndarray, float] | None = None, point_scores: np.ndarray | None = None,
             deadline: float | None = None) -> Ranking:
        """For hands of PLANE_AWARE_FINGERS or more the hand's own sets are those it can take from above
        ``support_plane`` (when given); with fewer the plane is left to the verifier. ``point_scores`` (L,),
        where given: the first NETWORK_ORDER_HEAD sets in force closure go in the order of their summed point
        scores (:func:`by_point_scores`) before the shape order. ``deadline``: the ranking stops there, with the
        sets it reached (:func:`rank_baseline`)."""
        k = prepared.hand.n_fingers
        n = self.max_candidates or SERVICE_CANDIDATES.get(k, SERVICE_CANDIDATES_MANY)
        plane = support_plane if k >= PLANE_AWARE_FINGERS else None
        ranking = rank_baseline(prepared.hand, cloud, seed=seed, max_candidates=n, support_plane=plane,
                                deadline=deadline, shape_seed=SERVICE_SHAPE_SEED)
        if point_scores is not None:
            ranking = by_point_scores(ranking, point_scores, NETWORK_ORDER_HEAD)
        return (in_shape_order(prepared.hand, cloud, ranking, SHAPE_HEAD, drop=self.drop_misfits) if self.shape_order
                else ranking)

    def later(self, prepared: PreparedHand, cloud: Cloud, *, seed: int,
              support_plane: tuple[np.ndarray, float] | None = None) -> LaterRankings:
        """The rankings after :meth:`rank`'s, for 4 and 5 fingers: more closing sweeps while they find grasps
        (:class:`unigrasp.grasp.baseline.LaterRankings`; the drawn sets are in the first ranking already)."""
        plane = support_plane if prepared.hand.n_fingers >= PLANE_AWARE_FINGERS else None
        return LaterRankings(prepared.hand, cloud, seed=seed, support_plane=plane, drawn=False)


@dataclass
class AfterNetwork:
    """What the verifier gets once the network's list is spent with grasps still to find and time left: the
    baseline's ranking less the sets the network ranked, then the baseline's own later rankings. So method
    pssn finds no fewer grasps than the baseline would in what is left of the budget; each grasp's ``source``
    says which ranked it. Measured 2026-12-21 (docs/RESULTS.md "Service"): without it, the network's 256 sets
    held a median of 0.5 valid grasps for jaco-3f and 1 for robotiq-3f, where the baseline found 10 and 5.5.
    ``point_scores`` (L,): the network's stage-1 scores; from NETWORK_ORDER_FINGERS fingers on, the baseline's
    first ranking's head goes in their order (:func:`unigrasp.grasp.baseline.by_point_scores`, before the shape
    order of 3 fingers)."""

    prepared: PreparedHand
    cloud: Cloud
    seed: int = 0
    support_plane: tuple[np.ndarray, float] | None = None
    baseline: BaselineRanker = field(default_factory=BaselineRanker)
    point_scores: np.ndarray | None = None
    _later: LaterRankings | None = None

    def left(self) -> bool:
        return self._later is None or self._later.left()

    def next(self, last: Ranking, found: int, until: float | None = None) -> Ranking | None:
        if self._later is None:  # ``last`` is the network's ranking
            plane = self.support_plane
            self._later = self.baseline.later(self.prepared, self.cloud, seed=self.seed, support_plane=plane)
            order = self.point_scores if self.prepared.hand.n_fingers >= NETWORK_ORDER_FINGERS else None
            first = self.baseline.rank(self.prepared, self.cloud, seed=self.seed, support_plane=plane,
                                       point_scores=order, deadline=until)
            return excluding(first, last.sets)
        return self._later.next(last, found, until)


@dataclass
class Preprocessed:
    """The cloud the ranker sees and how it maps back.

    cloud : the (L', 3) points and unit normals used; index : (L',) their indices in the given points;
    normals : (N, 3) a unit normal per given point: the caller's, or estimated on the reduced cloud
    (zero at points that were not kept); normals_given : whether the caller sent normals.
    """

    cloud: Cloud
    index: np.ndarray
    normals: np.ndarray
    normals_given: bool


def preprocess(points: object, normals: object | None = None, *, n_points: int = N_POINTS,
               max_points: int = MAX_CLOUD_POINTS) -> Preprocessed:
    """Check a cloud from outside, refuse implausible units, reduce it to ``n_points`` by FPS, add normals.

    points : (N, 3) metres; normals : (N, 3) outward or None. Raises CloudFormatError (malformed) or
    ImplausibleCloudError (well formed but not an object in metres).
    """
    P, N = check_cloud(points, normals, max_points=max_points)
    check_units(P)
    index = np.arange(len(P))
    if len(P) > n_points:
        index = np.sort(farthest_point_sample(P, n_points))
    pts = P[index]
    if N is None:
        nrm = estimate_normals(pts)
        full = np.zeros_like(P)
        full[index] = nrm
    else:
        nrm, full = N[index], N
    return Preprocessed(Cloud(pts, nrm), index, full, N is not None)


@dataclass
class Prediction:
    """Grasps best first, with contact indices into the caller's points; normals : (N, 3) used per point
    (estimated ones where the caller sent none, zero where none was computed)."""

    grasps: list[Grasp]
    evaluated: int
    stats: VerifyStats
    normals: np.ndarray
    timing_ms: dict[str, float] = field(default_factory=dict)


def predict(
    prepared: PreparedHand,
    points: object,
    normals: object | None,
    ranker: Ranker,
    *,
    top_k: int = 10,
    ik: bool = True,
    timeout_s: float = 1.0,
    support_plane: tuple[np.ndarray, float] | None = None,
    seed: int = 0,
    started: float | None = None,
    n_points: int = N_POINTS,
    max_points: int = MAX_CLOUD_POINTS,
    first_batch: int | None = None,
    quick_first: bool = True,
    fallback: bool = True,
    search_unreached: bool = False,
    network_order: bool = True,
) -> Prediction:
    """Up to ``top_k`` grasps of one cloud, IK-verified unless ``ik`` is False.

    Verification starts with a batch of ``first_batch`` sets (default
    :func:`unigrasp.grasp.verify.first_batch_for` of ``top_k``; 0: every batch the full BATCH) and doubles.
    ``quick_first``: each set is checked with the IK's first seeds, and only the sets that fail get the
    oracle's full search, if the list runs out before ``top_k`` (see ``verify_ranked``).

    ``timeout_s`` counts from ``started`` (a ``time.perf_counter()`` value, e.g. when the request
    arrived; default now): verification stops when it is spent, with ``stats.timed_out`` set. The first ranking
    stops part way at its share of the time left (:func:`ranking_stop`, where the ranker can), as the later
    ones do.

    ``fallback``: a ranker other than the baseline is followed by the baseline's ranking while grasps are
    missing and time is left (:class:`AfterNetwork`). Unless ``search_unreached``, such a ranker's list gets
    no full search when the quick pass's IK solved none of its sets (``verify_ranked(search_unreached=False)``:
    the list is out of the hand's reach, and the baseline's sets come next). ``network_order``: the baseline's
    sets after the network's list go in the order of the network's point scores (:class:`AfterNetwork`, from
    NETWORK_ORDER_FINGERS fingers on, where the graph has them); False keeps the baseline's own order.
    """
    t0 = time.perf_counter()
    deadline = (t0 if started is None else started) + timeout_s
    pre = preprocess(points, normals, n_points=n_points, max_points=max_points)
    t1 = time.perf_counter()
    # the ranking may take its share of the budget (ranking_stop); the rest verifies (without IK, all of it)
    ranking = ranker.rank(prepared, pre.cloud, seed=seed, support_plane=support_plane,
                          deadline=ranking_stop(t1, deadline) if ik else None)
    t2 = time.perf_counter()
    later_ms = 0.0
    enumerated = ranking.enumerated
    if ik:
        # The baseline's hand may get later rankings (4 and 5 fingers: more closing sweeps) while grasps are
        # left to find; after the network's list, the baseline's (AfterNetwork).
        later = (ranker.later(prepared, pre.cloud, seed=seed, support_plane=support_plane)
                 if isinstance(ranker, BaselineRanker) else
                 AfterNetwork(prepared, pre.cloud, seed=seed, support_plane=support_plane,
                              point_scores=ranking.point_scores if network_order else None) if fallback else None)
        done = verify_rankings(prepared.hand, pre.cloud, ranking, later, top_k=top_k, deadline=deadline,
                               support_plane=support_plane, seed=seed,
                               first_batch=first_batch_for(top_k) if first_batch is None else first_batch or None,
                               quick_first=quick_first,
                               search_unreached_first=search_unreached or isinstance(ranker, BaselineRanker)
                               or not fallback)
        grasps, evaluated, stats, later_ms = done.grasps, done.evaluated, done.stats, done.rank_ms
        enumerated = done.enumerated
    else:
        fc, quality = (ranking.fc, ranking.quality) if len(ranking.fc) == len(ranking.sets) else closure_of(
            pre.cloud, ranking.sets)
        grasps = unverified(ranking.sets, ranking.scores, quality, top_k)
        for g in grasps:
            g.source = ranking.source
        evaluated = 0
        stats = VerifyStats(candidates=len(ranking.sets), force_closure=int(np.count_nonzero(fc)))
    stats.candidates = max(stats.candidates, enumerated)
    t3 = time.perf_counter()
    for g in grasps:  # back to the caller's indexing
        g.indices = pre.index[np.asarray(g.indices, dtype=int)]
    timing = {"preprocess": (t1 - t0) * 1e3, "network": (t2 - t1) * 1e3 + later_ms, "ik": (t3 - t2) * 1e3 - later_ms,
              "total": (t3 - (t0 if started is None else started)) * 1e3}
    return Prediction(grasps, evaluated, stats, pre.normals, timing)


def warm_up() -> float:
    """Run one small grasp request end to end (a generated 2-finger gripper, a box) so that the compiled
    kernels are built (or loaded from numba's cache) before the first real request. Returns seconds."""
    from unigrasp.hands.model.loader import load_hand
    from unigrasp.hands.sources.procedural import generate_grippers
    from unigrasp.inference.hands import prepare_hand

    t0 = time.perf_counter()
    name, urdf = next(iter(generate_grippers(1, seed=0)))
    prepared = prepare_hand(load_hand(urdf.encode(), filename=f"{name}.urdf"))
    g = np.linspace(-0.02, 0.02, 8)
    x, y = np.meshgrid(g, g)
    faces = []
    for axis in range(3):  # the six faces of a 4 cm cube, 64 points each
        for side in (-0.02, 0.02):
            f = np.stack([x.ravel(), y.ravel()], axis=1)
            faces.append(np.insert(f, axis, side, axis=1))
    pts = np.vstack(faces) + np.array([0.0, 0.0, 0.02])
    predict(prepared, pts, None, BaselineRanker(max_candidates=200), top_k=1, timeout_s=30.0)
    return time.perf_counter() - t0
