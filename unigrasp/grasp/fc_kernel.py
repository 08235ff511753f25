"""The compiled simplex walk behind :func:`unigrasp.grasp.force_closure.hull_quality` (numba).

It runs, candidate by candidate, the algorithm of the numpy reference
(:func:`unigrasp.grasp.force_closure.hull_quality_reference`): phase A from ``y = 0`` along ``-sum(w)``
to a vertex of the polar polytope ``K° = {y : W y <= 1}``, simplex pivots that stop at the first basis
certifying the origin inside the hull, then ascents of ``||y||`` from that vertex and from the ``keep``
pure-torque directions along which the hull is thinnest. The same tolerances, pivot rules (Dantzig, then
the first negative multiplier after half the pivot limit), inverse refreshes and stopping rules; only the
order of floating-point sums differs, so both give the same decisions and the same Q to rounding
(tests/grasp/test_force_closure.py).

Why compiled: the reference walks the whole batch in numpy, each pivot a few dozen array calls of a few
microseconds whatever the batch, so 8 candidates cost 6 ms and 256 about 25 ms; here one candidate's
walk is tens of microseconds. The kernel releases the GIL (``nogil``).

Candidates the walk leaves undecided (a numerically singular basis or the pivot limit; rare) come back
with status 3: the caller decides them with the exact LP and asks for their quality in a second call.
"""

from __future__ import annotations

import numba as nb
import numpy as np

# The reference's constants (unigrasp.grasp.force_closure imports them from here).
TOL_DIR = 1e-10  # a row blocks a move along d when w . d > TOL_DIR |d|
CERT = 1e-9  # certificate: every coefficient of the positive dependence >= CERT
MAX_PIVOTS = 200
REFRESH = 12  # pivots between recomputations of the basis inverse
SINGULAR = 1e-12  # a basis is singular when its smallest singular value is below this times its largest

_INF = np.inf


@nb.njit(cache=True, nogil=True)
def _ratio(W, slack, d, wd):  # type: ignore[no-untyped-def]
    """Longest feasible step along d: fills wd = W d; returns (entering row, step, unbounded)."""
    n = W.shape[0]
    dd = 0.0
    for a in range(6):
        dd += d[a] * d[a]
    tol = TOL_DIR * np.sqrt(dd)
    best, j = _INF, 0
    for i in range(n):
        v = 0.0
        for a in range(6):
            v += W[i, a] * d[a]
        wd[i] = v
        if v > tol:
            r = (max(slack[i], 0.0) + 1e-300) / v
            if r < best:
                best, j = r, i
    if best == _INF:
        return j, 0.0, True
    return j, best, False


@nb.njit(cache=True, nogil=True)
def _inverse(W, S, Binv):  # type: ignore[no-untyped-def]
    """Binv = inverse of the basis rows W[S] (6, 6), by Gauss-Jordan elimination with partial pivoting.
    Returns True where the basis is singular: as in the reference, an exactly zero pivot (where LAPACK's
    inverse raises) sends the basis to the SVD, which flags it when its smallest singular value is below
    SINGULAR times its largest (Binv then the pseudo-inverse)."""
    A = np.empty((6, 6))
    for r in range(6):
        for a in range(6):
            A[r, a] = W[S[r], a]
            Binv[r, a] = 1.0 if r == a else 0.0
    for col in range(6):
        p, big = col, abs(A[col, col])
        for r in range(col + 1, 6):
            if abs(A[r, col]) > big:
                p, big = r, abs(A[r, col])
        if big == 0.0:
            B = np.empty((6, 6))
            for r in range(6):
                for a in range(6):
                    B[r, a] = W[S[r], a]
            sv = np.linalg.svd(B)[1]
            Binv[:, :] = np.linalg.pinv(B)
            return sv[-1] <= SINGULAR * max(sv[0], 1e-300)
        if p != col:
            for a in range(6):
                A[col, a], A[p, a] = A[p, a], A[col, a]
                Binv[col, a], Binv[p, a] = Binv[p, a], Binv[col, a]
        inv = 1.0 / A[col, col]
        for a in range(6):
            A[col, a] *= inv
            Binv[col, a] *= inv
        for r in range(6):
            if r != col:
                f = A[r, col]
                if f != 0.0:
                    for a in range(6):
                        A[r, a] -= f * A[col, a]
                        Binv[r, a] -= f * Binv[col, a]
    return False


@nb.njit(cache=True, nogil=True)
def _project_out(Qb, m, v, out, dots):  # type: ignore[no-untyped-def]
    """out = v - Q Q^T v for the first m columns Q of Qb (every dot taken with v itself, as the reference's
    block form); ``out`` may be ``v``."""
    for col in range(m):
        t = 0.0
        for a in range(6):
            t += Qb[a, col] * v[a]
        dots[col] = t
    for a in range(6):
        acc = v[a]
        for col in range(m):
            acc -= Qb[a, col] * dots[col]
        out[a] = acc


@nb.njit(cache=True, nogil=True)
def _phase_a(W, c, y, S, slack, wd):  # type: ignore[no-untyped-def]
    """From y = 0 along the projection of c on the complement of the tight rows, one tight row per step,
    to a vertex: fills y (6,) and S (6,); slack (n,) is left with inf on the basis rows. Returns unbounded."""
    n = W.shape[0]
    Qb = np.zeros((6, 6))  # orthonormal basis of the tight rows, one column per step
    d = np.empty(6)
    q = np.empty(6)
    dots = np.empty(6)
    cn = 0.0
    for a in range(6):
        y[a] = 0.0
        cn += c[a] * c[a]
    cn = np.sqrt(cn)
    for i in range(n):
        slack[i] = 1.0
    unb = False
    for m in range(6):
        _project_out(Qb, m, c, d, dots)
        dn = 0.0
        for a in range(6):
            dn += d[a] * d[a]
        if np.sqrt(dn) <= 1e-9 * cn:  # c in the span of the tight rows: a direction orthogonal to them
            e, least = 0, _INF
            for a in range(6):
                s_abs = 0.0
                for col in range(m):
                    s_abs += abs(Qb[a, col])
                if s_abs < least:
                    e, least = a, s_abs
            for a in range(6):
                d[a] = 1.0 if a == e else 0.0
            _project_out(Qb, m, d, d, dots)
        j, s, u = _ratio(W, slack, d, wd)
        unb |= u
        for a in range(6):
            y[a] += s * d[a]
        for i in range(n):
            slack[i] -= s * wd[i]
        slack[j] = _INF
        S[m] = j
        for a in range(6):
            q[a] = W[j, a]
        for _ in range(2):  # Gram-Schmidt, twice for accuracy
            _project_out(Qb, m, q, q, dots)
        qn = 0.0
        for a in range(6):
            qn += q[a] * q[a]
        qn = max(np.sqrt(qn), 1e-300)
        for a in range(6):
            Qb[a, m] = q[a] / qn
    return unb


@nb.njit(cache=True, nogil=True)
def _pivot(W, y, S, c, ascend, slack, wd):  # type: ignore[no-untyped-def]
    """Simplex pivots from vertex y with basis rows S (both updated in place). ``ascend``: climb ||y|| to a
    local maximum; else maximise c . y and stop at the first basis certifying the origin inside.
    Returns status: 0 local optimum, 1 certified inside, 2 unbounded, 3 undecided (singular basis or the
    pivot limit)."""
    n = W.shape[0]
    for i in range(n):
        acc = 0.0
        for a in range(6):
            acc += W[i, a] * y[a]
        slack[i] = 1.0 - acc
    for r in range(6):
        slack[S[r]] = _INF
    Binv = np.empty((6, 6))
    mu = np.empty(6)
    d = np.empty(6)
    v = np.empty(6)
    g = np.empty(6)
    bad = _inverse(W, S, Binv)
    for it in range(MAX_PIVOTS):
        if it and it % REFRESH == 0:
            bad = _inverse(W, S, Binv)
        if bad:
            return 3
        lo, amax, k, first_neg = _INF, 0.0, 0, -1
        for col in range(6):
            t = 0.0
            for a in range(6):
                t += Binv[a, col] * (y[a] if ascend else c[a])
            mu[col] = t
            amax = max(amax, abs(t))
            if t < lo:
                lo, k = t, col
            if t < 0.0 and first_neg < 0:
                first_neg = col
        # ascent: a local maximum of ||y||; else the certificate (multipliers > -1: origin inside)
        stop = (0 if lo >= -1e-10 * amax else -1) if ascend else (1 if lo > -1.0 + CERT else -1)
        if it >= MAX_PIVOTS // 2:  # Bland-like: the first negative multiplier
            k = max(first_neg, 0)
        for a in range(6):
            d[a] = -Binv[a, k]
        j, s, unb = _ratio(W, slack, d, wd)
        if stop < 0 and unb:
            stop = 2
        if stop >= 0:
            return stop
        for a in range(6):
            y[a] += s * d[a]
        for i in range(n):
            slack[i] -= s * wd[i]
        old = S[k]
        for a in range(6):
            v[a] = W[j, a] - W[old, a]
        for b in range(6):
            t = 0.0
            for a in range(6):
                t += v[a] * Binv[a, b]
            g[b] = t / wd[j]
        for a in range(6):
            for b in range(6):
                Binv[a, b] -= d[a] * g[b]
        slack[old] = s  # the leaving row is s below its bound after the step
        slack[j] = _INF
        S[k] = j
    return 3


# The two entry points are compiled eagerly (explicit signatures), when this module is imported (from numba's
# cache after the first time): the first force closure of a process, inside a request's or a plan's time
# budget, would otherwise pay the compilation (about 20 s on 2 cores) and time out.
@nb.njit("void(float64[:, :, ::1], int64[::1], float64[:, ::1], int64[:, ::1])", cache=True, nogil=True)
def decide(W, status, Y, SS):  # type: ignore[no-untyped-def]
    """W : (N, n, 6) wrenches. Fills status (N,) (1: the origin strictly inside the hull; 0 or 2: not;
    3: undecided, for the exact LP), Y (N, 6) and SS (N, 6): the vertex and basis where the walk stopped."""
    N, n = W.shape[0], W.shape[1]
    slack = np.empty(n)
    wd = np.empty(n)
    c = np.empty(6)
    for b in range(N):
        Wb = W[b]
        for a in range(6):
            t = 0.0
            for i in range(n):
                t -= Wb[i, a]
            c[a] = t
        if _phase_a(Wb, c, Y[b], SS[b], slack, wd):
            status[b] = 2
        else:
            status[b] = _pivot(Wb, Y[b], SS[b], c, False, slack, wd)


@nb.njit("void(float64[:, :, ::1], float64[:, :, ::1], int64, int64[::1], float64[:, ::1], int64[:, ::1], "
         "float64[::1])", cache=True, nogil=True)
def quality(W, D, keep, rows, Y, SS, Q):  # type: ignore[no-untyped-def]
    """Q[rows] = 1 / the largest ||y|| over ascents from each row's vertex (Y, SS: from :func:`decide`) and
    from the ``keep`` directions of D : (N, m, 6) with the smallest support max_i w_i . D."""
    n, m = W.shape[1], D.shape[1]
    slack = np.empty(n)
    wd = np.empty(n)
    y = np.empty(6)
    S = np.empty(6, np.int64)
    h = np.empty(m)
    for r in range(len(rows)):
        b = rows[r]
        Wb = W[b]
        for a in range(6):
            y[a] = Y[b, a]
            S[a] = SS[b, a]
        _pivot(Wb, y, S, y, True, slack, wd)
        best = 0.0
        for a in range(6):
            best += y[a] * y[a]
        if keep:
            for t in range(m):
                hv = -_INF
                for i in range(n):
                    v = 0.0
                    for a in range(6):
                        v += Wb[i, a] * D[b, t, a]
                    hv = max(hv, v)
                h[t] = hv
            top = np.argsort(h, kind="mergesort")[:keep]
            for t in range(len(top)):
                if _phase_a(Wb, D[b, top[t]], y, S, slack, wd):
                    continue
                _pivot(Wb, y, S, y, True, slack, wd)
                nn = 0.0
                for a in range(6):
                    nn += y[a] * y[a]
                best = max(best, nn)
        Q[b] = 1.0 / np.sqrt(best)
