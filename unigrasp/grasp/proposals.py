"""Hand-driven contact proposals: contact sets of a cloud shaped like the hand's own fingertips, 2 to 5 fingers.

Random force-closure sets almost never fit a hand with few joints (each fingertip of the Robotiq
3-finger moves on a curve): the oracle then rejects nearly all of them. Here the hand proposes.

Shapes. At a configuration the k tips have pairwise distances d_ab and pad-edge cosines
c_ab = n_a . (t_b - t_a) / d_ab (n_a the pad normal); rigid motions keep both. A pool of POOL_CONFIGS
configurations (central, boundary corners, seeded uniform) is reduced to ``CONFIGS`` shapes by
farthest-point sampling in the space of (d / dist_tol(k), c / COS_TOL): the shapes kept cover the pool
in units of the matching tolerance, so few configurations stand for many. Shapes whose pads all face
each other come first (see :func:`_shapes`). They are computed once per hand and cached.

Matching. On the cloud (FPS to ``SEARCH_POINTS``, outward normals m, so a pad pressing at point i has
normal -m_i) the same quantities form float32 matrices D and E. Per configuration s and finger pair
(a, b) the boolean matrix A_ab[i, j] says that points i, j can take fingers a, b: the side and both
cosines agree within tolerances (computed once per configuration and pair, only when needed). Sets
grow finger by finger: up to PAIR_CAP random pairs of A_01; then for each next finger f the rows of
A_af of every finger already placed are gathered and AND-ed, (N, L) per step, partial sets that no
point extends are dropped, the rest are capped at random (PARTIAL_CAP, PER_CONFIG for the last finger)
and each is extended by a random admissible point (BRANCH of them for the inner fingers, to keep
alternatives). The loops run over configurations and fingers, never over candidates, and stop once
twice the wanted number of sets is found (configurations are taken in coverage order, so an early stop
keeps the spread ones). Sets are kept in finger order (column a is touched by finger a), deduplicated
up to the cyclic shifts the IK tries, and capped.

Three fingers: the cosines fix each pad normal's components along the two edges from its tip, not the
sign of its component out of the tips' plane, so a hand whose pads face up into the triangle matched
sets whose surfaces face down (then 85 % of the Robotiq 3-finger's and 56 % of the Jaco's failed proposals
had every tip on its contact and a pad 30-50 degrees off). That component is matched too (OUT_TOL), as
the third point is chosen (:func:`_side_filter`).

The support plane (a table). Given one, a set is proposed only if the hand, at the configuration it
matched and posed on the set as the IK seeds it, stays above the plane within TABLE_SLACK_M (:func:`_above`):
for three fingers the pose is nearly fixed by the contacts, and most triplets of a low object can only
be taken from under the table.

Proposals are candidates, not grasps: the validity oracle still decides.
"""

from __future__ import annotations

import threading
import time
import weakref
from typing import Any

import numpy as np

from unigrasp.arrays import nonzero_2d
from unigrasp.clouds.fps import farthest_point_sample
from unigrasp.constants import CONTACT_TOL_M
from unigrasp.hands.model.hand import Hand

#: Cloud points searched (an FPS subset); their spacing is about 6 mm on a 10 cm object (the side
#: tolerance is 1 cm, so the search loses little by it).
SEARCH_POINTS = 256
#: Hand shapes (configurations) matched, chosen by coverage from a pool of POOL_CONFIGS.
CONFIGS = 96
#: The seed of the hand's configurations the service's baseline matches (``propose(shape_seed=...)``), the same
#: for every request: a property of the hand, built when it is prepared (:func:`unigrasp.inference.hands.
#: prepare_hand`), where a request's own seed rebuilt it (50-150 ms for 3 to 5 fingers) each time it changed.
SERVICE_SHAPE_SEED = 0
POOL_CONFIGS = 4096
#: Side lengths match within this for 2 and 3 fingers, a little over the contact tolerance (twice it, 1 cm,
#: let through sets the IK could not solve), and within DIST_TOL_MANY_M for 4 and 5 (their 6 and 10 sides
#: must all match one of the sampled shapes at once, which at 6 mm few sets do). See :func:`dist_tol`.
DIST_TOL_M = 0.006
DIST_TOL_MANY_M = 2 * CONTACT_TOL_M
#: Normal-edge cosines match within this.
COS_TOL = 0.3
#: Proposals kept per configuration, at most.
PER_CONFIG = 64
#: Finger-0/1 pairs tried per configuration (3+ fingers), and partial sets carried from one finger to the
#: next, at most.
PAIR_CAP = 4096
PARTIAL_CAP = 256
#: Points tried per partial set for each inner finger (the last finger takes one).
BRANCH = 2
_SHAPES: dict[tuple[int, int, int], tuple[Any, ...]] = {}  # (id(hand), n, seed) -> (weakref, key, shapes), LRU
_SHAPES_MAX = 128  # the service keeps one or two per registered hand (CONFIGS, and MORE_CONFIGS for 2-3 fingers)
_SHAPES_LOCK = threading.Lock()  # the service calls propose from worker threads
#: Out-of-plane components (see :func:`out_of_plane`) match within this, for 3 fingers (with more, the
#: plane of the first three alone cut the proposals of the Allegro and the Shadow hands to a few).
OUT_TOL = 0.5
#: Three points span a plane when their cross product is at least this fraction of the first side squared.
PLANE_MIN = 0.1
#: With a support plane, a set is proposed only if the hand, at the configuration it matched and posed on
#: it as the IK seed, reaches no further below the plane than this (the IK moves it a little).
TABLE_SLACK_M = 0.01
#: Fingers supported.
MIN_FINGERS, MAX_FINGERS = 2, 5


def edge_cosines(p: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pairwise distances D (..., L, L) and cosines E[i, j] = n_i . (p_j - p_i) / D_ij of points p, normals n."""
    diff = p[..., None, :, :] - p[..., :, None, :]  # [i, j] = p_j - p_i
    D = np.linalg.norm(diff, axis=-1)
    E = np.einsum("...id,...ijd->...ij", n, diff) / np.maximum(D, 1e-9)
    return D, E


def dist_tol(k: int) -> float:
    """The side-length tolerance of k-finger shapes (DIST_TOL_M, or DIST_TOL_MANY_M for 4 and 5 fingers)."""
    return DIST_TOL_M if k <= 3 else DIST_TOL_MANY_M


def out_of_plane(p: np.ndarray, n: np.ndarray) -> np.ndarray:
    """(..., k) n_a . u of each point's normal against the unit normal u of the plane through points 0, 1, 2
    (p, n : (..., k, 3)); NaN where the three are nearly on a line, or for fewer than 3 points.

    The cosines E fix a normal's components along the edges from its point, which for three points leaves
    the sign of its component out of their plane free: a pad facing up and one facing down match alike.
    This is that component."""
    if p.shape[-2] < 3:
        return np.full(p.shape[:-1], np.nan)
    u = np.cross(p[..., 1, :] - p[..., 0, :], p[..., 2, :] - p[..., 0, :])
    area = np.linalg.norm(u, axis=-1, keepdims=True)
    scale = np.maximum(np.linalg.norm(p[..., 1, :] - p[..., 0, :], axis=-1, keepdims=True), 1e-9) ** 2
    u = np.where(area > PLANE_MIN * scale, u / np.maximum(area, 1e-18), np.nan)
    return np.einsum("...ki,...i->...k", n, u)


def _coverage_order(F: np.ndarray, n: int) -> np.ndarray:
    """n rows of F (N, f) by farthest-point sampling (Euclidean), starting at row 0, in pick order."""
    n = min(n, len(F))
    idx = np.zeros(n, dtype=np.int64)
    d = np.linalg.norm(F - F[0], axis=1)
    for i in range(1, n):  # a loop over picks (n <= CONFIGS), each vectorised over the pool
        idx[i] = int(np.argmax(d))
        d = np.minimum(d, np.linalg.norm(F - F[idx[i]], axis=1))
    return idx


def hand_shapes(hand: Hand, n: int = CONFIGS, seed: int = 0, pool: int = POOL_CONFIGS
                ) -> tuple[np.ndarray, np.ndarray]:
    """Tip distances (n, k, k) and pad cosines (n, k, k) of the hand's n covering configurations (see
    :func:`_shapes`). Cached per hand object: the arrays are shared, do not change them."""
    shape = _shapes(hand, n, seed, pool)
    return shape["D"], shape["E"]


def _shapes(hand: Hand, n: int = CONFIGS, seed: int = 0, pool: int = POOL_CONFIGS) -> dict[str, np.ndarray]:
    """The n covering configurations X (n, d), their tip points and pad normals (n, k, 3), tip distances D
    and pad cosines E (n, k, k), cached per hand object.

    The configurations are chosen by coverage (the central one first) from the central, the corners and
    seeded uniform ones, and, for a hand whose fingers each move on joints of their own (3+ fingers),
    as many configurations mixed finger by finger from those (:func:`_mixed`). Shapes whose pads all face
    each other within COS_TOL (every cosine > -COS_TOL) come first: on a convex surface every cosine is
    >= 0, so the others can match only concave regions (of a uniform 5-finger Shadow configuration 2 %
    qualify). The rest fill up when there are fewer than n.
    """
    key = (n, seed, pool, hand.tip_offsets.tobytes(), hand.tip_normals.tobytes(), hand.lower.tobytes(),
           hand.upper.tobytes())
    slot = (id(hand), n, seed)
    hit = _SHAPES.get(slot)
    if hit is not None and hit[0]() is hand and hit[1] == key:
        with _SHAPES_LOCK:  # the most recently used last: the first is dropped when the cache is full
            _SHAPES[slot] = _SHAPES.pop(slot, hit)
        return hit[2]
    rng = np.random.default_rng(seed)
    C = hand.configurations()
    X = np.vstack([C, rng.uniform(hand.lower, hand.upper, size=(max(pool - len(C), 0), hand.dof))])
    p, pad = hand.tip_frames(X)
    k = hand.n_fingers
    cols = _finger_columns(hand, X[:64])
    if cols is not None and k >= 3:  # fingers on joints of their own: mix them, facing each other
        Xm, pm, padm = _mixed(X, p, pad, cols, pool, rng)
        X, p, pad = np.vstack([X, Xm]), np.concatenate([p, pm]), np.concatenate([pad, padm])
    D, E = edge_cosines(p, pad)
    Op = out_of_plane(p, pad)
    iu = np.triu_indices(k, 1)
    off = ~np.eye(k, dtype=bool)
    F = np.concatenate([D[:, iu[0], iu[1]] / dist_tol(k), E[:, off] / COS_TOL], axis=1)
    worst = E[:, off].min(axis=1)
    facing = np.flatnonzero(worst > -COS_TOL)
    rest = np.setdiff1d(np.arange(len(X)), facing)
    rest = rest[np.argsort(-worst[rest], kind="stable")]
    pick = facing[_coverage_order(F[facing], n)] if len(facing) else np.zeros(0, np.int64)
    pick = np.concatenate([pick, rest[: n - len(pick)]])
    shape = {"X": X[pick], "tips": p[pick], "pads": pad[pick], "D": D[pick], "E": E[pick], "O": Op[pick]}
    for v in shape.values():
        v.flags.writeable = False
    with _SHAPES_LOCK:
        while len(_SHAPES) >= _SHAPES_MAX:
            _SHAPES.pop(next(iter(_SHAPES)))
        _SHAPES[slot] = (weakref.ref(hand), key, shape)
    return shape


#: :func:`joint_owners` of joints that move no tip, and of joints that move several.
NONE, SHARED = -1, -2


def joint_owners(hand: Hand, X: np.ndarray) -> np.ndarray:
    """(d,) the finger each independent joint moves, read off the tip Jacobians at configurations X (B, d):
    f for a joint that moves finger f's tip alone, SHARED for one that moves several tips (a scissor joint,
    a palm, a parallel jaw's one joint), NONE for one that moves none."""
    _, _, J = hand.tip_jacobians(X)  # (B, k, 6, d)
    moves = (np.abs(J) > 1e-9).any(axis=(0, 2))  # (k, d)
    count = moves.sum(axis=0)
    return np.where(count == 1, np.argmax(moves, axis=0), np.where(count == 0, NONE, SHARED))


def _finger_columns(hand: Hand, X: np.ndarray) -> list[np.ndarray] | None:
    """The independent joints (columns of x) that move each finger's tip, when no two fingers share one
    (then a finger's tip depends on its own columns only), else None (:func:`joint_owners` at X)."""
    owner = joint_owners(hand, X)
    if (owner == SHARED).any():
        return None
    return [np.flatnonzero(owner == f) for f in range(hand.n_fingers)]


def _mixed(X: np.ndarray, p: np.ndarray, pad: np.ndarray, cols: list[np.ndarray], m: int,
           rng: np.random.Generator, tries: int = 16) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """m configurations whose fingers come from different rows of X (N, d), each finger's columns from one
    row, so its tip and pad normal are that row's p, pad (N, k, 3). Finger 0 takes a random row; each next
    finger the first of ``tries`` random rows whose pad faces every finger placed (both cosines > -COS_TOL),
    or the last of them. Vectorised over the m configurations; loops over fingers and tries."""
    N, k = len(X), p.shape[1]
    rows = np.zeros((m, k), dtype=np.int64)
    rows[:, 0] = rng.integers(0, N, m)
    ar = np.arange(m)
    for f in range(1, k):  # fingers
        cand = rng.integers(0, N, (m, tries))
        t_f, n_f = p[cand, f], pad[cand, f]  # (m, T, 3)
        ok = np.ones((m, tries), dtype=bool)
        for a in range(f):  # fingers already placed
            t_a, n_a = p[rows[:, a], a][:, None], pad[rows[:, a], a][:, None]  # (m, 1, 3)
            e = t_f - t_a
            d = np.maximum(np.linalg.norm(e, axis=-1), 1e-9)
            ok &= (np.einsum("mti,mti->mt", np.broadcast_to(n_a, e.shape), e) / d > -COS_TOL)
            ok &= (np.einsum("mti,mti->mt", n_f, -e) / d > -COS_TOL)
        first = np.where(ok.any(axis=1), np.argmax(ok, axis=1), tries - 1)
        rows[:, f] = cand[ar, first]
    Xm = X[rows[:, 0]].copy()
    for f in range(k):
        Xm[:, cols[f]] = X[rows[:, f]][:, cols[f]]
    fi = np.arange(k)[None]
    return Xm, p[rows, fi], pad[rows, fi]


def _canonical(sets: np.ndarray) -> np.ndarray:
    """Each row cyclically shifted to start at its smallest index (the IK tries every cyclic shift)."""
    k = sets.shape[1]
    shift = np.argmin(sets, axis=1)
    return np.take_along_axis(sets, (np.arange(k)[None] + shift[:, None]) % k, axis=1)


def _pick(mask: np.ndarray, branch: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Up to ``branch`` random True columns per row of mask (N, L): (rows, columns) of the picks."""
    score = rng.random(mask.shape, dtype=np.float32) * mask  # 0 where not admissible
    rows, cols = [], []
    ar = np.arange(len(mask))
    for _ in range(branch):  # picks per row (1 or BRANCH), each one argmax over all rows
        col = np.argmax(score, axis=1)
        ok = score[ar, col] > 0
        rows.append(ar[ok])
        cols.append(col[ok])
        score[ar, col] = 0.0
    return np.concatenate(rows), np.concatenate(cols)


def _cap(rows: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    return rows if len(rows) <= n else rows[rng.choice(len(rows), n, replace=False)]


def _grow(lengths: tuple[np.ndarray, ...], L: int, Dh: np.ndarray, Eh: np.ndarray, rng: np.random.Generator,
          pn: tuple[np.ndarray, np.ndarray] | None = None, Oh: np.ndarray | None = None) -> np.ndarray:
    """Sets (<= PER_CONFIG, k) of search-point indices in finger order matching one shape Dh, Eh (k, k).

    With the search points and pad-side normals ``pn`` ((L, 3), (L, 3)) and the shape's out-of-plane
    components Oh (k,) (:func:`out_of_plane`), a 3-finger set whose normals leave the plane of its points
    on the other side than the hand's pads (beyond OUT_TOL) is not grown. ``lengths``: :func:`_by_length` of the
    L search points' pairs, made once for all the configurations of a cloud."""
    k = len(Dh)
    tol = dist_tol(k)
    cache: dict[tuple[int, int], np.ndarray] = {}
    by_length, d_sorted, e_sorted, et_sorted = lengths

    def side(a: int, b: int) -> np.ndarray:
        """(L, L) bool: point pairs (i, j) that can take fingers (a, b), a < b."""
        if (a, b) not in cache:
            # Only the pairs whose distance lies near the side's in the sorted list (a margin far wider than
            # float32 rounding), one slice of each array: the same three tests on each entry as over the whole
            # (L, L), on a few per cent of it.
            lo, hi = np.searchsorted(d_sorted, [Dh[a, b] - tol * (1 + 1e-3), Dh[a, b] + tol * (1 + 1e-3)])
            ok = ((np.abs(d_sorted[lo:hi] - Dh[a, b]) < tol) & (np.abs(e_sorted[lo:hi] - Eh[a, b]) < COS_TOL)
                  & (np.abs(et_sorted[lo:hi] - Eh[b, a]) < COS_TOL))
            mask = np.zeros((L, L), dtype=bool)
            mask.ravel()[by_length[lo:hi][ok]] = True
            cache[a, b] = mask
        return cache[a, b]

    i, j = nonzero_2d(side(0, 1))
    i, j = i[i != j], j[i != j]
    rows = _cap(np.stack([i, j], axis=1), PAIR_CAP if k > 2 else PER_CONFIG, rng)
    for f in range(2, k):  # fingers, not candidates
        if not len(rows):
            break
        mask = side(0, f)[rows[:, 0]]
        for a in range(1, f):
            mask &= side(a, f)[rows[:, a]]
        for a in range(f):  # distinct points
            mask[np.arange(len(rows)), rows[:, a]] = False
        if pn is not None and Oh is not None and k == 3:
            _side_filter(rows, mask, pn[0], pn[1], Oh)
        live = np.flatnonzero(mask.any(axis=1))  # partial sets that some point extends
        keep = _cap(live, PARTIAL_CAP if f < k - 1 else PER_CONFIG, rng)
        r, c = _pick(mask[keep], 1 if f == k - 1 else BRANCH, rng)
        rows = np.concatenate([rows[keep][r], c[:, None]], axis=1)
    return rows.reshape(-1, k)


def _by_length(D: np.ndarray, E: np.ndarray, ET: np.ndarray) -> tuple[np.ndarray, ...]:
    """The flat indices of the pairs (L, L) by increasing distance D, and D, E and ET in that order: each side's
    candidate pairs are then one slice of each (:func:`_grow`)."""
    order = np.argsort(D.ravel())  # any order of ties: the sides are masks
    return order, D.ravel()[order], E.ravel()[order], ET.ravel()[order]


def _side_filter(rows: np.ndarray, mask: np.ndarray, P: np.ndarray, N: np.ndarray, Oh: np.ndarray) -> None:
    """Clear the entries of mask (R, L) (point j may take the third finger after the pair rows (R, 2)) whose
    normals leave the plane of the three points on the other side than the hand's pads: the shape's
    out-of-plane components Oh (3,) (:func:`out_of_plane`) within OUT_TOL. Only the admissible entries are
    evaluated; where the plane, or the shape's, is degenerate (NaN), the entry stays."""
    r, j = nonzero_2d(mask)
    if not len(r):
        return
    trio = np.stack([rows[r, 0], rows[r, 1], j], axis=1)  # (M, 3)
    Ot = out_of_plane(P[trio], N[trio])  # (M, 3)
    bad = np.zeros(len(r), dtype=bool)
    for a in range(3):
        bad |= np.abs(Ot[:, a] - Oh[a]) >= OUT_TOL  # NaN compares False: passes
    mask[r[bad], j[bad]] = False


def _above(hand: Hand, shape: dict[str, np.ndarray], s: int, c: np.ndarray, m: np.ndarray,
           support_plane: tuple[np.ndarray, float]) -> np.ndarray:
    """(R,) bool: sets with contacts c and outward normals m (R, k, 3) where the hand, at the configuration
    s it matched and posed onto them as the IK's seed would pose it (two fingers: at one of its rolls about
    the contact axis), stays within TABLE_SLACK_M of the support plane -- touching with the pad centres, or
    (where those enter the table) with the pads' distal points or the rolled tips, as the IK may
    (:func:`unigrasp.grasp.ik.distal_hand`, :func:`unigrasp.grasp.ik.rolled_hand`)."""
    from unigrasp.grasp.collision import reaches_below
    from unigrasp.grasp.ik import distal_hand, rolled_hand, seed_poses

    x = np.broadcast_to(shape["X"][s], (len(c), hand.dof))

    def clear(rows: np.ndarray, tips: np.ndarray, pads: np.ndarray) -> np.ndarray:
        cr = c[rows]
        frames = (np.broadcast_to(tips, cr.shape), np.broadcast_to(pads, cr.shape))
        R, t = seed_poses(hand, cr, x[rows], normals=m[rows], frames=frames)  # 2 fingers: the IK's S rolls
        low = reaches_below(hand, R.reshape(-1, 3, 3), t.reshape(-1, 3), shape["X"][s][None], support_plane,
                            TABLE_SLACK_M)
        out: np.ndarray = np.logical_not(np.all(low.reshape(len(cr), -1), axis=1))
        return out

    keep = clear(np.arange(len(c)), shape["tips"][s], shape["pads"][s])
    for variant in (distal_hand(hand), rolled_hand(hand)):
        if variant is not None and not keep.all():
            rows = np.flatnonzero(~keep)
            tips, pads = variant.tip_frames(shape["X"][s][None])
            keep[rows] = clear(rows, tips[0], pads[0])
    return keep


def propose(hand: Hand, points: np.ndarray, normals: np.ndarray, *, seed: int = 0,
            max_sets: int = 2000, configs: int = CONFIGS, search_points: int = SEARCH_POINTS,
            support_plane: tuple[np.ndarray, float] | None = None, deadline: float | None = None,
            shape_seed: int | None = None) -> np.ndarray:
    """Contact sets (M, k) of cloud indices, in finger order, shaped like the hand's tips; k = 2 .. 5.

    points, normals : (P, 3), normals outward. Returns at most ``max_sets`` distinct sets (seeded; distinct
    up to cyclic shifts). Configurations are matched in coverage order and the search stops once
    2 x ``max_sets`` sets are found, or at ``deadline`` (``time.perf_counter()`` seconds), between two
    configurations. ``shape_seed``: the seed of the hand's configurations (:func:`_shapes`, cached per hand and
    seed); None: ``seed``, as the dataset's builds have it. A fixed one (the service's) keeps the table that
    costs 50-150 ms for a 3- to 5-finger hand from being rebuilt for each request's seed.
    """
    k = hand.n_fingers
    if not MIN_FINGERS <= k <= MAX_FINGERS:
        raise ValueError(f"proposals are made for {MIN_FINGERS} to {MAX_FINGERS} fingers, this hand has {k}")
    pts = np.asarray(points, dtype=float)
    nrm = np.asarray(normals, dtype=float)
    if len(pts) < k:
        return np.zeros((0, k), dtype=np.int64)
    sub = farthest_point_sample(pts, min(search_points, len(pts)))
    P, N = pts[sub], -nrm[sub]  # a pad at i presses along -m_i
    D, E = edge_cosines(P, N)
    D, E = D.astype(np.float32), E.astype(np.float32)
    ET = np.ascontiguousarray(E.T)
    lengths = _by_length(D, E, ET)
    shape = _shapes(hand, n=configs, seed=seed if shape_seed is None else shape_seed)
    Dh, Eh = shape["D"], shape["E"]
    rng = np.random.default_rng(seed)
    found: list[np.ndarray] = []
    config: list[np.ndarray] = []
    total = 0
    for s in range(len(Dh)):  # configurations, not candidates
        if deadline is not None and time.perf_counter() >= deadline:
            break
        rows = _grow(lengths, len(P), Dh[s].astype(np.float32), Eh[s].astype(np.float32), rng, (P, N),
                     shape["O"][s])
        if support_plane is not None and len(rows):
            rows = rows[_above(hand, shape, s, P[rows], -N[rows], support_plane)]
        found.append(rows)
        config.append(np.full(len(rows), s))
        total += len(rows)
        if total >= 2 * max_sets:
            break
    sets = np.concatenate(found) if found else np.zeros((0, k), dtype=np.int64)
    if not len(sets):
        return np.zeros((0, k), dtype=np.int64)
    _, first = np.unique(_canonical(sets), axis=0, return_index=True)
    sets = sets[np.sort(first)]
    sets = sets[np.sort(rng.permutation(len(sets))[:max_sets])]
    return sub[sets].astype(np.int64)
