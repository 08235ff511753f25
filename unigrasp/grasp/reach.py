"""Shape fit: can the hand's fingertips take a contact set's shape at all? A cheap test before the IK.

A set of k contacts has pairwise distances d_ab and pad-edge cosines c_ab = n_a . (p_b - p_a) / d_ab, with n_a
the pad normal pressing at contact a (minus the surface's outward normal); rigid motions keep both (as in
:mod:`unigrasp.grasp.proposals`). The hand's fingertips have the same quantities at each configuration. A set
*fits* when, for one of the finger orders the IK tries (:func:`unigrasp.grasp.ik.assignments`), some sampled
configuration has every side within DIST_TOL_M, every cosine within COS_TOL and every normal's component out of
the contacts' plane within the proposals' OUT_TOL of the set's (the cosines leave that component's sign free: a
pad tilted up and one tilted down match alike without it): a nearest-neighbour query in the L-infinity norm,
the features scaled by the tolerances, against POOL configurations (uniform in
the joint limits, plus the hand's own central and corner ones). The query is approximate (SEARCH_EPS): it may
miss a fitting shape, never report a shape that is not within the tolerances. A hand with round tips also
has its shapes touching with the tips rolled (:func:`unigrasp.grasp.ik.rolled_hand`: the pad normals turned
30 degrees, which moves the cosines by up to about 0.5) at the same configurations, since the IK may touch that
way. (The pads' distal points, :func:`unigrasp.grasp.ik.distal_hand`, changed no fit fraction measured: left
out.)

It is a necessary condition only up to the sampling: a set may fit and still fail the IK (the tolerances are
the IK's, a little wider) or collide. On the shipped 3-finger network's top 64 sets of the test cases
(2026-12-22, docs/design-notes.md "Shape order"), the IK solved 30 % of the fitting sets for jaco-3f and 0 %
of the others, 29 % and 0 % for robotiq-3f, 85 % and 76 % for allegro-3f: the network's sets are in force
closure but often of a shape the hand cannot make. :func:`shape_order` puts the fitting sets first.

How close the fit is (:func:`fit_distance`, the largest feature difference in tolerance units) says more where
the samples cover the hand densely: on jaco-3f (3 joints) the shipped network's fitting sets were valid 20 % of
the time below half the tolerance and 4 % in its last quarter, and their rank in the network's list told less
(2026-12-24, 12 test cases, 1536 sets). So for a covered hand (:data:`DROP_COVERAGE`) the fitting sets go by
rank fraction plus fit distance.

Three fingers only: pairs (2 fingers) have one side and fit almost always, and with 4 or 5 fingers the
30-dimensional query covers too little of the hand's shapes at POOL samples (not measured).
"""

from __future__ import annotations

import threading

import numpy as np
from scipy.spatial import cKDTree

from unigrasp.constants import CONTACT_TOL_M
from unigrasp.grasp.baseline import Ranking
from unigrasp.grasp.ik import assignments, rolled_hand
from unigrasp.grasp.oracle import Cloud
from unigrasp.grasp.proposals import COS_TOL, OUT_TOL, edge_cosines, out_of_plane  # the proposals' tolerances
from unigrasp.hands.model.hand import Hand

#: Side lengths match within this (each contact may be CONTACT_TOL_M off, so a side up to twice that).
DIST_TOL_M = 2 * CONTACT_TOL_M
#: Configurations sampled per hand. At 65 536, a fresh uniform
#: configuration of allegro-3f fits one of them 58 % of the time (75 % before the out-of-plane components;
#: 16 384: 42 % then), jaco-3f and robotiq-3f 100 %, shadow-3f 92 % (95 %). Building the index costs
#: 0.3-1 s per hand, once, and it holds about 14 MB (12 features of 131 072 shapes, with the rolled tips).
POOL = 65_536
#: Approximation of the nearest-shape query (scipy's ``eps``): on 256 ranked sets of a box, 0.5 found the
#: same fits as the exact query (jaco-3f, robotiq-3f; allegro-3f 0.248 against 0.255 of the sets) in a half to
#: a quarter of its time (jaco-3f 31 against 71 ms on a loaded machine, allegro-3f 4 against 16 ms).
SEARCH_EPS = 0.5
#: Fresh configurations that measure the index's coverage (:func:`coverage`).
COVERAGE_SAMPLES = 1000
#: From this coverage on, :func:`shape_order` orders the fitting sets by rank fraction plus fit distance, and
#: :func:`in_shape_order` drops the sets that do not fit, where asked to. Measured on the
#: shipped 3-finger network's lists (2026-12-22), jaco-3f and robotiq-3f (coverage 1.0): of the sets that did
#: not fit, the IK solved 1 of 1454 and 4 of 864 (the dataset's test cases, top 64), and 6 of 1367 and 0 of 811
#: were valid (the service benchmark's six clouds, all 256), against 44 of 169 and 67 of 725 of those that fit.
DROP_COVERAGE = 0.99
#: Finger counts served.
FINGERS = (3,)
_LOCK = threading.Lock()


def _features(p: np.ndarray, n: np.ndarray) -> np.ndarray:
    """(B, k(k-1)/2 + k(k-1) [+ 3]) scaled sides and cosines of B sets of k points p with pad normals n (B, k, 3),
    and for three points the normals' out-of-plane components (:func:`unigrasp.grasp.proposals.out_of_plane`;
    0 where the points are nearly on a line, on both sides of the query alike)."""
    k = p.shape[1]
    D, E = edge_cosines(p, n)
    iu = np.triu_indices(k, 1)
    off = ~np.eye(k, dtype=bool)
    parts = [D[:, iu[0], iu[1]] / DIST_TOL_M, E[:, off] / COS_TOL]
    if k == 3:
        parts.append(np.nan_to_num(out_of_plane(p, n), nan=0.0) / OUT_TOL)
    return np.concatenate(parts, axis=1)


def shape_index(hand: Hand) -> cKDTree | None:
    """The hand's fingertip shapes as a tree (cached on the hand); None for finger counts not served."""
    if hand.n_fingers not in FINGERS or not hand.dof:
        return None
    cached = hand.info.get("shape_index")
    if isinstance(cached, cKDTree):
        return cached
    with _LOCK:  # the service prepares hands from worker threads: one builds, the others wait for it
        cached = hand.info.get("shape_index")
        if isinstance(cached, cKDTree):
            return cached
        rng = np.random.default_rng(0)
        X = np.vstack([hand.configurations(), rng.uniform(hand.lower, hand.upper, (POOL, hand.dof))])
        features = [_features(*hand.tip_frames(X))]
        turned = rolled_hand(hand)
        if turned is not None:  # the shapes it takes touching with its round tips rolled, as the IK may
            features.append(_features(*turned.tip_frames(X)))
        tree = cKDTree(np.vstack(features))
        # How densely the samples cover the hand's shapes: the share of fresh uniform configurations that fit
        Y = np.random.default_rng(1).uniform(hand.lower, hand.upper, (COVERAGE_SAMPLES, hand.dof))
        d, _ = tree.query(_features(*hand.tip_frames(Y)), k=1, p=np.inf, distance_upper_bound=1.0, eps=SEARCH_EPS)
        hand.info["shape_coverage"] = float(np.isfinite(d).mean())
        hand.info["shape_index"] = tree
        return tree


def coverage(hand: Hand) -> float:
    """The share of fresh uniform configurations whose tip shape fits the index (0.0 where not served): near 1,
    a set that does not fit is one the hand cannot take; lower, the samples miss shapes the hand can make."""
    if shape_index(hand) is None:
        return 0.0
    value = hand.info["shape_coverage"]
    assert isinstance(value, float)
    return value


def fit_distance(hand: Hand, points: np.ndarray, normals: np.ndarray, sets: np.ndarray) -> np.ndarray:
    """(B,) how far the (B, k) index sets' shapes lie from the nearest sampled shape of the hand, over the IK's
    finger orders: the largest feature difference in units of its tolerance (below 1; up to 1 + SEARCH_EPS
    times the exact distance), inf where none is within the tolerances. points, normals : (P, 3), normals
    outward. All 0 where the hand is not served."""
    sets = np.asarray(sets, dtype=np.int64).reshape(-1, hand.n_fingers)
    tree = shape_index(hand)
    if tree is None or not len(sets):
        return np.zeros(len(sets))
    p, n = np.asarray(points, dtype=float)[sets], -np.asarray(normals, dtype=float)[sets]
    out = np.full(len(sets), np.inf)
    for a in assignments(hand.n_fingers):  # the 2k finger orders, each a query vectorised over the sets
        d, _ = tree.query(_features(p[:, a], n[:, a]), k=1, p=np.inf, distance_upper_bound=1.0, eps=SEARCH_EPS)
        out = np.minimum(out, d)
    return out


def fits(hand: Hand, points: np.ndarray, normals: np.ndarray, sets: np.ndarray) -> np.ndarray:
    """(B,) bool: does some sampled configuration of the hand take the (B, k) index sets' shape, for one of the
    IK's finger orders (:func:`fit_distance` finite)? All True where the hand is not served."""
    return np.isfinite(fit_distance(hand, points, normals, sets))


def rank_and_fit(d: np.ndarray) -> np.ndarray:
    """(B,) the order key of a ranked list's B sets with fit distances d: rank fraction plus fit distance (inf
    where a set does not fit); lower goes first."""
    return np.arange(len(d)) / max(len(d), 1) + d


def shape_order(hand: Hand, points: np.ndarray, normals: np.ndarray, sets: np.ndarray, *,
                drop: bool = False) -> np.ndarray:
    """A stable order of the ranked sets (indices into them): those that fit (:func:`fits`) first, then the
    others in their rank order. Where the hand's :func:`coverage` is at least DROP_COVERAGE, the fitting sets
    are ordered by their rank's fraction of the list plus their :func:`fit_distance` (a close fit moves a set
    up), and with ``drop`` the others are left out; below it, the fitting sets keep their rank order."""
    d = fit_distance(hand, points, normals, sets)
    ok = np.flatnonzero(np.isfinite(d))
    covered = coverage(hand) >= DROP_COVERAGE
    if covered:
        ok = ok[np.argsort(rank_and_fit(d)[ok], kind="stable")]
    if drop and covered:
        return ok
    return np.concatenate([ok, np.flatnonzero(~np.isfinite(d))])


def in_shape_order(hand: Hand, cloud: Cloud, ranking: Ranking, head: int | None = None, *,
                   drop: bool = False) -> Ranking:
    """``ranking`` with its first ``head`` sets (all: None) in :func:`shape_order`, the rest after them as they
    were; the scores made non-increasing along it (a running minimum), as every ranker's. ``drop``: where the
    hand's :func:`coverage` is at least DROP_COVERAGE, the sets of the head that do not fit are left out."""
    if hand.n_fingers not in FINGERS or not len(ranking.sets):
        return ranking
    n = len(ranking.sets) if head is None else min(head, len(ranking.sets))
    order = np.concatenate([shape_order(hand, cloud.points, cloud.normals, ranking.sets[:n], drop=drop),
                            np.arange(n, len(ranking.sets))])
    return ranking.reordered(order)
