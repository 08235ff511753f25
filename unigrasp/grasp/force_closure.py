"""Force closure and grasp quality for point contacts with friction, batched over candidates.

Conventions: points in metres; surface normals are OUTWARD unit vectors; a finger pushes along ``-n``.
Candidates are batched: ``p, n : (B, k, 3)``, ``k`` = 2..5 contacts.

* ``k == 2``: the antipodal test in closed form (the segment between the contacts lies strictly inside
  both friction cones, circular cones of half-angle ``atan(mu)``). Two point contacts never give a full
  6-D force closure (no torque about the contact line), so the quality is an angular margin.
* ``k >= 3``: the origin strictly inside the convex hull of the contact wrenches (16-sided pyramids,
  torques scaled by ``1 / radius``); quality ``Q`` = distance from the origin to the hull boundary
  (Ferrari-Canny epsilon on the polytope); force closure iff ``Q > FC_QUALITY_MIN``.

How ``Q`` is computed: in the polar polytope ``K° = {y : W y <= 1}``
the hull facets are the vertices, and ``Q = 1 / max ||y||``. One linear program over ``K°`` (maximise
``s . y`` with ``s = -sum(w)``), solved by a simplex walk (compiled, candidate by candidate:
:mod:`unigrasp.grasp.fc_kernel`; :func:`hull_quality_reference` is the same walk batched in numpy), decides
interior membership *exactly*:
a basis with multipliers ``mu > -1`` is a strictly positive linear dependence ``sum(w) + sum(mu w_B) = 0``
on a spanning set (origin strictly inside), an unbounded edge is a direction ``d != 0`` with
``W d <= 0`` (origin not inside). ``Q`` is then ``1 / ||y||`` at the local maximum of ``||y||`` reached by
pivoting from that vertex and from the pure torques about the axes through pairs of contacts along which
the hull is thinnest: an upper bound of the exact ``Q`` that equals it unless every start stops at a
non-global local maximum. Measured against qhull (benchmarks/force_closure.py, docs/RESULTS.md): exact on
about 95 % of the inside triplets and never more than a few per cent above it; a bit less often exact for
4 and 5 contacts. ``exact=True`` computes qhull's value instead. The decision is exact in every case, so
``ok`` can differ from the exact ``Q > FC_QUALITY_MIN`` only where the true Q is in (0, 1e-4] and a search
misses it; for k = 4, 5 the tie-breaking of the searches follows row order, so Q (not the decision) may
differ by a few per cent under a permutation of the contacts in the rare cases that a search misses.
"""

from __future__ import annotations

import numpy as np

from unigrasp.constants import CONE_EDGES, FC_QUALITY_MIN, MU_MULTI_FINGERS, MU_TWO_FINGERS
from unigrasp.grasp import fc_kernel

__all__ = ["antipodal", "antipodal_quality", "contact_wrenches", "force_closure", "hull_quality",
           "hull_quality_reference", "mu_for", "qhull_quality", "wrench_quality"]

MAX_CONTACTS = 5


def mu_for(k: int) -> float:
    """Friction coefficient of the paper for ``k`` contacts: 0.5 for two, 0.65 for three or more."""
    if k < 2:
        raise ValueError(f"a grasp needs at least 2 contacts, got {k}")
    return MU_TWO_FINGERS if k == 2 else MU_MULTI_FINGERS


def _check(p: np.ndarray, n: np.ndarray, kmin: int = 2, kmax: int = MAX_CONTACTS) -> tuple[np.ndarray, np.ndarray]:
    p = np.asarray(p, dtype=np.float64)
    n = np.asarray(n, dtype=np.float64)
    if p.ndim != 3 or p.shape[-1] != 3:
        raise ValueError(f"contact points must have shape (B, k, 3), got {p.shape}")
    if n.shape != p.shape:
        raise ValueError(f"normals must have the shape of the points {p.shape}, got {n.shape}")
    if not kmin <= p.shape[1] <= kmax:
        raise ValueError(f"expected {kmin}..{kmax} contacts per candidate, got {p.shape[1]}")
    if not (np.isfinite(p).all() and np.isfinite(n).all()):
        raise ValueError("contact points and normals must be finite")
    norm = np.linalg.norm(n, axis=-1)
    if p.shape[0] and not np.allclose(norm, 1.0, atol=1e-3):
        raise ValueError(f"normals must be unit vectors (norms range {norm.min():.3g}..{norm.max():.3g})")
    return p, n / norm[..., None] if p.shape[0] else n


def _check_mu(mu: float) -> float:
    if not (np.isfinite(mu) and mu > 0):
        raise ValueError(f"friction coefficient must be positive, got {mu}")
    return float(mu)


def _antipodal_angles(p: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Angles (B, 2) between each contact's push direction ``-n_i`` and the segment to the other contact."""
    d = p[:, 1] - p[:, 0]
    dist = np.linalg.norm(d, axis=-1, keepdims=True)
    u = d / np.where(dist > 0, dist, 1.0)
    c1 = -np.einsum("bi,bi->b", n[:, 0], u)  # -n1 . (p2 - p1)/|.|
    c2 = np.einsum("bi,bi->b", n[:, 1], u)  # -n2 . (p1 - p2)/|.|
    ang = np.arccos(np.clip(np.stack([c1, c2], axis=1), -1.0, 1.0))
    ang[dist[:, 0] <= 0] = np.pi  # coincident contacts: no segment, no grasp
    return ang


def antipodal(p: np.ndarray, n: np.ndarray, mu: float = MU_TWO_FINGERS) -> np.ndarray:
    """Antipodal test for two contacts.

    p, n : (B, 2, 3) float. Returns ok : (B,) bool, true where the segment between the contacts lies
    strictly inside both friction cones: angle((p2 - p1), -n1) < atan(mu) and angle((p1 - p2), -n2) < atan(mu).
    """
    p, n = _check(p, n, 2, 2)
    mu = _check_mu(mu)
    d = p[:, 1] - p[:, 0]
    # cos(angle) > cos(atan(mu)) = 1 / sqrt(1 + mu^2), without arccos: a.d > |d| / sqrt(1 + mu^2)
    lim = np.linalg.norm(d, axis=-1) / np.sqrt(1.0 + mu * mu)
    a1 = -np.einsum("bi,bi->b", n[:, 0], d)
    a2 = np.einsum("bi,bi->b", n[:, 1], d)
    return (a1 > lim) & (a2 > lim) & (lim > 0)


def antipodal_quality(p: np.ndarray, n: np.ndarray, mu: float = MU_TWO_FINGERS) -> np.ndarray:
    """Angular margin of a two-contact grasp, q : (B,) float in [0, 1].

    ``q = 1 - max_i angle_i / atan(mu)`` clipped at 0, where ``angle_i`` is the angle between contact i's
    push direction ``-n_i`` and the segment to the other contact: 1 for a perfectly antipodal pair (both
    pushes along the segment), 0 at or beyond the cone boundary. ``q > 0`` iff :func:`antipodal`.
    """
    p, n = _check(p, n, 2, 2)
    mu = _check_mu(mu)
    return np.clip(1.0 - _antipodal_angles(p, n).max(axis=1) / np.arctan(mu), 0.0, 1.0)


def _tangent_frames(p: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tangent bases (a, b) : (B, k, 3) each, b = n x a, defined by the grasp itself.

    ``a`` is the tangent part of the normal of the contacts' best-fit plane (else of the other principal
    axes, else of a world axis), so the pyramids, and ``Q``, are invariant to rigid motions and to the
    order of the contacts. Its sign is irrelevant: a 16-gon is symmetric under a rotation by pi.
    """
    q = p - p.mean(axis=1, keepdims=True)
    _, vecs = np.linalg.eigh(np.einsum("bki,bkj->bij", q, q))  # columns by increasing variance
    refs = [vecs[:, :, 0], vecs[:, :, 2], vecs[:, :, 1]]
    B, k = p.shape[:2]
    a = np.zeros_like(n)
    best = np.zeros((B, k))
    for r in refs:  # first reference with a usable tangent part wins (3 references: not a candidate loop)
        t = r[:, None, :] - np.einsum("bki,bi->bk", n, r)[..., None] * n
        tn = np.linalg.norm(t, axis=-1)
        take = (best < 0.3) & (tn > best)
        a[take] = t[take] / tn[take, None]
        best[take] = tn[take]
    bad = best < 1e-6  # all references along n (cannot happen for rank-3 covariance; kept for safety)
    if bad.any():
        e = np.eye(3)[np.argmin(np.abs(n[bad]), axis=-1)]
        t = e - np.einsum("mi,mi->m", n[bad], e)[:, None] * n[bad]
        a[bad] = t / np.linalg.norm(t, axis=-1, keepdims=True)
    return a, np.cross(n, a)


def contact_wrenches(p: np.ndarray, n: np.ndarray, mu: float, centroid: np.ndarray, radius: float | np.ndarray,
                     edges: int = CONE_EDGES) -> np.ndarray:
    """Primitive contact wrenches of friction pyramids, w : (B, k * edges, 6) float.

    p, n : (B, k, 3); centroid : (3,) or (B, 3); radius : scalar or (B,) (torque scale, metres).
    Edge forces are unit vectors ``f = (-n + mu (cos t a + sin t b)) / sqrt(1 + mu^2)``, t = 2 pi j / edges;
    wrench = (f, (p - centroid) x f / radius). Row ``i * edges + j`` is edge j of contact i.
    """
    p, n = _check(p, n)
    mu = _check_mu(mu)
    if edges < 3:
        raise ValueError(f"a friction pyramid needs at least 3 edges, got {edges}")
    B, k = p.shape[:2]
    if np.shape(centroid) not in ((3,), (B, 3)):
        raise ValueError(f"centroid must have shape (3,) or ({B}, 3), got {np.shape(centroid)}")
    c = np.broadcast_to(np.asarray(centroid, dtype=np.float64), (B, 3))
    rad = np.broadcast_to(np.asarray(radius, dtype=np.float64), (B,))
    if not (np.isfinite(rad).all() and (rad > 0).all()):
        raise ValueError("radius must be positive and finite")
    a, b = _tangent_frames(p, n)
    t = 2.0 * np.pi * np.arange(edges) / edges
    f = -n[:, :, None, :] + mu * (np.cos(t)[:, None] * a[:, :, None, :] + np.sin(t)[:, None] * b[:, :, None, :])
    f /= np.sqrt(1.0 + mu * mu)
    r = (p - c[:, None, :]) / rad[:, None, None]
    tau = np.cross(np.broadcast_to(r[:, :, None, :], f.shape), f)
    return np.concatenate([f, tau], axis=-1).reshape(B, k * edges, 6)


# --- batched simplex walk on the polar polytope K° = {y : W y <= 1} -------------------------------------------
_TOL_DIR = fc_kernel.TOL_DIR  # a row blocks a move along d when w . d > _TOL_DIR |d|
_CERT = fc_kernel.CERT  # certificate: every coefficient of the positive dependence >= _CERT
_MAX_PIVOTS = fc_kernel.MAX_PIVOTS
_CHUNK = 2048


def _matvec(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    return (A @ x[..., None])[..., 0]


def _ratio_test(W: np.ndarray, slack: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, ...]:
    """Longest feasible step along d. Returns wd (N, n), entering row j (N,), step s (N,), unbounded (N,).

    Basis rows carry slack = inf, so they never block (round-off cannot make one re-enter the basis).
    """
    wd = _matvec(W, d)
    tol = _TOL_DIR * np.sqrt(np.einsum("ni,ni->n", d, d))[:, None]
    with np.errstate(divide="ignore"):
        ratio = (np.maximum(slack, 0.0) + 1e-300) / np.where(wd > tol, wd, 0.0)  # inf where not blocking
    j = np.argmin(ratio, axis=1)
    s = ratio[np.arange(len(j)), j]
    unb = ~np.isfinite(s)
    s[unb] = 0.0
    return wd, j, s, unb


def _phase_a(W: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, ...]:
    """From y = 0, walk along the projected direction c, adding one tight row per step, to a vertex of K°.

    W : (N, n, 6), c : (N, 6). Returns y (N, 6), S (N, 6) basis rows and unbounded (N,) bool (a ray of K°
    was found: the origin is not strictly inside the hull).
    """
    N, n, _ = W.shape
    ar = np.arange(N)
    y, slack = np.zeros((N, 6)), np.ones((N, n))
    S, unb = np.zeros((N, 6), np.int64), np.zeros(N, bool)
    Qb = np.zeros((N, 6, 6))  # orthonormal basis of the tight rows, one column per step
    for m in range(6):
        Qm = Qb[:, :, :m]
        d = c - _matvec(Qm, np.einsum("nim,ni->nm", Qm, c))
        flat = np.linalg.norm(d, axis=-1) <= 1e-9 * np.linalg.norm(c, axis=-1)
        if flat.any():  # c lies in the span of the tight rows: any direction orthogonal to them does
            e = np.eye(6)[np.argmin(np.abs(Qm[flat]).sum(axis=2), axis=1)]
            d[flat] = e - _matvec(Qm[flat], np.einsum("nim,ni->nm", Qm[flat], e))
        wd, j, s, u = _ratio_test(W, slack, d)
        unb |= u
        y += s[:, None] * d
        slack -= s[:, None] * wd
        slack[ar, j], S[:, m] = np.inf, j
        q = W[ar, j]
        for _ in range(2):  # Gram-Schmidt, twice for accuracy
            q = q - _matvec(Qm, np.einsum("nim,ni->nm", Qm, q))
        Qb[:, :, m] = q / np.maximum(np.linalg.norm(q, axis=-1, keepdims=True), 1e-300)
    return y, S, unb


def _pivot(W: np.ndarray, y: np.ndarray, S: np.ndarray, c: np.ndarray | None) -> tuple[np.ndarray, np.ndarray,
                                                                                        np.ndarray]:
    """Simplex pivots between vertices of K°, starting at vertex y with basis rows S.

    W : (N, n, 6), y : (N, 6), S : (N, 6), c : (N, 6) or None. With c, maximise c . y and stop at the first
    basis whose multipliers certify the origin inside (all > -1); with c None, ascend ||y|| to a local max.
    Returns status (N,) int (0 local optimum, 1 certified inside, 2 unbounded, 3 pivot limit), y and S.
    """
    N = len(W)
    status, y_out, S_out = np.full(N, 3), y.copy(), S.copy()
    live, alive = np.arange(N), np.ones(N, bool)
    slack = 1.0 - _matvec(W, y)
    np.put_along_axis(slack, S, np.inf, axis=1)
    y, S = y.copy(), S.copy()
    Binv, bad = _basis_inverse(np.take_along_axis(W, S[:, :, None], axis=1))
    for it in range(_MAX_PIVOTS):
        if it and it % fc_kernel.REFRESH == 0:  # refresh the product-form inverse against drift
            Binv, bad = _basis_inverse(np.take_along_axis(W, S[:, :, None], axis=1))
        if bad.any():  # a degenerate basis: left undecided (status 3: the exact LP decides in phase 1)
            stuck = bad & alive
            y_out[live[stuck]], S_out[live[stuck]] = y[stuck], S[stuck]
            alive &= ~bad
            bad = np.zeros(len(W), dtype=bool)
            if not alive.any():
                break
        mu = np.einsum("nij,ni->nj", Binv, y if c is None else c)  # the objective's gradient = B^T mu
        lo = mu.min(axis=1)
        if c is None:
            stop = np.where(lo >= -1e-10 * np.abs(mu).max(axis=1), 0, -1)
        else:
            stop = np.where(lo > -1.0 + _CERT, 1, -1)
        k = np.argmin(mu, axis=1) if it < _MAX_PIVOTS // 2 else np.argmax(mu < 0, axis=1)  # Dantzig, then Bland-like
        ar = np.arange(len(k))
        d = -Binv[ar, :, k]
        wd, j, s, unb = _ratio_test(W, slack, d)
        stop = np.where((stop < 0) & unb, 2, stop)
        done = (stop >= 0) & alive
        status[live[done]], y_out[live[done]], S_out[live[done]] = stop[done], y[done], S[done]
        alive &= ~done
        if not alive.any():
            break
        s *= alive  # finished rows stand still (their results are stored) until the next compaction
        y += s[:, None] * d
        slack -= s[:, None] * wd
        old = S[ar, k]
        v = W[ar, j] - W[ar, old]
        wdj = np.where(alive, wd[ar, j], 1.0)
        Binv -= d[:, :, None] * (np.einsum("ni,nij->nj", v, Binv) * (alive / wdj)[:, None])[:, None, :]
        slack[ar, old] = np.where(alive, s, np.inf)  # the leaving row is s below its bound after the step
        slack[ar, j] = np.where(alive, np.inf, slack[ar, j])
        S[ar, k] = np.where(alive, j, old)
        if alive.mean() < 0.75:  # compact the working set
            W, y, S, slack, Binv, live = W[alive], y[alive], S[alive], slack[alive], Binv[alive], live[alive]
            c = None if c is None else c[alive]
            alive = np.ones(len(W), bool)
    rem = alive & (status[live] == 3)
    y_out[live[rem]], S_out[live[rem]] = y[rem], S[rem]
    return status, y_out, S_out


def _basis_inverse(B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverses of a stack of (6, 6) bases, and which are singular (numerically): those get the
    pseudo-inverse, so the batch goes on, and are flagged for the caller to set aside. np.linalg.inv
    raises for the whole stack when one basis is singular (contacts whose wrenches are dependent)."""
    try:
        return np.linalg.inv(B), np.zeros(len(B), dtype=bool)
    except np.linalg.LinAlgError:
        sv = np.linalg.svd(B, compute_uv=False)
        bad = sv[:, -1] <= fc_kernel.SINGULAR * np.maximum(sv[:, 0], 1e-300)
        return np.linalg.pinv(B), bad


def _inside_lp(w: np.ndarray) -> bool:
    """Exact fallback for the rare undecided candidate: max t s.t. w^T lam = 0, sum lam = 1, lam >= t (scipy)."""
    from scipy.optimize import linprog

    n = len(w)
    A_eq = np.vstack([np.hstack([w.T, np.zeros((6, 1))]), np.hstack([np.ones((1, n)), np.zeros((1, 1))])])
    A_ub = np.hstack([-np.eye(n), np.ones((n, 1))])
    cost = np.zeros(n + 1)
    cost[-1] = -1.0
    res = linprog(cost, A_ub=A_ub, b_ub=np.zeros(n), A_eq=A_eq, b_eq=np.r_[np.zeros(6), 1.0],
                  bounds=[(0, None)] * n + [(None, None)], method="highs")
    return bool(res.status == 0 and -res.fun > _CERT / n and np.linalg.matrix_rank(w, tol=1e-9) == 6)


def _axis_directions(p: np.ndarray, centroid: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """Pure torques about the axis through each pair of contacts, both signs: D : (B, k (k - 1), 6).

    Two point contacts cannot resist a torque about their common axis (that hyperplane of wrench space
    holds both contacts' wrenches and the origin), so the thinnest directions of the hull are near these.
    """
    r = (p - np.reshape(centroid, (-1, 1, 3))) / np.reshape(radius, (-1, 1, 1))
    i, j = np.triu_indices(p.shape[1], 1)
    ell = r[:, i] - r[:, j]
    nu = np.concatenate([-np.cross(ell, r[:, i]), ell], axis=-1)
    nu /= np.maximum(np.linalg.norm(nu, axis=-1, keepdims=True), 1e-300)
    return np.concatenate([nu, -nu], axis=1)


def _quality_chunk(W: np.ndarray, D: np.ndarray, keep: int) -> np.ndarray:
    """Q : (N,) for wrenches W : (N, n, 6) and start directions D : (N, m, 6)."""
    N = len(W)
    s = -W.sum(axis=1)
    y, S, unb = _phase_a(W, s)
    inside = np.zeros(N, bool)
    b = np.flatnonzero(~unb)
    status, y[b], S[b] = _pivot(W[b], y[b], S[b], s[b])
    inside[b] = status == 1
    for i in b[status == 3]:
        inside[i] = _inside_lp(W[i])
    idx = np.flatnonzero(inside)
    ys, Ss, owners = [y[idx]], [S[idx]], [idx]
    if keep and len(idx):  # the `keep` start directions along which the hull is thinnest
        h = np.einsum("nij,nmj->nmi", W[idx], D[idx]).max(axis=2)
        top = np.argsort(h, axis=1)[:, :keep]
        for t in range(top.shape[1]):
            y2, S2, u2 = _phase_a(W[idx], D[idx, top[:, t]])
            ys.append(y2[~u2])
            Ss.append(S2[~u2])
            owners.append(idx[~u2])
    own = np.concatenate(owners)
    _, yl, _ = _pivot(W[own], np.concatenate(ys), np.concatenate(Ss), None)
    inv_r = np.zeros(N)
    np.maximum.at(inv_r, own, np.linalg.norm(yl, axis=-1))
    Q = np.zeros(N)
    Q[idx] = 1.0 / inv_r[idx]
    return Q


def _check_hull(W: np.ndarray, D: np.ndarray) -> None:
    if W.ndim != 3 or W.shape[-1] != 6 or D.ndim != 3 or D.shape[0] != W.shape[0] or D.shape[-1] != 6:
        raise ValueError(f"wrenches must be (B, n, 6) and directions (B, m, 6), got {W.shape} and {D.shape}")


def hull_quality(W: np.ndarray, D: np.ndarray, keep: int) -> np.ndarray:
    """Q : (B,) from contact wrenches W : (B, n, 6) and start directions D : (B, m, 6); 0 where not inside.

    Local searches start from ``-sum(w)`` and from the ``keep`` directions of D with the smallest support.
    The walk is the compiled one (:mod:`unigrasp.grasp.fc_kernel`), candidate by candidate; the rare
    candidate it leaves undecided goes to the exact LP. :func:`hull_quality_reference` is the same
    algorithm in numpy, batched.
    """
    _check_hull(W, D)
    W = np.ascontiguousarray(W, dtype=np.float64)
    D = np.ascontiguousarray(D, dtype=np.float64)
    B = len(W)
    status = np.zeros(B, dtype=np.int64)
    Y, S = np.zeros((B, 6)), np.zeros((B, 6), dtype=np.int64)
    fc_kernel.decide(W, status, Y, S)
    inside = status == 1
    for i in np.flatnonzero(status == 3):
        inside[i] = _inside_lp(W[i])
    Q = np.zeros(B)
    fc_kernel.quality(W, D, int(keep), np.flatnonzero(inside), Y, S, Q)
    return Q


def hull_quality_reference(W: np.ndarray, D: np.ndarray, keep: int) -> np.ndarray:
    """:func:`hull_quality` in numpy, the whole batch a step at a time (each step a few dozen array calls:
    about 6 ms for 8 candidates, 25 ms for 256). The reference the compiled walk is tested against.
    Chunks of candidates bound the memory."""
    _check_hull(W, D)
    out = [_quality_chunk(W[i:i + _CHUNK], D[i:i + _CHUNK], keep) for i in range(0, len(W), _CHUNK)]
    return np.concatenate(out) if out else np.zeros(0)


def qhull_quality(W: np.ndarray) -> np.ndarray:
    """Exact reference, one scipy ConvexHull per candidate (slow: ~2.5 ms each): Q : (B,) from W : (B, n, 6).

    ``Q = -max(offsets)`` of qhull's facet equations where every offset is below -1e-9, else 0.
    """
    from scipy.spatial import ConvexHull, QhullError

    Q = np.zeros(len(W))
    for i, w in enumerate(W):  # reference path, not the hot path
        try:
            off = ConvexHull(w).equations[:, -1]
        except QhullError:  # flat hull: the origin cannot be interior
            continue
        Q[i] = -off.max() if off.max() < -1e-9 else 0.0
    return Q


def wrench_quality(p: np.ndarray, n: np.ndarray, mu: float = MU_MULTI_FINGERS, centroid: np.ndarray | None = None,
                   radius: float | np.ndarray | None = None, starts: int | None = None,
                   exact: bool = False) -> np.ndarray:
    """Distance from the origin to the boundary of the hull of the contact wrenches, Q : (B,) float.

    p, n : (B, k, 3), k = 2..5; centroid : (3,) or (B, 3) (default: the mean of the contacts);
    radius : scalar or (B,) (default: the largest contact distance from the centroid).
    ``Q > 0`` only where the origin is strictly inside the hull (decided exactly); ``Q = 0`` elsewhere.
    ``Q`` is the best of 1 + ``starts`` local searches (default 2 for k = 3, else 4), an upper bound of the
    exact value (module docstring);
    ``exact=True`` uses :func:`qhull_quality` instead (exact, about 100 times slower).
    """
    p, n = _check(p, n)
    B = p.shape[0]
    c = p.mean(axis=1) if centroid is None else np.asarray(centroid, dtype=np.float64)
    if c.shape not in ((3,), (B, 3)):
        raise ValueError(f"centroid must have shape (3,) or ({B}, 3), got {c.shape}")
    if radius is None:
        radius = np.maximum(np.linalg.norm(p - np.reshape(c, (-1, 1, 3)), axis=-1).max(axis=1, initial=0.0), 1e-6)
    if B == 0:
        return np.zeros(0)
    W = contact_wrenches(p, n, mu, c, radius)
    if exact:
        return qhull_quality(W)
    rad = np.broadcast_to(np.asarray(radius, dtype=np.float64), (B,))
    D = _axis_directions(p, np.broadcast_to(c, (B, 3)), rad)
    keep = (2 if p.shape[1] == 3 else 4) if starts is None else starts
    return hull_quality(W, D, min(keep, D.shape[1]))


def force_closure(p: np.ndarray, n: np.ndarray, mu: float | None = None, centroid: np.ndarray | None = None,
                  radius: float | np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Force closure of batched candidates, dispatching on the number of contacts k.

    p, n : (B, k, 3). Returns ok : (B,) bool and quality : (B,) float.
    k == 2: :func:`antipodal` and :func:`antipodal_quality` (mu defaults to 0.5);
    k >= 3: ``Q = wrench_quality(...)`` and ``ok = Q > FC_QUALITY_MIN`` (mu defaults to 0.65).
    """
    p, n = _check(p, n)
    k = p.shape[1]
    mu = mu_for(k) if mu is None else mu
    if k == 2:
        return antipodal(p, n, mu), antipodal_quality(p, n, mu)
    q = wrench_quality(p, n, mu, centroid, radius)
    return q > FC_QUALITY_MIN, q


def lp_inside(w: np.ndarray) -> bool:
    """Reference decision by linear programming (scipy), one candidate: is the origin strictly inside the
    convex hull of the wrenches w : (m, 6)? True iff w spans R^6 and no u != 0 has w u <= 0; with
    s = -sum(w), any such u has s . u > 0, so: max s . u subject to w u <= 0, s . u <= 1 is 1 iff one
    exists. Slow; the tests and the benchmark check the batched decision against it."""
    from scipy.optimize import linprog

    if np.linalg.matrix_rank(w, tol=1e-9) < 6:
        return False
    s = -w.sum(axis=0)
    res = linprog(-s, A_ub=np.vstack([w, s]), b_ub=np.r_[np.zeros(len(w)), 1.0], bounds=[(None, None)] * 6,
                  method="highs")
    return bool(res.status == 0 and -res.fun < 0.5)
