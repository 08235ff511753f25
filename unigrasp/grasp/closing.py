"""Closing sweeps: contact sets found by closing the hand around the object, for hands of 3 to 5 fingers
(Allegro, Shadow, Robotiq 3-finger, Jaco, procedural hands).

The proposals (:mod:`unigrasp.grasp.proposals`) match the hand's tip shapes at sampled configurations to
point sets of the cloud; with 4 and 5 fingers every one of 6 or 10 sides must match one sampled shape
at once, which few sets of a real object do (the 5-finger Shadow hand got 0-81 proposals per held-out
object, almost none valid). Here each finger adapts on its own, as a hand closing on an object does:

1. Poses. The hand's approach axis (:attr:`Hand.approach`) is pointed along a drawn direction -- within
   MAX_TILT_DEG of straight down onto the support plane when there is one, any direction otherwise --
   rolled at random about it, and the tips' centroid half way through the sweep is put on a drawn target
   inside the object (between its centroid and a random cloud point).
2. Sweep. Every finger's own joints go from open to closed in STEPS steps (each joint's closing sign: the
   one that brings the tips towards their centroid at the central configuration). Joints that barely move
   the tips that way (spreads) and joints several fingers share (a scissor) are held at a drawn value, so
   each tip depends on its own finger's sweep alone. The joints of fingers that touch nothing are held
   away (:attr:`Hand.held_away`). A hand with a finger that has no closing joint of its own (one actuator
   for every finger) closes its shared joints instead, all fingers at once, and needs every finger to
   touch within TOGETHER_STEPS steps of the others.
3. Contact. A finger's contact is the cloud point nearest its tip at the first step where the tip is
   within TOUCH_M of the surface or behind it (signed along the point's outward normal), and no further
   than REACH_M from it. A pose gives a set when every finger touches with its pad facing the surface
   (pad normal against the outward normal, cosine above PAD_COS), at distinct points, and no tip was in
   contact already at the open configuration.
4. Table. With a support plane, the hand at the touching configuration may reach no further below it than
   TABLE_SLACK_M (:func:`unigrasp.grasp.collision.reaches_below`).

Everything is vectorised over the poses; the loops run over the few fingers only. Sets are returned in
finger order (column f is touched by finger f), as the proposals are. They are candidates: force closure
and the validity oracle still decide.
"""

from __future__ import annotations

import time
from typing import cast

import numpy as np
from scipy.spatial import cKDTree

from unigrasp.arrays import nonzero_2d
from unigrasp.geometry import axis_angle_matrix, unit_plane
from unigrasp.grasp.proposals import NONE, SHARED, joint_owners
from unigrasp.hands.model.hand import Hand

#: Poses tried per cloud (about 0.2 s for the Allegro hand, 0.3-0.5 s for the Shadow hand on one core), and
#: steps of each closing sweep.
POSES = 2048
STEPS = 12
#: Poses swept at once: a caller with a deadline (the service's later rankings) is looked at between chunks.
CHUNK_POSES = 512
#: A tip touches within this of the surface (or behind it), at most REACH_M from the nearest point.
TOUCH_M = 0.004
REACH_M = 0.015
#: A pad presses the surface when its normal and the surface's outward normal have a cosine below -PAD_COS.
PAD_COS = 0.3
#: Approach directions lean at most this far from straight down onto a support plane.
MAX_TILT_DEG = 60.0
#: A joint whose closing effect is under this fraction of its finger's largest is a spread, held still.
SPREAD_FRACTION = 0.15
#: A hand whose fingers close together (a finger with no closing joint of its own) touches with all of them
#: within this many steps of each other.
TOGETHER_STEPS = 1
#: With a support plane, the hand may reach this far below it (the IK moves it a little).
TABLE_SLACK_M = 0.01
MIN_FINGERS, MAX_FINGERS = 3, 5


def sweep_plan(hand: Hand) -> dict[str, np.ndarray] | None:
    """The hand's sweep, cached in ``hand.info``: open (d,) and closed (d,) joint values, ``spread`` (d,)
    bool (joints held at a drawn value through a sweep: a finger's spreads, and joints several fingers
    share), ``free`` (d,) bool (joints of no contact finger, held away), and ``owner`` (d,) the finger each
    joint alone moves (:func:`unigrasp.grasp.proposals.joint_owners`); ``together`` (a 0-d bool) for a hand
    with a finger that has no closing joint of its own: then the shared joints close, every finger at once,
    and a pose counts only where all fingers touch within TOGETHER_STEPS steps. None for hands the sweep does
    not serve: fewer than 3 or more than 5 fingers, or no closing joint."""
    if "closing_sweep" not in hand.info:
        hand.info["closing_sweep"] = _sweep_plan(hand)
    return cast("dict[str, np.ndarray] | None", hand.info["closing_sweep"])


def _sweep_plan(hand: Hand) -> dict[str, np.ndarray] | None:
    k = hand.n_fingers
    if not (MIN_FINGERS <= k <= MAX_FINGERS and hand.dof):
        return None
    rng = np.random.default_rng(0)
    owner = joint_owners(hand, np.vstack([hand.configurations()[:32],
                                          rng.uniform(hand.lower, hand.upper, (32, hand.dof))]))
    p, _, J = hand.tip_jacobians(hand.central)  # (1, k, 3), (1, k, 6, d)
    c = p[0].mean(0)
    # d/dx_j of 1/2 sum_f |p_f - c|^2 (c held): the joint's pull away from the centroid
    g = np.einsum("ki,kij->j", p[0] - c, J[0, :, :3, :])
    spread = owner == SHARED
    for f in range(k):  # fingers
        cf = np.flatnonzero(owner == f)
        if len(cf):
            spread[cf] = np.abs(g[cf]) < SPREAD_FRACTION * np.abs(g[cf]).max()
    together = not all(((owner == f) & ~spread).any() for f in range(k))
    if together:  # a finger with no closing joint of its own: the shared joints close every finger at once
        shared = owner == SHARED
        spread[shared] = np.abs(g[shared]) < SPREAD_FRACTION * np.abs(g[owner != NONE]).max()
    if not (~spread & (owner != NONE)).any():
        return None
    closes_up = g < 0  # raising the joint brings the tips together
    plan = {"open": np.where(closes_up, hand.lower, hand.upper), "closed": np.where(closes_up, hand.upper, hand.lower),
            "spread": spread, "free": owner == NONE, "owner": owner, "together": np.array(together)}
    for v in plan.values():
        v.flags.writeable = False
    return plan


def _rotations(a_from: np.ndarray, a_to: np.ndarray, roll: np.ndarray) -> np.ndarray:
    """(B, 3, 3) rotations taking the unit a_from (3,) onto the unit rows of a_to (B, 3), then turned by
    ``roll`` (B,) radians about a_to."""
    v = np.cross(a_from[None], a_to)
    s = np.linalg.norm(v, axis=1)
    cth = a_to @ a_from
    axis = np.where(s[:, None] > 1e-9, v / np.maximum(s, 1e-12)[:, None],
                    np.cross(a_from, [1.0, 0.0, 0.0]) if abs(a_from[0]) < 0.9 else np.cross(a_from, [0.0, 1.0, 0.0]))
    axis = axis / np.linalg.norm(axis, axis=1, keepdims=True)
    ang = np.arctan2(s, cth)
    return axis_angle_matrix(a_to, roll) @ axis_angle_matrix(axis, ang)


def _directions(rng: np.random.Generator, n: int, support_plane: tuple[np.ndarray, float] | None) -> np.ndarray:
    """(n, 3) unit approach directions: within MAX_TILT_DEG of down onto the plane, or uniform."""
    if support_plane is None:
        d = rng.normal(size=(n, 3))
        return d / np.linalg.norm(d, axis=1, keepdims=True)
    up = unit_plane(support_plane)[0]
    tilt = np.arccos(1.0 - rng.random(n) * (1.0 - np.cos(np.radians(MAX_TILT_DEG))))  # uniform on the cap
    az = rng.uniform(0.0, 2 * np.pi, n)
    e1 = np.cross(up, [1.0, 0.0, 0.0]) if abs(up[0]) < 0.9 else np.cross(up, [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(up, e1)
    side = np.cos(az)[:, None] * e1 + np.sin(az)[:, None] * e2
    return -np.cos(tilt)[:, None] * up + np.sin(tilt)[:, None] * side


def closing_sets(hand: Hand, points: np.ndarray, normals: np.ndarray, *, poses: int = POSES, steps: int = STEPS,
                 seed: int = 0, support_plane: tuple[np.ndarray, float] | None = None,
                 deadline: float | None = None) -> np.ndarray:
    """Contact sets (M, k) of cloud indices, in finger order, where the hand closed on the cloud (see the
    module docstring); points, normals (P, 3), normals outward. Empty for hands the sweep does not serve
    (:func:`sweep_plan`). The poses are drawn at once and swept CHUNK_POSES at a time; ``deadline``
    (``time.perf_counter()`` seconds): no chunk is begun after it (without one, or before it, the sets are the
    same as in one sweep of every pose)."""
    k = hand.n_fingers
    plan = sweep_plan(hand)
    pts = np.asarray(points, dtype=float)
    nrm = np.asarray(normals, dtype=float)
    if plan is None or len(pts) < k:
        return np.zeros((0, k), dtype=np.int64)
    rng = np.random.default_rng(seed)
    d = hand.dof
    # per pose: where the sweep starts (a drawn part of the way from open towards central), spreads drawn
    start = rng.uniform(0.0, 0.5, (poses, 1))
    x_open = plan["open"] + start * (hand.central - plan["open"])
    x_open = np.where(plan["spread"], rng.uniform(hand.lower, hand.upper, (poses, d)), x_open)
    x_open = np.where(plan["free"], hand.held_away, x_open)
    x_closed = np.where(plan["spread"] | plan["free"], x_open, plan["closed"])
    # root poses: approach onto a drawn direction, rolled; the half-way tip centroid on a drawn target
    R = _rotations(hand.approach, _directions(rng, poses, support_plane), rng.uniform(0, 2 * np.pi, poses))
    centroid = pts.mean(0)
    target = centroid + rng.uniform(0.0, 0.6, (poses, 1)) * (pts[rng.integers(0, len(pts), poses)] - centroid)
    tree = cKDTree(pts)
    found = []
    for lo in range(0, poses, CHUNK_POSES):  # chunks of poses, each vectorised
        if deadline is not None and time.perf_counter() >= deadline:
            break
        hi = min(poses, lo + CHUNK_POSES)
        found.append(_sweep(hand, plan, tree, pts, nrm, x_open[lo:hi], x_closed[lo:hi], R[lo:hi], target[lo:hi],
                            steps, support_plane))
    sets = np.concatenate(found) if found else np.zeros((0, k), dtype=np.int64)
    if not len(sets):
        return np.zeros((0, k), dtype=np.int64)
    _, keep = np.unique(np.sort(sets, axis=1), axis=0, return_index=True)
    return sets[np.sort(keep)].astype(np.int64)


def _sweep(hand: Hand, plan: dict[str, np.ndarray], tree: cKDTree, pts: np.ndarray, nrm: np.ndarray,
           x_open: np.ndarray, x_closed: np.ndarray, R: np.ndarray, target: np.ndarray, steps: int,
           support_plane: tuple[np.ndarray, float] | None) -> np.ndarray:
    """The contact sets (M, k) of one chunk of drawn poses (B of them; module docstring, steps 2-4), in pose
    order, duplicates kept."""
    k, d, poses = hand.n_fingers, hand.dof, len(R)
    s = np.linspace(0.0, 1.0, steps)
    X = x_open[:, None] + s[None, :, None] * (x_closed - x_open)[:, None]  # (poses, S, d)
    tips, pads = hand.tip_frames(X.reshape(-1, d))  # (poses * S, k, 3), hand root frame
    tips, pads = tips.reshape(poses, steps, k, 3), pads.reshape(poses, steps, k, 3)
    t = target - np.einsum("bij,bj->bi", R, tips[:, steps // 2].mean(1))
    world = np.einsum("bij,bskj->bski", R, tips) + t[:, None, None]
    wpad = np.einsum("bij,bskj->bski", R, pads)
    # Step by step, only the tips that have not touched yet, of poses no finger touched at the open step: only
    # a finger's first touching step counts. Tips farther than REACH_M from every point touch nothing: the
    # bounded query skips them, giving them dist = inf and the index len(pts), clipped here.
    first = np.full((poses, k), -1)  # the first touching step per finger, -1 while none
    contact = np.zeros((poses, k), dtype=np.int64)
    active = np.ones((poses, k), dtype=bool)
    for step in range(steps):  # closing steps, each vectorised over the tips still open
        pb, pf = nonzero_2d(active)
        if not len(pb):
            break
        w = world[pb, step, pf]
        dist, idx = tree.query(w, distance_upper_bound=REACH_M)
        idx = np.minimum(idx, len(pts) - 1)
        hit = (np.einsum("ni,ni->n", w - pts[idx], nrm[idx]) < TOUCH_M) & (dist < REACH_M)
        first[pb[hit], pf[hit]] = step
        contact[pb[hit], pf[hit]] = idx[hit]
        active[pb[hit], pf[hit]] = False
        if step == 0:  # a tip touching at the open configuration: the pose gives no set
            active[pb[hit]] = False
    ok = (first > 0).all(axis=1)
    if plan["together"]:  # one closing motion for all: every finger touches within TOGETHER_STEPS steps
        ok &= first.max(axis=1) - first.min(axis=1) <= TOGETHER_STEPS
    b, f = np.arange(poses)[:, None], np.arange(k)[None]
    facing = np.einsum("bki,bki->bk", wpad[b, first, f], nrm[contact]) < -PAD_COS
    ok &= facing.all(axis=1)
    srt = np.sort(contact, axis=1)
    ok &= (np.diff(srt, axis=1) > 0).all(axis=1)
    if support_plane is not None and ok.any():
        from unigrasp.grasp.collision import reaches_below

        rows = np.flatnonzero(ok)
        # the configuration at contact: where the last finger touched when all close together, else each
        # finger's joints at its own touching step
        if plan["together"]:
            xs = X[rows, first[rows].max(axis=1)]
        else:
            xs = x_open[rows].copy()
            for fi in range(k):  # fingers
                cols = np.flatnonzero(plan["owner"] == fi)
                xs[:, cols] = X[rows, first[rows, fi]][:, cols]
        low = reaches_below(hand, R[rows], t[rows], xs, support_plane, TABLE_SLACK_M)
        ok[rows[low]] = False
    return contact[ok]
