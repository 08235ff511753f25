"""The compiled Levenberg-Marquardt kernel behind :func:`unigrasp.grasp.ik.solve_ik` (numba).

It runs, problem by problem, the algorithm of the numpy reference :func:`unigrasp.grasp.ik.lm_reference`:
the same residual (tip positions, W_N * pad normals), the same Jacobian, the same damping schedule,
the same joint-limit active set and the same stopping rules (a problem is done within DONE_POS /
DONE_ANG of the tolerances, given up after STALL_ITERATIONS without a 1 % decrease, and every problem
of a group -- one candidate's assignments and seeds -- stops when one of them is done). Only the order
of floating-point sums differs, so both give the same solutions to rounding
(tests/grasp/test_ik_kernel.py).

Why compiled: the reference evaluates the whole batch per iteration in numpy, ~1-2 ms of call overhead
per iteration whatever the batch; here one iteration of a 3-finger, 12-joint problem is a few
microseconds. The kinematics are the hand's :class:`~unigrasp.hands.model.kinematics.KinematicTree`,
flattened once per hand by :func:`kernel_data` (cached on the hand). The kernels release the GIL
(``nogil``): a running IK does not stall the service's other threads.

Shapes: N problems, k fingers, d independent joints, n movable joints, D = 6 + d unknowns.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from unigrasp.hands.model.hand import Hand


@dataclass(frozen=True)
class KernelData:
    """A hand's kinematics for the kernel, as flat arrays (all in the root frame).

    parent : (n,) parent joint or -1; M : (n, 3, 9) motion table (Rm Rq(th) = [1, sin, 1 - cos] . M);
    pl : (n, 3) joint origin in its parent frame; axis : (n, 3); travel : (n, 3) Rm axis (prismatic);
    prism : (n,) bool; leader : (n,) independent joint driving each joint, mult, offset : (n,) with
    ``q = mult * x[leader] + offset``; tip_joint : (k,) joint moving each tip (-1: fixed on the root);
    tip_p, tip_n : (k, 3) contact point and pad normal in that joint's frame; anc : (k, n) the joints
    moving each tip (padded -1); anc_slot : (k, n) each one's column among the finger's own columns;
    fcols : (k, dmax) the finger's independent joints (padded -1); n_fcols : (k,).
    """

    parent: np.ndarray
    M: np.ndarray
    pl: np.ndarray
    axis: np.ndarray
    travel: np.ndarray
    prism: np.ndarray
    leader: np.ndarray
    mult: np.ndarray
    offset: np.ndarray
    tip_joint: np.ndarray
    tip_p: np.ndarray
    tip_n: np.ndarray
    anc: np.ndarray
    anc_slot: np.ndarray
    fcols: np.ndarray
    n_fcols: np.ndarray


def as_tuple(kd: KernelData) -> tuple[np.ndarray, ...]:
    """The arrays of ``kd`` in field order, as :func:`lm_kernel` takes them."""
    return (kd.parent, kd.M, kd.pl, kd.axis, kd.travel, kd.prism, kd.leader, kd.mult, kd.offset, kd.tip_joint,
            kd.tip_p, kd.tip_n, kd.anc, kd.anc_slot, kd.fcols, kd.n_fcols)


def kernel_data(hand: Hand) -> KernelData:
    """The hand's :class:`KernelData`, built once per (hand, tip frames) and cached on the hand."""
    key = (hand.tip_links.tobytes(), np.asarray(hand.tip_offsets).tobytes(), np.asarray(hand.tip_normals).tobytes())
    cached = hand.info.get("ik_kernel")
    if isinstance(cached, tuple) and cached[0] == key:
        return cached[1]
    tree = hand.tree
    n, d = tree.n, tree.dof
    A = tree.A
    if n and np.any((A != 0).sum(axis=1) != 1):
        raise ValueError("every joint must follow exactly one independent joint (q = m x_leader + o)")
    leader = np.argmax(A != 0, axis=1) if n else np.zeros(0, dtype=int)
    mult = A[np.arange(n), leader] if n else np.zeros(0)
    M, travel = tree._motion_tables
    k = len(hand.tip_links)
    tip_joint = tree.link_joint[hand.tip_links].astype(np.int64)
    Lp = tree.link_placement[hand.tip_links]
    tip_p = Lp[:, :3, 3] + np.einsum("kij,kj->ki", Lp[:, :3, :3], hand.tip_offsets)
    tip_n = np.einsum("kij,kj->ki", Lp[:, :3, :3], hand.tip_normals)
    anc = np.full((k, max(n, 1)), -1, dtype=np.int64)
    anc_slot = np.full((k, max(n, 1)), -1, dtype=np.int64)
    fcols = np.full((k, max(d, 1)), -1, dtype=np.int64)
    n_fcols = np.zeros(k, dtype=np.int64)
    for f in range(k):
        joints = np.flatnonzero(tree.ancestors(int(tip_joint[f])))
        cols = sorted({int(leader[j]) for j in joints})
        anc[f, : len(joints)] = joints
        anc_slot[f, : len(joints)] = [cols.index(int(leader[j])) for j in joints]
        fcols[f, : len(cols)] = cols
        n_fcols[f] = len(cols)
    data = KernelData(
        parent=tree.parent.astype(np.int64), M=np.ascontiguousarray(M),
        pl=np.ascontiguousarray(tree.placement[:, :3, 3]),
        axis=np.ascontiguousarray(tree.axis, dtype=float), travel=np.ascontiguousarray(travel),
        prism=tree.prismatic.astype(np.bool_), leader=leader.astype(np.int64), mult=mult.astype(float),
        offset=tree.b.astype(float), tip_joint=tip_joint, tip_p=tip_p, tip_n=tip_n, anc=anc, anc_slot=anc_slot,
        fcols=fcols, n_fcols=n_fcols,
    )
    hand.info["ik_kernel"] = (key, data)
    return data


@nb.njit(cache=True, fastmath=True, nogil=True)
def _fk(x, kd_parent, kd_M, kd_pl, kd_travel, kd_prism, kd_leader, kd_mult, kd_offset, Rj, pj):  # type: ignore[no-untyped-def]
    """Joint frames after their motion, (n, 3, 3) and (n, 3), into Rj, pj."""
    n = kd_parent.shape[0]
    Rl = np.empty((3, 3))
    pl = np.empty(3)
    for i in range(n):
        q = kd_mult[i] * x[kd_leader[i]] + kd_offset[i]
        if kd_prism[i]:
            s, c1 = 0.0, 0.0
        else:
            s, c1 = np.sin(q), 1.0 - np.cos(q)
        for a in range(3):
            for b in range(3):
                Rl[a, b] = kd_M[i, 0, 3 * a + b] + s * kd_M[i, 1, 3 * a + b] + c1 * kd_M[i, 2, 3 * a + b]
            pl[a] = kd_pl[i, a] + (q * kd_travel[i, a] if kd_prism[i] else 0.0)
        par = kd_parent[i]
        if par < 0:
            for a in range(3):
                pj[i, a] = pl[a]
                for b in range(3):
                    Rj[i, a, b] = Rl[a, b]
        else:
            for a in range(3):
                acc = pj[par, a]
                for b in range(3):
                    acc += Rj[par, a, b] * pl[b]
                    v = 0.0
                    for e in range(3):
                        v += Rj[par, a, e] * Rl[e, b]
                    Rj[i, a, b] = v
                pj[i, a] = acc


@nb.njit(cache=True, fastmath=True, nogil=True)
def _tips(R, t, x, c, m, w_n, kd, Rj, pj, P, Pw, Nw, r, pos, cosang):  # type: ignore[no-untyped-def]
    """Forward kinematics and residual at (R, t, x); returns the cost |r|^2.

    Writes the joint frames Rj (n, 3, 3), pj (n, 3); per finger the tip in the root frame P (k, 3), the
    world tip Pw and pad normal Nw (k, 3), the residual r (k, 6) (position, then w_n * normal), the tip
    error pos (k,) and cos(pad normal, -surface normal) cosang (k,)."""
    parent, M, pl, _axis, travel, prism, leader, mult, offset, tip_joint, tip_p, tip_n = kd[:12]
    _fk(x, parent, M, pl, travel, prism, leader, mult, offset, Rj, pj)
    k = c.shape[0]
    cost = 0.0
    nr = np.empty(3)
    for f in range(k):
        j0 = tip_joint[f]
        for a in range(3):
            if j0 < 0:
                P[f, a] = tip_p[f, a]
                nr[a] = tip_n[f, a]
            else:
                P[f, a] = (pj[j0, a] + Rj[j0, a, 0] * tip_p[f, 0] + Rj[j0, a, 1] * tip_p[f, 1]
                           + Rj[j0, a, 2] * tip_p[f, 2])
                nr[a] = Rj[j0, a, 0] * tip_n[f, 0] + Rj[j0, a, 1] * tip_n[f, 1] + Rj[j0, a, 2] * tip_n[f, 2]
        for a in range(3):
            Pw[f, a] = t[a] + R[a, 0] * P[f, 0] + R[a, 1] * P[f, 1] + R[a, 2] * P[f, 2]
            Nw[f, a] = R[a, 0] * nr[0] + R[a, 1] * nr[1] + R[a, 2] * nr[2]
            r[f, a] = Pw[f, a] - c[f, a]
            r[f, 3 + a] = w_n * (Nw[f, a] + m[f, a])
        pos[f] = np.sqrt(r[f, 0] * r[f, 0] + r[f, 1] * r[f, 1] + r[f, 2] * r[f, 2])
        cosang[f] = -(Nw[f, 0] * m[f, 0] + Nw[f, 1] * m[f, 1] + Nw[f, 2] * m[f, 2])
        for a in range(6):
            cost += r[f, a] * r[f, a]
    return cost


@nb.njit(cache=True, fastmath=True, nogil=True)
def _normal_equations(R, w_n, kd, Rj, pj, P, Pw, Nw, r, H, g, Jl, Jv, Jw, gidx):  # type: ignore[no-untyped-def]
    """J^T J into H (D, D) and J^T r into g (D,) from a :func:`_tips` pass; J is the residual's Jacobian
    w.r.t. (dv, dw, dx). Each finger's rows touch only the root twist and the finger's own joints, so
    they are formed over those columns (Jl (6 + dmax, 6), one row per column) and scattered.
    Scratch: Jv, Jw (dmax, 3), gidx (6 + dmax,) int."""
    axis, prism, mult = kd[3], kd[5], kd[7]
    anc, anc_slot, fcols, n_fcols = kd[12], kd[13], kd[14], kd[15]
    k = P.shape[0]
    D = H.shape[0]
    for a in range(D):
        g[a] = 0.0
        for b in range(D):
            H[a, b] = 0.0
    for f in range(k):
        nc = n_fcols[f]
        for b in range(nc):
            for a in range(3):
                Jv[b, a] = 0.0
                Jw[b, a] = 0.0
        for ai in range(anc.shape[1]):  # the tip Jacobian in the root frame, over the finger's columns
            i = anc[f, ai]
            if i < 0:
                break
            col = anc_slot[f, ai]
            w0 = Rj[i, 0, 0] * axis[i, 0] + Rj[i, 0, 1] * axis[i, 1] + Rj[i, 0, 2] * axis[i, 2]
            w1 = Rj[i, 1, 0] * axis[i, 0] + Rj[i, 1, 1] * axis[i, 1] + Rj[i, 1, 2] * axis[i, 2]
            w2 = Rj[i, 2, 0] * axis[i, 0] + Rj[i, 2, 1] * axis[i, 1] + Rj[i, 2, 2] * axis[i, 2]
            mu = mult[i]
            if prism[i]:
                Jv[col, 0] += mu * w0
                Jv[col, 1] += mu * w1
                Jv[col, 2] += mu * w2
            else:
                r0, r1, r2 = P[f, 0] - pj[i, 0], P[f, 1] - pj[i, 1], P[f, 2] - pj[i, 2]
                Jv[col, 0] += mu * (w1 * r2 - w2 * r1)
                Jv[col, 1] += mu * (w2 * r0 - w0 * r2)
                Jv[col, 2] += mu * (w0 * r1 - w1 * r0)
                Jw[col, 0] += mu * w0
                Jw[col, 1] += mu * w1
                Jw[col, 2] += mu * w2
        # Rows of the residual (position [I, -[pw]x, R Jv]; normal [0, -w_n [nw]x, -w_n [nw]x R Jw]),
        # stored by column: Jl[col, row].
        px, py, pz = Pw[f, 0], Pw[f, 1], Pw[f, 2]
        nx, ny, nz = w_n * Nw[f, 0], w_n * Nw[f, 1], w_n * Nw[f, 2]
        for a in range(6):
            for e in range(6):
                Jl[a, e] = 0.0
        Jl[0, 0] = Jl[1, 1] = Jl[2, 2] = 1.0
        Jl[3, 1], Jl[3, 2], Jl[3, 4], Jl[3, 5] = -pz, py, -nz, ny
        Jl[4, 0], Jl[4, 2], Jl[4, 3], Jl[4, 5] = pz, -px, nz, -nx
        Jl[5, 0], Jl[5, 1], Jl[5, 3], Jl[5, 4] = -py, px, -ny, nx
        for b in range(nc):
            v0 = R[0, 0] * Jv[b, 0] + R[0, 1] * Jv[b, 1] + R[0, 2] * Jv[b, 2]
            v1 = R[1, 0] * Jv[b, 0] + R[1, 1] * Jv[b, 1] + R[1, 2] * Jv[b, 2]
            v2 = R[2, 0] * Jv[b, 0] + R[2, 1] * Jv[b, 1] + R[2, 2] * Jv[b, 2]
            u0 = R[0, 0] * Jw[b, 0] + R[0, 1] * Jw[b, 1] + R[0, 2] * Jw[b, 2]
            u1 = R[1, 0] * Jw[b, 0] + R[1, 1] * Jw[b, 1] + R[1, 2] * Jw[b, 2]
            u2 = R[2, 0] * Jw[b, 0] + R[2, 1] * Jw[b, 1] + R[2, 2] * Jw[b, 2]
            Jl[6 + b, 0], Jl[6 + b, 1], Jl[6 + b, 2] = v0, v1, v2
            Jl[6 + b, 3] = u1 * nz - u2 * ny  # -w_n [nw]x u = u x (w_n nw)
            Jl[6 + b, 4] = u2 * nx - u0 * nz
            Jl[6 + b, 5] = u0 * ny - u1 * nx
        for b in range(6):
            gidx[b] = b
        for b in range(nc):
            gidx[6 + b] = 6 + fcols[f, b]
        L = 6 + nc
        for a in range(L):
            ga = gidx[a]
            acc = 0.0
            for e in range(6):
                acc += Jl[a, e] * r[f, e]
            g[ga] += acc
            for b in range(a, L):
                acc = 0.0
                for e in range(6):
                    acc += Jl[a, e] * Jl[b, e]
                H[ga, gidx[b]] += acc
    for a in range(D):  # each block summed one triangle (gidx increases); mirror it
        for b in range(a + 1, D):
            H[b, a] = H[a, b]


@nb.njit(cache=True, fastmath=True, nogil=True)
def _cholesky_solve(A, b, out, L):  # type: ignore[no-untyped-def]
    """Solve A out = b for symmetric positive definite A (D, D); L (D, D) scratch for the factor."""
    D = A.shape[0]
    inv = np.empty(D)  # 1 / L[i, i]
    for i in range(D):
        for j in range(i + 1):
            s = A[i, j]
            for e in range(j):
                s -= L[i, e] * L[j, e]
            if i == j:
                L[i, i] = np.sqrt(max(s, 1e-300))
                inv[i] = 1.0 / L[i, i]
            else:
                L[i, j] = s * inv[j]
    for i in range(D):
        s = b[i]
        for e in range(i):
            s -= L[i, e] * out[e]
        out[i] = s * inv[i]
    for i in range(D - 1, -1, -1):
        s = out[i]
        for e in range(i + 1, D):
            s -= L[e, i] * out[e]
        out[i] = s * inv[i]


@nb.njit(cache=True, fastmath=True, nogil=True)
def _exp_rot(w, out, K):  # type: ignore[no-untyped-def]
    """Rodrigues: rotation vector (3,) -> (3, 3) into out; K (3, 3) scratch."""
    th = np.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    if th < 1e-12:
        A, Bc = 1.0, 0.5
    else:
        A, Bc = np.sin(th) / th, (1.0 - np.cos(th)) / (th * th)
    K[0, 1], K[0, 2], K[1, 2] = -w[2], w[1], -w[0]
    K[1, 0], K[2, 0], K[2, 1] = w[2], -w[1], w[0]
    for a in range(3):
        for b in range(3):
            kk = K[a, 0] * K[0, b] + K[a, 1] * K[1, b] + K[a, 2] * K[2, b]
            out[a, b] = (1.0 if a == b else 0.0) + A * K[a, b] + Bc * kk


@nb.njit(cache=True, fastmath=True, nogil=True)
def lm_kernel(R, t, x, c, m, starts, iterations, lower, upper, params, kd, pos, cosang, iters):  # type: ignore[no-untyped-def]
    """LM on N problems in place: R (N, 3, 3), t (N, 3), x (N, d); contacts c, outward normals m (N, k, 3).

    Problems starts[g] .. starts[g + 1] - 1 form group g (solved in lockstep, stopped together).
    params = (w_n, damp0, damp_up, damp_down, done_pos_m, done_cos, stall_iterations); kd: the arrays of
    :class:`KernelData` as a tuple, in field order. Writes pos (N, k) tip errors, cosang (N, k) cosines of
    the pad-normal errors and iters (N,) the steps each problem took.
    """
    w_n, damp0, damp_up, damp_down, done_pos, done_cos = params[:6]
    stall_max = int(params[6])
    ok_pos, ok_cos, settle_gain, settle_max = params[7], params[8], params[9], int(params[10])
    d = x.shape[1]
    k = c.shape[1]
    D = 6 + d
    n = max(kd[0].shape[0], 1)
    dmax = kd[14].shape[1]
    G = starts.shape[0] - 1
    gmax = 0
    for gi in range(G):
        gmax = max(gmax, starts[gi + 1] - starts[gi])
    # Per member of a group: current H, g, cost, damping, stall count.
    Hs = np.empty((gmax, D, D))
    gs = np.empty((gmax, D))
    cost = np.empty(gmax)
    damp = np.empty(gmax)
    stall = np.empty(gmax, dtype=np.int64)
    settle = np.empty(gmax, dtype=np.int64)
    # Scratch: the kinematics pass (tips ...) and the trial point (... _t).
    Rj, pj = np.empty((n, 3, 3)), np.empty((n, 3))
    P, Pw, Nw, r = np.empty((k, 3)), np.empty((k, 3)), np.empty((k, 3)), np.empty((k, 6))
    pos_t, cos_t = np.empty(k), np.empty(k)
    Jl, Jv, Jw = np.empty((6 + dmax, 6)), np.empty((dmax, 3)), np.empty((dmax, 3))
    gidx = np.empty(6 + dmax, dtype=np.int64)
    Hd, gd, step, Lc = np.empty((D, D)), np.empty(D), np.empty(D), np.zeros((D, D))
    frozen = np.empty(D, dtype=np.bool_)
    Rot, K3, Rn, tn, xn = np.empty((3, 3)), np.zeros((3, 3)), np.empty((3, 3)), np.empty(3), np.empty(d)
    for gi in range(G):
        s0, s1 = starts[gi], starts[gi + 1]
        for j in range(s0, s1):
            u = j - s0
            cost[u] = _tips(R[j], t[j], x[j], c[j], m[j], w_n, kd, Rj, pj, P, Pw, Nw, r, pos[j], cosang[j])
            _normal_equations(R[j], w_n, kd, Rj, pj, P, Pw, Nw, r, Hs[u], gs[u], Jl, Jv, Jw, gidx)
            damp[u] = damp0
            stall[u] = 0
            settle[u] = 0
            iters[j] = 0
        for _ in range(iterations):
            done = False
            for j in range(s0, s1):
                ok = True
                for f in range(k):
                    if not (pos[j, f] < done_pos and cosang[j, f] > done_cos):
                        ok = False
                        break
                if ok or settle[j - s0] >= settle_max:
                    done = True
                    break
            if done:
                break
            active = 0
            for j in range(s0, s1):
                u = j - s0
                if stall[u] >= stall_max:
                    continue
                active += 1
                iters[j] += 1
                # Active set: a joint at a bound whose descent direction points outside is frozen.
                for a in range(D):
                    frozen[a] = False
                for a in range(d):
                    ga = gs[u, 6 + a]
                    if (x[j, a] <= lower[a] + 1e-12 and ga > 0) or (x[j, a] >= upper[a] - 1e-12 and ga < 0):
                        frozen[6 + a] = True
                for a in range(D):
                    gd[a] = 0.0 if frozen[a] else gs[u, a]
                    for b in range(D):
                        Hd[a, b] = 0.0 if (frozen[a] or frozen[b]) else Hs[u, a, b]
                for a in range(D):
                    Hd[a, a] += damp[u] * Hd[a, a] + 1e-12 + (1.0 if frozen[a] else 0.0)
                _cholesky_solve(Hd, gd, step, Lc)
                for a in range(D):
                    step[a] = -step[a]
                _exp_rot(step[3:6], Rot, K3)
                for a in range(3):
                    acc = step[a]
                    for b in range(3):
                        acc += Rot[a, b] * t[j, b]
                        Rn[a, b] = Rot[a, 0] * R[j, 0, b] + Rot[a, 1] * R[j, 1, b] + Rot[a, 2] * R[j, 2, b]
                    tn[a] = acc
                for a in range(d):
                    xn[a] = min(max(x[j, a] + step[6 + a], lower[a]), upper[a])
                c_new = _tips(Rn, tn, xn, c[j], m[j], w_n, kd, Rj, pj, P, Pw, Nw, r, pos_t, cos_t)
                if c_new < 0.99 * cost[u]:
                    stall[u] = 0
                else:
                    stall[u] += 1
                # A problem already within the success tolerances settles once its steps gain little.
                good = True
                for f in range(k):
                    if not (pos[j, f] < ok_pos and cosang[j, f] > ok_cos):
                        good = False
                        break
                if good and not c_new < (1.0 - settle_gain) * cost[u]:
                    settle[u] += 1
                else:
                    settle[u] = 0
                if c_new < cost[u]:
                    # Accepted: the normal equations at the new point (a rejected trial needs none).
                    _normal_equations(Rn, w_n, kd, Rj, pj, P, Pw, Nw, r, Hs[u], gs[u], Jl, Jv, Jw, gidx)
                    R[j, :, :] = Rn
                    t[j, :] = tn
                    x[j, :] = xn
                    cost[u] = c_new
                    pos[j, :] = pos_t
                    cosang[j, :] = cos_t
                    damp[u] = max(damp[u] * damp_down, 1e-7)
                else:
                    damp[u] = min(damp[u] * damp_up, 1e7)
            if active == 0:
                break


@nb.njit(cache=True, nogil=True)
def _max_eigvec4(N, q):  # type: ignore[no-untyped-def]
    """Unit eigenvector of the largest eigenvalue of a symmetric (4, 4) N (cyclic Jacobi), into q (4,)."""
    A = N.copy()
    V = np.eye(4)
    for _ in range(30):
        off = 0.0
        for i in range(4):
            for j in range(i + 1, 4):
                off += A[i, j] * A[i, j]
        if off < 1e-30 * (1.0 + A[0, 0] ** 2 + A[1, 1] ** 2 + A[2, 2] ** 2 + A[3, 3] ** 2):
            break
        for p in range(4):
            for r in range(p + 1, 4):
                if abs(A[p, r]) < 1e-300:
                    continue
                theta = (A[r, r] - A[p, p]) / (2.0 * A[p, r])
                tt = (1.0 if theta >= 0 else -1.0) / (abs(theta) + np.sqrt(theta * theta + 1.0))
                cs = 1.0 / np.sqrt(tt * tt + 1.0)
                sn = tt * cs
                for e in range(4):  # A <- A G (columns p, r)
                    ap, ar = A[e, p], A[e, r]
                    A[e, p], A[e, r] = cs * ap - sn * ar, sn * ap + cs * ar
                for e in range(4):  # A <- G^T A (rows p, r)
                    ap, ar = A[p, e], A[r, e]
                    A[p, e], A[r, e] = cs * ap - sn * ar, sn * ap + cs * ar
                for e in range(4):
                    vp, vr = V[e, p], V[e, r]
                    V[e, p], V[e, r] = cs * vp - sn * vr, sn * vp + cs * vr
    best = 0
    for i in range(1, 4):
        if A[i, i] > A[best, best]:
            best = i
    for e in range(4):
        q[e] = V[e, best]


@nb.njit(cache=True, nogil=True)
def _horn_matrix(S, N):  # type: ignore[no-untyped-def]
    """Horn's (4, 4) symmetric matrix N of the correlation S = src^T dst (3, 3)."""
    N[0, 0] = S[0, 0] + S[1, 1] + S[2, 2]
    N[1, 1] = S[0, 0] - S[1, 1] - S[2, 2]
    N[2, 2] = -S[0, 0] + S[1, 1] - S[2, 2]
    N[3, 3] = -S[0, 0] - S[1, 1] + S[2, 2]
    N[0, 1] = N[1, 0] = S[1, 2] - S[2, 1]
    N[0, 2] = N[2, 0] = S[2, 0] - S[0, 2]
    N[0, 3] = N[3, 0] = S[0, 1] - S[1, 0]
    N[1, 2] = N[2, 1] = S[0, 1] + S[1, 0]
    N[1, 3] = N[3, 1] = S[2, 0] + S[0, 2]
    N[2, 3] = N[3, 2] = S[1, 2] + S[2, 1]


@nb.njit(cache=True, nogil=True)
def kabsch_centred(src, dst):  # type: ignore[no-untyped-def]
    """Rotations (B, 3, 3) minimising sum |R src_i - dst_i|^2 over vector sets src, dst (B, n, 3) as given
    (centre them first for point sets). Horn's quaternion method: the best proper rotation, the same as
    Kabsch's SVD with its determinant correction, without a LAPACK call per set."""
    B, n = src.shape[0], src.shape[1]
    out = np.empty((B, 3, 3))
    S = np.empty((3, 3))
    N = np.empty((4, 4))
    q = np.empty(4)
    for b in range(B):
        for i in range(3):
            for j in range(3):
                acc = 0.0
                for e in range(n):
                    acc += src[b, e, i] * dst[b, e, j]
                S[i, j] = acc
        _horn_matrix(S, N)
        _max_eigvec4(N, q)
        w, x, y, z = q[0], q[1], q[2], q[3]
        out[b, 0, 0] = w * w + x * x - y * y - z * z
        out[b, 0, 1] = 2 * (x * y - w * z)
        out[b, 0, 2] = 2 * (x * z + w * y)
        out[b, 1, 0] = 2 * (x * y + w * z)
        out[b, 1, 1] = w * w - x * x + y * y - z * z
        out[b, 1, 2] = 2 * (y * z - w * x)
        out[b, 2, 0] = 2 * (x * z - w * y)
        out[b, 2, 1] = 2 * (y * z + w * x)
        out[b, 2, 2] = w * w - x * x - y * y + z * z
    return out
