"""Batched grasp inverse kinematics: hand root pose and joint values that put the fingertips on contacts.

For each candidate contact set (B of them) and each finger-to-contact assignment (cyclic shifts of the
contacts and, for 3+ fingers, of their reverse: :func:`assignments`; from 4 fingers, for the sets those
leave unsolved, every other order: :func:`other_orders`) and seed, Levenberg-Marquardt solves all
problems at once:

    unknowns   xi = (dv, dw) a world-frame twist on the root pose T = (R, t), and x (d) joint values
    residuals  R p_i(x) + t - c_s(i)                       (3 per finger, metres)
               W_N * (R n_i(x) + m_s(i))                   (3 per finger: pad normal against surface normal)

with p_i, n_i the contact point and pad normal of finger i in the root frame (:meth:`Hand.tip_jacobians`),
c, m the contact points and OUTWARD surface normals. Joint limits are enforced by projection after each
step. A problem succeeds when every tip is within CONTACT_TOL_M of its contact and every pad normal is
within NORMAL_TOL_DEG of the inward surface normal.

Seeds align the hand's canonical grasp frame (its tips at the central configuration) with the contacts:
Kabsch on the assigned points and pad normals for 3+ fingers (the assignment tried first is the one
that fits best, normals included, among those that point the hand's approach along ``prefer``); for 2
fingers the contact axis is matched and the free rotation about it is sampled.

With a support plane, a candidate solved only through it is solved again touching with each pad's
distal point (:attr:`Hand.distal_offsets`, the same pad face nearer the fingertip's end: a gripper picks a
low object off a table with the ends of its pads). A candidate still unsolved (or solved only through the
plane) is solved again with the tips rolled (:attr:`Hand.rolled_frames`: the point of a sphere pad, a
rounded fingertip or a pad's end edge that touches with the pad normal turned towards the fingertip's end,
as a curling finger meets the side of an object). ``IKResult.pad`` says which point touches.

The LM itself runs compiled (:mod:`unigrasp.grasp.ik_kernel`, numba), problem by problem; the plain
numpy version over the whole batch, :func:`lm_reference`, is kept as its reference (``backend=
"reference"``) and both give the same solutions to rounding (tests/grasp/test_ik_kernel.py).
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from unigrasp.constants import CONTACT_TOL_M, NORMAL_TOL_DEG
from unigrasp.grasp.collision import below_plane, collision_model
from unigrasp.grasp.ik_kernel import as_tuple, kabsch_centred, kernel_data, lm_kernel
from unigrasp.hands.model.hand import Hand

#: Weight of the normal residual: metres of position error per unit of normal-vector error.
W_N = 0.02
#: LM iterations.
ITERATIONS = 40
#: Initial LM damping (relative to the diagonal of J^T J) and its adaptation factors.
DAMP0, DAMP_UP, DAMP_DOWN = 1e-2, 4.0, 0.3
#: A problem is solved when every tip is within these fractions of the success tolerances.
DONE_POS, DONE_ANG = 0.1, 0.2
#: A problem within the success tolerances whose cost has not fallen by SETTLE_GAIN in SETTLE_ITERATIONS steps in
#: a row has settled: its candidate stops, as if it were done (the rest of the way is slow, and not needed).
SETTLE_GAIN, SETTLE_ITERATIONS = 0.05, 2
#: A problem whose cost has not fallen by 1 % in this many iterations in a row is given up (a local minimum).
STALL_ITERATIONS = 6
#: Extra random joint seeds tried, in a second round, for the candidates the central seed did not solve.
RETRY_SEEDS = 3
#: Retry rounds; round r uses r * RETRY_SEEDS new seeds, on the candidates still unsolved.
#: With k >= 3 fingers and a preferred approach (``prefer``), the second round and the retries try the k best-ranked
#: of the 2k finger-to-contact assignments (:func:`rank_assignments`; those past them point the hand against
#: ``prefer``): on 128 clear sets of each of 10 (hand, object) pairs with a table, all 2k found 116 valid in
#: 3.6-3.9 s, the k best 115 in 2.3 s, and the k cyclic shifts alone (before the reversed orders) 79 in 2.4 s.
#: Without ``prefer`` the retries try all 2k (the reversed orders can fit a hand's central tips better
#: than the right one at another configuration).
RETRY_ROUNDS = 2
#: Weight (metres) of the normals in the two-finger seed axes: decides them for contacts closer than ~1 cm.
NORMAL_AXIS_M = 0.01
#: Length (metres) at which pad and surface normals count in the fit that ranks finger-to-contact assignments.
RANK_NORMAL_M = 0.05
#: Rotations about the contact axis tried for two-finger seeds.
TWO_FINGER_ROLLS = 4
#: The rolled tips (:func:`rolled_hand`) are tried on the sets still not solved whose best attempt left every tip
#: within this of its contact. On the first 256 sets of 9 (hand, object) baseline cases (procedural sphere pads,
#: kinova-2f, allegro-3f, jaco-3f; 2026-12-22) the rolled tips solved 135 sets, all of them within 7.5 mm;
#: this gate keeps 69 % of the unsolved sets (the others are misses by centimetres).
ROLL_GATE_M = 2 * CONTACT_TOL_M


@dataclass
class IKResult:
    """Best solution per candidate.

    success : (B,) bool; pos_err : (B, k) metres; ang_err : (B, k) degrees; residual : (B,) max pos_err.
    R : (B, 3, 3), t : (B, 3) root pose in the contacts' frame; x : (B, d) independent joint values;
    assignment : (B, k) contact index assigned to each finger (finger i touches contact assignment[b, i]).
    pad : (B,) int8, which point of each pad touches: PAD_CENTRE (0) the contact offsets (``hand.tip_offsets``),
    PAD_DISTAL (1) the distal pad points (``hand.distal_offsets``), PAD_ROLLED (2) the rolled tips
    (``hand.rolled_frames``); see :func:`pad_variant`.
    clear : (B,) bool, the solution keeps every link above the support plane (None when none was given).
    """

    success: np.ndarray
    pos_err: np.ndarray
    ang_err: np.ndarray
    residual: np.ndarray
    R: np.ndarray
    t: np.ndarray
    x: np.ndarray
    assignment: np.ndarray
    pad: np.ndarray
    clear: np.ndarray | None = None

    @property
    def good(self) -> np.ndarray:
        """(B,) bool: solved, and above the support plane when there is one."""
        return self.success if self.clear is None else self.success & self.clear


#: The fields of an IKResult that hold one solution per candidate (copied together when merging).
SOLUTION_FIELDS = ("success", "pos_err", "ang_err", "residual", "R", "t", "x", "assignment", "pad")


#: ``IKResult.pad`` values: which point of each pad touches.
PAD_CENTRE, PAD_DISTAL, PAD_ROLLED = 0, 1, 2


def pad_variant(hand: Hand, pad: int) -> Hand:
    """The hand as the IK solved it for ``IKResult.pad`` value ``pad``: itself, :func:`distal_hand` or
    :func:`rolled_hand` (the hand itself where that variant does not exist)."""
    variant = distal_hand(hand) if pad == PAD_DISTAL else rolled_hand(hand) if pad == PAD_ROLLED else None
    return hand if variant is None else variant


def pad_offsets(hand: Hand, pad: int) -> np.ndarray:
    """(k, 3) the points of the pads that touch, in the tip link frames, for ``IKResult.pad`` value ``pad``."""
    return np.asarray(pad_variant(hand, pad).tip_offsets)


def rolled_hand(hand: Hand) -> Hand | None:
    """The hand touching with its tips rolled (``tip_offsets, tip_normals = hand.rolled_frames``), or
    None when no finger's tip is round or edged there. Built once and cached on the hand; it shares the hand's
    collision model."""
    return _touching_with(hand, "rolled_hand", lambda: hand.rolled_frames)


def distal_hand(hand: Hand) -> Hand | None:
    """The hand touching with its distal pad points (``tip_offsets = hand.distal_offsets``), or None when no
    finger has one. Built once and cached on the hand; it shares the hand's collision model."""
    return _touching_with(hand, "distal_hand", lambda: (hand.distal_offsets, hand.tip_normals))


def _touching_with(hand: Hand, key: str, frames: Callable[[], tuple[np.ndarray, np.ndarray]]) -> Hand | None:
    """The hand touching with other pad points and normals, ``frames()`` -> (k, 3), (k, 3), cached in
    ``hand.info[key]`` (False: they are the hand's own); the variant shares the hand's collision model."""
    cached = hand.info.get(key)
    if isinstance(cached, Hand) or cached is False:
        return cached or None
    offsets, normals = frames()
    if np.allclose(offsets, hand.tip_offsets) and np.allclose(normals, hand.tip_normals):
        hand.info[key] = False
        return None
    variant = dataclasses.replace(hand, tip_offsets=np.array(offsets), tip_normals=np.array(normals),
                                  info={"collision_model": collision_model(hand)})
    hand.info[key] = variant
    return variant


def _skew(v: np.ndarray) -> np.ndarray:
    """(..., 3) -> (..., 3, 3) cross-product matrices."""
    S = np.zeros((*v.shape[:-1], 3, 3))
    S[..., 0, 1], S[..., 0, 2], S[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    S[..., 1, 0], S[..., 2, 0], S[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    return S


def _exp_so3(w: np.ndarray) -> np.ndarray:
    """(..., 3) rotation vectors -> (..., 3, 3) rotations (Rodrigues)."""
    th = np.linalg.norm(w, axis=-1)[..., None, None]
    K = _skew(w)
    small = th < 1e-12
    th_s = np.where(small, 1.0, th)
    A = np.where(small, 1.0, np.sin(th_s) / th_s)
    Bc = np.where(small, 0.5, (1.0 - np.cos(th_s)) / th_s**2)
    return np.eye(3) + A * K + Bc * (K @ K)


def _kabsch(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Rotations R (B, 3, 3) minimising |R src_c - dst_c| over centred point sets (B, k, 3)."""
    return _kabsch_centred(src - src.mean(1, keepdims=True), dst - dst.mean(1, keepdims=True))


def _kabsch_centred(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Rotations R (B, 3, 3) minimising |R src - dst| over vector sets (B, k, 3), taken as they are."""
    shape = np.broadcast_shapes(src.shape, dst.shape)
    return kabsch_centred(np.ascontiguousarray(np.broadcast_to(src, shape), dtype=float),
                          np.ascontiguousarray(np.broadcast_to(dst, shape), dtype=float))


def _orthonormal(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors (B, 3) orthogonal to unit a (B, 3) and to each other."""
    helper = np.where(np.abs(a[:, :1]) < 0.9, np.array([1.0, 0, 0]), np.array([0, 1.0, 0]))
    u = np.cross(a, helper)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return u, np.cross(a, u)


def assignments(k: int) -> np.ndarray:
    """(A, k) finger-to-contact assignments tried: the cyclic shifts and, for 3+ fingers, the cyclic shifts of
    the reversed order (2 for 2 fingers, 2k for k). A rotation cannot mirror the hand, so for one order of a
    set's contacts the seed's fit reaches them from one side of their plane only; the reversed orders reach
    them from the other (with a table under the object, often the only side a hand can come from)."""
    shifts = [np.roll(np.arange(k), -s) for s in range(k)]
    if k >= 3:
        shifts += [np.roll(np.arange(k)[::-1], -s) for s in range(k)]
    return np.stack(shifts)


def _perpendicular(v: np.ndarray, a: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """Unit part of v (B, 3) perpendicular to unit a (B, 3); ``fallback`` (B, 3) where v is parallel to a."""
    u = v - np.einsum("bi,bi->b", v, a)[:, None] * a
    norm = np.linalg.norm(u, axis=1, keepdims=True)
    return np.where(norm > 1e-6, u / np.maximum(norm, 1e-12), fallback)


def seed_poses(hand: Hand, contacts: np.ndarray, x0: np.ndarray, rolls: int = TWO_FINGER_ROLLS,
               prefer: np.ndarray | None = None, normals: np.ndarray | None = None,
               frames: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Root poses that put the hand's tips (at x0 (1, d), or (B, d) one per set) over the assigned contacts
    (B, k, 3).

    Returns R (B, S, 3, 3), t (B, S, 3): S = 1 for 3+ fingers (Kabsch), S = ``rolls`` for 2 fingers,
    rolled about the contact axis; the first roll points the hand's approach as close to ``prefer``
    (B, 3) as the axis allows. With the contacts' outward ``normals`` (B, k, 3), the two-finger axes
    lean on the pad and surface normals too (NORMAL_AXIS_M), which decides them when the contacts, or
    the tips, are almost on top of each other. ``frames``: the tips and pad normals at x0 (B, k, 3) when
    the caller has them already.
    """
    tips, tip_n = hand.tip_frames(x0) if frames is None else frames
    tips = np.broadcast_to(tips, contacts.shape)
    tip_n = np.broadcast_to(tip_n, contacts.shape)
    _B, k, _ = contacts.shape
    if k >= 3:
        # Kabsch on the points and, given the contacts' normals, on the pad normals against them (as points
        # RANK_NORMAL_M away): a seed whose pads already face the surfaces needs fewer LM steps.
        if normals is None:
            R = _kabsch(tips, contacts)[:, None]
        else:
            src = np.concatenate([tips - tips.mean(1, keepdims=True), RANK_NORMAL_M * tip_n], axis=1)
            dst = np.concatenate([contacts - contacts.mean(1, keepdims=True), -RANK_NORMAL_M * normals], axis=1)
            R = _kabsch_centred(src, dst)[:, None]
    else:
        # Match the tip axis to the contact axis, then roll about it.
        # Pad 0's normal points at finger 1 and pad 1's at finger 0; a surface normal points out of the
        # object, so -m0 and m1 both point from contact 0 towards contact 1.
        a_h = tips[:, 1] - tips[:, 0] + NORMAL_AXIS_M * (tip_n[:, 0] - tip_n[:, 1])
        a_h /= np.maximum(np.linalg.norm(a_h, axis=1, keepdims=True), 1e-12)
        a_c = contacts[:, 1] - contacts[:, 0]
        if normals is not None:
            a_c = a_c + NORMAL_AXIS_M * (normals[:, 1] - normals[:, 0])
        a_c /= np.maximum(np.linalg.norm(a_c, axis=1, keepdims=True), 1e-12)
        u_h, _ = _orthonormal(a_h)
        u_h = _perpendicular(np.broadcast_to(hand.approach, a_h.shape), a_h, u_h)
        v_h = np.cross(a_h, u_h)
        u_c, _ = _orthonormal(a_c)
        if prefer is not None:
            u_c = _perpendicular(np.asarray(prefer, dtype=float), a_c, u_c)
        v_c = np.cross(a_c, u_c)
        F_h = np.stack([a_h, u_h, v_h], axis=-1)  # (B, 3, 3) columns: axis, approach, third
        rot = []
        for r in range(rolls):
            th = 2 * np.pi * r / rolls
            u = np.cos(th) * u_c + np.sin(th) * v_c
            F_c = np.stack([a_c, u, np.cross(a_c, u)], axis=-1)
            rot.append(F_c @ np.swapaxes(F_h, 1, 2))
        R = np.stack(rot, axis=1)
    t = contacts.mean(1)[:, None] - np.einsum("bsij,bj->bsi", R, tips.mean(1))
    return R, t


def _residuals(hand: Hand, R: np.ndarray, t: np.ndarray, x: np.ndarray, c: np.ndarray, m: np.ndarray,
               jac: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
    """Residual vectors (N, 6k), world tips (N, k, 3), world pad normals (N, k, 3) and, with ``jac``, the
    Jacobian (N, 6k, 6 + d) of the residual w.r.t. (dv, dw, dx)."""
    N, k, _ = c.shape
    if jac:
        p, n, J = hand.tip_jacobians(x)  # (N, k, 3), (N, k, 3), (N, k, 6, d)
    else:
        p, n = hand.tip_frames(x)
    pw = p @ np.swapaxes(R, 1, 2) + t[:, None]
    nw = n @ np.swapaxes(R, 1, 2)
    r = np.concatenate([(pw - c).reshape(N, 3 * k), (W_N * (nw + m)).reshape(N, 3 * k)], axis=1)
    if not jac:
        return r, pw, nw, None
    d = x.shape[1]
    Jr = np.zeros((N, k, 2, 3, 6 + d))
    Jr[:, :, 0, :, :3] = np.eye(3)
    Jr[:, :, 0, :, 3:6] = -_skew(pw)
    Rn = R[:, None]
    Jr[:, :, 0, :, 6:] = Rn @ J[:, :, :3]
    Sn = -_skew(nw)
    Jr[:, :, 1, :, 3:6] = W_N * Sn
    Jr[:, :, 1, :, 6:] = (W_N * Sn) @ (Rn @ J[:, :, 3:])
    # Order rows as the residual: all positions, then all normals.
    Jr = np.concatenate([Jr[:, :, 0].reshape(N, 3 * k, 6 + d), Jr[:, :, 1].reshape(N, 3 * k, 6 + d)], axis=1)
    return r, pw, nw, Jr


def _errors(pw: np.ndarray, nw: np.ndarray, c: np.ndarray, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    pos = np.linalg.norm(pw - c, axis=-1)
    cos = np.clip(-np.einsum("nki,nki->nk", nw, m), -1.0, 1.0)
    return pos, np.degrees(np.arccos(cos))


def lm_reference(hand: Hand, R: np.ndarray, t: np.ndarray, x: np.ndarray, c: np.ndarray, m: np.ndarray,
                 iterations: int, group: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Levenberg-Marquardt on N flat problems, in plain numpy over the batch (the reference of the compiled
    kernel, :func:`lm_compiled`); returns R, t, x, pos_err (N, k), ang_err (N, k).

    Only unconverged problems are evaluated each iteration (the batch shrinks as problems converge);
    problems sharing a ``group`` id (the same candidate under other assignments or seeds) stop as
    soon as one of them has converged (DONE_POS, DONE_ANG) or settled within the success tolerances
    (SETTLE_GAIN, SETTLE_ITERATIONS).
    Joint limits: a joint at a bound whose descent direction points outside is frozen for that step
    (an active set), the rest of the step is solved without it, and the result is clipped.
    """
    N, d = x.shape
    R, t, x = R.copy(), t.copy(), x.copy()
    damp = np.full(N, DAMP0)
    r, pw, nw, Jr = _residuals(hand, R, t, x, c, m, jac=True)
    cost = np.einsum("ni,ni->n", r, r)
    pos, ang = _errors(pw, nw, c, m)
    idx = np.arange(N)  # problems still being solved
    group = np.arange(N) if group is None else group
    group_done = np.zeros(int(group.max()) + 1 if N else 0, dtype=bool)
    stall = np.zeros(N, dtype=int)  # iterations in a row without a 1 % cost decrease
    settle = np.zeros(N, dtype=int)  # the same, within the success tolerances, without a SETTLE_GAIN decrease
    for _ in range(iterations):
        done = (pos[idx] < DONE_POS * CONTACT_TOL_M).all(1) & (ang[idx] < DONE_ANG * NORMAL_TOL_DEG).all(1)
        group_done[group[idx[done | (settle[idx] >= SETTLE_ITERATIONS)]]] = True
        keep = ~group_done[group[idx]] & (stall[idx] < STALL_ITERATIONS)
        idx, r, Jr = idx[keep], r[keep], Jr[keep]  # type: ignore[index]
        if not len(idx):
            break
        JrT = np.swapaxes(Jr, 1, 2)
        H = JrT @ Jr
        g = (JrT @ r[..., None])[..., 0]
        xi = x[idx]
        at_lo = (xi <= hand.lower + 1e-12) & (g[:, 6:] > 0)
        at_hi = (xi >= hand.upper - 1e-12) & (g[:, 6:] < 0)
        frozen = np.concatenate([np.zeros((len(idx), 6), dtype=bool), at_lo | at_hi], axis=1)
        H = np.where(frozen[:, :, None] | frozen[:, None, :], 0.0, H)
        g = np.where(frozen, 0.0, g)
        diag = np.einsum("nii->ni", H)
        Hd = H + (damp[idx, None] * diag + 1e-12 + frozen)[:, :, None] * np.eye(6 + d)
        step = -np.linalg.solve(Hd, g[..., None])[..., 0]
        Rot = _exp_so3(step[:, 3:6])
        R_new = Rot @ R[idx]
        t_new = np.einsum("nij,nj->ni", Rot, t[idx]) + step[:, :3]
        x_new = hand.clip(xi + step[:, 6:])
        # One kinematics pass per iteration: the trial point's residual and Jacobian; a rejected trial
        # keeps the current ones.
        r_new, pw_new, nw_new, J_new = _residuals(hand, R_new, t_new, x_new, c[idx], m[idx], jac=True)
        assert J_new is not None
        cost_new = np.einsum("ni,ni->n", r_new, r_new)
        better = cost_new < cost[idx]
        stall[idx] = np.where(cost_new < 0.99 * cost[idx], 0, stall[idx] + 1)
        good = (pos[idx] < CONTACT_TOL_M).all(1) & (ang[idx] < NORMAL_TOL_DEG).all(1)
        settle[idx] = np.where(good & ~(cost_new < (1.0 - SETTLE_GAIN) * cost[idx]), settle[idx] + 1, 0)
        b = idx[better]
        R[b], t[b], x[b] = R_new[better], t_new[better], x_new[better]
        cost[b] = cost_new[better]
        r[better], Jr[better] = r_new[better], J_new[better]
        pos[b], ang[b] = _errors(pw_new[better], nw_new[better], c[b], m[b])
        damp[idx] = np.clip(np.where(better, damp[idx] * DAMP_DOWN, damp[idx] * DAMP_UP), 1e-7, 1e7)
    return R, t, x, pos, ang


def lm_compiled(hand: Hand, R: np.ndarray, t: np.ndarray, x: np.ndarray, c: np.ndarray, m: np.ndarray,
                iterations: int, group: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`lm_reference`'s algorithm, compiled (:mod:`unigrasp.grasp.ik_kernel`); same arguments and
    returns. ``group`` ids must be sorted (each group's problems contiguous)."""
    N = len(x)
    R = np.ascontiguousarray(R, dtype=float).copy()
    t = np.ascontiguousarray(t, dtype=float).copy()
    x = np.ascontiguousarray(x, dtype=float).copy()
    c = np.ascontiguousarray(c, dtype=float)
    m = np.ascontiguousarray(m, dtype=float)
    if group is None:
        starts = np.arange(N + 1, dtype=np.int64)
    else:
        group = np.asarray(group)
        if N and np.any(np.diff(group) < 0):
            raise ValueError("group ids must be sorted")
        starts = np.flatnonzero(np.r_[True, group[1:] != group[:-1], True]).astype(np.int64) if N else (
            np.zeros(1, dtype=np.int64))
    k = c.shape[1]
    pos = np.empty((N, k))
    cosang = np.empty((N, k))
    iters = np.empty(N, dtype=np.int64)
    params = np.array([W_N, DAMP0, DAMP_UP, DAMP_DOWN, DONE_POS * CONTACT_TOL_M,
                       np.cos(np.radians(DONE_ANG * NORMAL_TOL_DEG)), STALL_ITERATIONS, CONTACT_TOL_M,
                       np.cos(np.radians(NORMAL_TOL_DEG)), SETTLE_GAIN, SETTLE_ITERATIONS], dtype=float)
    kd = kernel_data(hand)
    lm_kernel(R, t, x, c, m, starts, int(iterations), np.asarray(hand.lower, dtype=float),
              np.asarray(hand.upper, dtype=float), params, as_tuple(kd), pos, cosang, iters)
    return R, t, x, pos, np.degrees(np.arccos(np.clip(cosang, -1.0, 1.0)))


#: The LM solvers solve_ik can use: the compiled kernel (default) and its numpy reference.
LM_BACKENDS = {"compiled": lm_compiled, "reference": lm_reference}


#: solve_ik's ``orders``.
ORDERS = ("given", "others", "both", "union")


@functools.lru_cache(maxsize=8)
def other_orders(k: int) -> np.ndarray:
    """(k! - 2k, k) every finger-to-contact assignment of k >= 4 fingers that is not one of :func:`assignments`
    (empty below 4: up to 3 fingers every order is a cyclic shift of the given one or of its reverse). Cached,
    read-only."""
    tried = {tuple(a) for a in assignments(k).tolist()}
    rest = [q for q in itertools.permutations(range(k)) if q not in tried] if k >= 4 else []
    out = np.array(rest, dtype=np.int64).reshape(len(rest), k)
    out.setflags(write=False)
    return out


@functools.lru_cache(maxsize=32)
def _pool(k: int, pool: str) -> np.ndarray:
    """The assignments of :func:`rank_assignments`'s ``pool`` for k fingers (cached, read-only)."""
    if pool not in ("given", "others", "union"):
        raise ValueError(f"pool must be given, others or union, got {pool!r}")
    if k < 4 or pool == "given":
        out = assignments(k)
    else:
        out = other_orders(k) if pool == "others" else np.concatenate([assignments(k), other_orders(k)])
    out.setflags(write=False)
    return out


def rank_assignments(hand: Hand, c: np.ndarray, m: np.ndarray | None = None,
                     prefer: np.ndarray | None = None, pool: str = "given") -> np.ndarray:
    """(B, A, k) finger-to-contact assignments, best rigid fit first: of ``pool`` "given" :func:`assignments` (the
    given order's cyclic shifts and reversals), "others" the rest of the permutations (:func:`other_orders`),
    "union" both (below 4 fingers each is :func:`assignments`). The fit: the
    RMS distance between the hand's tips at the central configuration, aligned by Kabsch, and the contacts
    (B, k, 3) under each. With the contacts' outward normals ``m`` (B, k, 3), the pad normals are fitted against
    -m too, as points RANK_NORMAL_M away (most hands' tip polygons alone do not tell their cyclic shifts apart).
    With ``prefer`` (B, 3), assignments whose fit points the hand's approach against it (from under a table)
    come after all the others."""
    k = c.shape[1]
    table = _pool(k, pool)
    B, A = len(c), len(table)
    tips, tip_n = hand.tip_frames(hand.central)
    ca = c[:, table].reshape(B * A, k, 3)
    src = np.broadcast_to(tips[0] - tips[0].mean(0), ca.shape)
    dst = ca - ca.mean(1, keepdims=True)
    if m is not None:
        ma = m[:, table].reshape(B * A, k, 3)
        src = np.concatenate([src, np.broadcast_to(RANK_NORMAL_M * tip_n[0], ca.shape)], axis=1)
        dst = np.concatenate([dst, -RANK_NORMAL_M * ma], axis=1)
    R = _kabsch_centred(src, dst)
    fit = np.einsum("bij,bkj->bki", R, src) - dst
    rms = np.sqrt((fit**2).sum(-1).mean(-1)).reshape(B, A)
    if prefer is not None:
        approach = (R @ hand.approach).reshape(B, A, 3)
        rms = rms + np.where(np.einsum("bai,bi->ba", approach, np.asarray(prefer, dtype=float)) < 0, 1e3, 0.0)
    return table[np.argsort(rms, axis=1, kind="stable")]


def _solve_stage(hand: Hand, c: np.ndarray, m: np.ndarray, seeds: np.ndarray, iterations: int, rolls: int,
                 prefer: np.ndarray | None = None, assign: np.ndarray | None = None,
                 backend: str = "compiled", support_plane: tuple[np.ndarray, float] | None = None) -> IKResult:
    """Every (assignment, seed, roll) problem of every candidate, solved in one batch; best per candidate.

    seeds : (J, d) joint seeds for every candidate, or (B, J, d) per candidate.
    assign : (B, A, k) the finger-to-contact assignments to try per candidate (default: all cyclic ones).
    Best: a successful problem over a failed one; with a ``support_plane``, among successes one whose
    links all stay above it (:func:`unigrasp.grasp.collision.below_plane`) over one that enters it; then the
    one whose approach direction is closest to ``prefer`` (B, 3) when given, else the lowest residual;
    among failures the lowest residual."""
    B, k, _ = c.shape
    d = hand.dof
    if assign is None:
        assign = np.broadcast_to(assignments(k), (B, len(assignments(k)), k))
    A, Jn = assign.shape[1], seeds.shape[-2]
    per_set = seeds.ndim == 3
    # Problems: candidate b, assignment a, seed j, roll s -> flattened N = B * A * J * S.
    ca = np.take_along_axis(c[:, None], assign[..., None], axis=2)  # (B, A, k, 3): contact of finger i
    ma = np.take_along_axis(m[:, None], assign[..., None], axis=2)
    # Seed poses of every (candidate, assignment, seed) in one call; the seeds' tips once each.
    x0 = (np.repeat(seeds, A, axis=0).reshape(B * A * Jn, d) if per_set else np.tile(seeds, (B * A, 1)))
    if per_set:
        frames = hand.tip_frames(x0)
    else:
        p0, n0 = hand.tip_frames(seeds)
        frames = (np.tile(p0, (B * A, 1, 1)), np.tile(n0, (B * A, 1, 1)))
    pref = None if prefer is None else np.repeat(prefer, A * Jn, axis=0)
    R0, t0 = seed_poses(hand, np.repeat(ca.reshape(B * A, k, 3), Jn, axis=0), x0, rolls, pref,
                        np.repeat(ma.reshape(B * A, k, 3), Jn, axis=0), frames)
    R = R0.reshape(B * A, Jn, *R0.shape[1:])  # (B*A, J, S, 3, 3)
    t = t0.reshape(B * A, Jn, *t0.shape[1:])
    S = R.shape[2]
    N = B * A * Jn * S
    xs = seeds[:, None, :, None, :] if per_set else seeds[None, None, :, None, :]
    x = np.broadcast_to(xs, (B, A, Jn, S, d)).reshape(N, d).copy()
    cN = np.broadcast_to(ca[:, :, None, None], (B, A, Jn, S, k, 3)).reshape(N, k, 3)
    mN = np.broadcast_to(ma[:, :, None, None], (B, A, Jn, S, k, 3)).reshape(N, k, 3)
    group = np.repeat(np.arange(B), A * Jn * S)
    R, t, x, pos, ang = LM_BACKENDS[backend](hand, R.reshape(N, 3, 3), t.reshape(N, 3), x, cN, mN, iterations, group)
    ok: np.ndarray = np.all(pos < CONTACT_TOL_M, axis=1) & np.all(ang < NORMAL_TOL_DEG, axis=1)
    # Best problem per candidate: successful first, then the lowest worst-tip error.
    score = pos.max(1) + np.where(ok, 0.0, 1e3)
    if prefer is not None:
        approach = R @ hand.approach  # (N, 3)
        pref = np.repeat(np.asarray(prefer, dtype=float).reshape(-1, 3), A * Jn * S, axis=0)
        pref = pref / np.maximum(np.linalg.norm(pref, axis=1, keepdims=True), 1e-12)
        score = np.where(ok, -np.einsum("ni,ni->n", approach, pref), score)
    clear = None
    if support_plane is not None:  # a solution through the table loses to every one above it
        solved = np.flatnonzero(ok)
        clear = np.zeros(N, dtype=bool)
        clear[solved] = ~below_plane(hand, R[solved], t[solved], x[solved], support_plane)
        score[solved] += 10.0 * ~clear[solved]
    per = A * Jn * S
    best = np.argmin(score.reshape(B, per), axis=1) + np.arange(B) * per
    a_idx = (best % per) // (Jn * S)
    return IKResult(
        success=ok[best], pos_err=pos[best], ang_err=ang[best], residual=pos[best].max(1),
        R=R[best], t=t[best], x=x[best], assignment=assign[np.arange(B), a_idx], pad=np.zeros(B, dtype=np.int8),
        clear=None if clear is None else clear[best],
    )


def solve_ik(
    hand: Hand,
    points: np.ndarray,
    normals: np.ndarray,
    *,
    x_seeds: np.ndarray | None = None,
    retry_seeds: int = RETRY_SEEDS,
    iterations: int = ITERATIONS,
    rolls: int = TWO_FINGER_ROLLS,
    seed: int = 0,
    prefer: np.ndarray | None = None,
    backend: str = "compiled",
    support_plane: tuple[np.ndarray, float] | None = None,
    distal: bool = True,
    rolled: bool = True,
    orders: str = "both",
) -> IKResult:
    """IK for B candidate contact sets at once.

    points, normals : (B, k, 3) contact points and OUTWARD unit surface normals, k = hand.n_fingers.
    x_seeds : (J, d) joint seeds of the first round (default: the central configuration); joints that
    move no contact tip (:attr:`Hand.free_joints`) are set to :attr:`Hand.held_away` in every seed. Every
    (assignment, roll, seed) combination is solved; candidates still unsolved get a second round with
    ``retry_seeds`` random joint seeds (seeded by ``seed``). The best per candidate is returned: among
    its successful solutions the one whose approach direction (``hand.approach`` in the world) is
    closest to ``prefer`` (3,) or (B, 3) -- e.g. down onto a table -- else the lowest residual; with a
    ``support_plane`` (normal, offset), solutions that keep every link above it come first.
    backend : "compiled" (the numba kernel) or "reference" (the same LM in plain numpy), see LM_BACKENDS.
    distal : with a ``support_plane``, candidates solved only through it are solved again, the same way,
    touching with the pads' distal points (:func:`distal_hand`); where that stays above the plane it is
    taken, with ``pad`` PAD_DISTAL. rolled : candidates still unsolved, or solved only through the plane, whose
    best attempt has every tip within ROLL_GATE_M of its contact, are solved again the same way with the round
    tips rolled (:func:`rolled_hand`), ``pad`` PAD_ROLLED.
    orders : which finger-to-contact assignments, from 4 fingers on (below, every order is tried): "given" the
    cyclic shifts of the contacts' order and of its reverse (:func:`assignments`); "others" every other
    permutation (:func:`other_orders`), the same rounds over them; "both" the given ones, then, for the
    candidates they leave unsolved or solved only through the plane, the others; "union" one pass, the same
    rounds over the given and the other orders ranked together (about half the time of "both" on a network's
    sets, and it finds a few fewer: docs/RESULTS.md "PSSN accuracy", session 25; the service's quick pass). A
    set listed in an order that is not its contacts' order around the hand (a network ranks them so) has its
    right assignment among the others only.
    """
    if backend not in LM_BACKENDS:
        raise ValueError(f"backend must be one of {sorted(LM_BACKENDS)}, got {backend!r}")
    if orders not in ORDERS:
        raise ValueError(f"orders must be one of {', '.join(ORDERS)}, got {orders!r}")
    c = np.asarray(points, dtype=float)
    m = np.asarray(normals, dtype=float)
    if c.ndim != 3 or c.shape != m.shape or c.shape[1] != hand.n_fingers or c.shape[2] != 3:
        raise ValueError(f"points and normals must be (B, {hand.n_fingers}, 3), got {c.shape} and {m.shape}")
    seeds = hand.central[None] if x_seeds is None else np.atleast_2d(np.asarray(x_seeds, dtype=float))
    free = hand.free_joints
    seeds = _hold(hand, seeds, free)
    B = len(c)
    pref = None if prefer is None else np.broadcast_to(np.asarray(prefer, dtype=float), (B, 3))
    k = c.shape[1]
    if k >= 3 and B:
        # Round 0: only the assignment that fits the hand's tip layout best; the others for what it misses.
        ranked = rank_assignments(hand, c, m, pref, "given" if orders == "both" else orders)
        res = _solve_stage(hand, c, m, seeds, iterations, rolls, pref, ranked[:, :1], backend, support_plane)
        fail = np.flatnonzero(~res.good)  # unsolved, or solved only through the table
        if len(fail):
            again = _solve_stage(hand, c[fail], m[fail], seeds, iterations, rolls,
                                 None if pref is None else pref[fail], ranked[fail, 1:k], backend,
                                 support_plane)
            _merge(res, again, fail)
    else:
        res = _solve_stage(hand, c, m, seeds, iterations, rolls, pref, backend=backend, support_plane=support_plane)
    rng = np.random.default_rng(seed)
    for round_ in range(RETRY_ROUNDS if hand.dof > 0 and retry_seeds > 0 else 0):
        fail = np.flatnonzero(~res.good)
        if not len(fail):
            break
        more = _hold(hand, rng.uniform(hand.lower, hand.upper, size=(retry_seeds * (round_ + 1), hand.dof)), free)
        retry_assign = None if k < 3 else ranked[fail, :k if pref is not None else 2 * k]
        again = _solve_stage(hand, c[fail], m[fail], more, iterations, rolls, None if pref is None else pref[fail],
                             retry_assign, backend, support_plane)
        _merge(res, again, fail)

    def again_with(variant: Hand, rows: np.ndarray, pad: int, how: str = orders) -> None:
        """Solve ``rows`` again, the same way, touching with ``variant``'s pad points (over the assignments of
        ``how``); keep what is better."""
        if len(rows):
            again = solve_ik(variant, c[rows], m[rows], x_seeds=x_seeds, retry_seeds=retry_seeds,
                             iterations=iterations, rolls=rolls, seed=seed, prefer=None if pref is None else pref[rows],
                             backend=backend, support_plane=support_plane, distal=False, rolled=False, orders=how)
            again.pad[:] = pad
            _merge(res, again, rows)

    if orders == "both" and k >= 4:  # the given order's shifts left these: every other order, the same way
        again_with(hand, np.flatnonzero(~res.good), PAD_CENTRE, "others")

    low = distal_hand(hand) if distal and support_plane is not None else None
    if low is not None and res.clear is not None:
        rows = np.flatnonzero(res.success & ~res.clear)  # solved, but only through the table
        again_with(low, rows, PAD_DISTAL)
    turned = rolled_hand(hand) if rolled else None
    if turned is not None:
        # unsolved or solved only through the table, with every tip already near its contact: the rolled point
        # is a few mm from the pad's, so a set the pads miss by more is not one the rolled tips reach
        again_with(turned, np.flatnonzero(~res.good & (res.pos_err.max(axis=1) < ROLL_GATE_M)), PAD_ROLLED)
    return res


def _hold(hand: Hand, seeds: np.ndarray, free: np.ndarray) -> np.ndarray:
    """Seeds with the joints that move no contact tip at :attr:`Hand.held_away` (LM never moves them:
    their Jacobian columns are zero), so the fingers that do not touch stay out of the way."""
    if not free.any():
        return seeds
    out = np.array(seeds, dtype=float)
    out[:, free] = hand.held_away[free]
    return out


def _merge(res: IKResult, again: IKResult, rows: np.ndarray) -> None:
    """Take ``again``'s solutions for res[rows] where they are better: above the support plane over through
    it, solved over unsolved, and between two unsolved ones the lower residual."""
    rank_new = again.good.astype(int) + again.success
    rank_old = res.good[rows].astype(int) + res.success[rows]
    take = (rank_new > rank_old) | ((rank_new == 0) & (rank_old == 0) & (again.residual < res.residual[rows]))
    for name in SOLUTION_FIELDS:
        getattr(res, name)[rows[take]] = getattr(again, name)[take]
    if res.clear is not None and again.clear is not None:
        res.clear[rows[take]] = again.clear[take]
