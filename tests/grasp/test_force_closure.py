"""Force closure and quality against independent formulations (scipy LP, qhull) and classic grasps."""

from __future__ import annotations

import numpy as np
import pytest

from unigrasp.constants import FC_QUALITY_MIN, MU_MULTI_FINGERS, MU_TWO_FINGERS
from unigrasp.grasp.force_closure import (
    antipodal,
    antipodal_quality,
    contact_wrenches,
    force_closure,
    lp_inside,
    mu_for,
    qhull_quality,
    wrench_quality,
)

R_OBJ = 0.05


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _random_grasps(rng: np.random.Generator, B: int, k: int, spread: float = 0.6) -> tuple[np.ndarray, np.ndarray]:
    """Contacts on random ellipsoids with noisy outward normals. p, n : (B, k, 3)."""
    v = _unit(rng.normal(size=(B, k, 3)))
    axes = rng.uniform(0.5, 1.5, size=(B, 1, 3))
    p = R_OBJ * v * axes
    n = _unit(v / axes + rng.uniform(0, spread, size=(B, 1, 1)) * rng.normal(size=v.shape))
    return p, n


def _near_antipodal(rng: np.random.Generator, B: int) -> tuple[np.ndarray, np.ndarray]:
    """Two nearly antipodal contacts on a sphere plus a third anywhere."""
    a = _unit(rng.normal(size=(B, 3)))
    b = _unit(-a + 0.15 * rng.normal(size=(B, 3)))
    c = _unit(rng.normal(size=(B, 3)))
    v = np.stack([a, b, c], axis=1)
    return R_OBJ * v, _unit(v + 0.1 * rng.normal(size=v.shape))


def _frame(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    c = p.mean(axis=1)
    return c, np.linalg.norm(p - c[:, None], axis=-1).max(axis=1)


def _near_boundary(rng: np.random.Generator, B: int, k: int) -> tuple[list[np.ndarray], list[bool]]:
    """Cases a relative 1e-2 / 1e-3 either side of the boundary, found by bisecting mu with the reference LP."""
    p, n = _random_grasps(rng, 4 * B, k)
    c, rad = _frame(p)
    W_lo = contact_wrenches(p, n, 0.05, c, rad)
    W_hi = contact_wrenches(p, n, 3.0, c, rad)
    cases: list[np.ndarray] = []
    for i in range(len(p)):  # reference side: one LP per bisection step
        if len(cases) >= 4 * B:  # B base cases, 4 perturbations each
            break
        if lp_inside(W_lo[i]) or not lp_inside(W_hi[i]):
            continue
        lo, hi = 0.05, 3.0
        for _ in range(16):
            mid = 0.5 * (lo + hi)
            inside = lp_inside(contact_wrenches(p[i:i + 1], n[i:i + 1], mid, c[i], rad[i])[0])
            lo, hi = (lo, mid) if inside else (mid, hi)
        for f in (1 - 1e-2, 1 - 1e-3, 1 + 1e-3, 1 + 1e-2):
            cases.append(contact_wrenches(p[i:i + 1], n[i:i + 1], hi * f, c[i], rad[i])[0])
    return cases, [lp_inside(w) for w in cases]


def test_mu_for() -> None:
    assert mu_for(2) == MU_TWO_FINGERS and mu_for(3) == mu_for(5) == MU_MULTI_FINGERS
    with pytest.raises(ValueError):
        mu_for(1)


def test_agreement_with_lp() -> None:
    """>= 5000 cases, random, near-antipodal and near-boundary: the decision agrees with scipy's LP."""
    from unigrasp.grasp import force_closure as fc

    rng = np.random.default_rng(0)
    agree, total = 0, 0
    for k, B in ((3, 1600), (4, 900), (5, 700)):
        p, n = _random_grasps(rng, B, k)
        c, rad = _frame(p)
        W = contact_wrenches(p, n, MU_MULTI_FINGERS, c, rad)
        ours = wrench_quality(p, n, MU_MULTI_FINGERS, c, rad) > 0
        ref = np.array([lp_inside(w) for w in W])
        assert 0.2 < ref.mean() < 0.9  # both classes well represented
        agree, total = agree + int((ours == ref).sum()), total + B
    p, n = _near_antipodal(rng, 1000)
    c, rad = _frame(p)
    ours = wrench_quality(p, n, MU_MULTI_FINGERS, c, rad) > 0
    ref = np.array([lp_inside(w) for w in contact_wrenches(p, n, MU_MULTI_FINGERS, c, rad)])
    agree, total = agree + int((ours == ref).sum()), total + len(ref)
    for k in (3, 4):
        cases, labels = _near_boundary(rng, 100, k)
        Wb = np.stack(cases)
        D = np.zeros((len(Wb), 0, 6))
        ours_b = fc.hull_quality(Wb, D, 0) > 0
        agree, total = agree + int((ours_b == np.array(labels)).sum()), total + len(labels)
    rate = agree / total
    print(f"LP agreement: {agree}/{total} = {rate:.5f}")
    assert total >= 5000
    assert rate >= 0.999


def test_quality_matches_qhull() -> None:
    """Q is an upper bound of qhull's exact value, equal to it on most candidates and close on the rest."""
    rng = np.random.default_rng(1)
    p, n = _random_grasps(rng, 300, 3)
    c, rad = _frame(p)
    Q = wrench_quality(p, n, MU_MULTI_FINGERS, c, rad)
    R = qhull_quality(contact_wrenches(p, n, MU_MULTI_FINGERS, c, rad))
    inside = R > 0
    assert inside.sum() > 60
    assert ((Q > 0) == inside).all()
    assert (Q >= R - 1e-9).all()
    rel = Q[inside] / R[inside] - 1.0
    print(f"exact on {np.mean(rel < 1e-6):.3f} of inside cases, max relative excess {rel.max():.4f}")
    assert np.mean(rel < 1e-6) >= 0.9
    assert rel.max() < 0.05
    assert np.allclose(wrench_quality(p[:20], n[:20], MU_MULTI_FINGERS, c[:20], rad[:20], exact=True), R[:20])


def test_two_contacts_classic() -> None:
    p = np.array([[[R_OBJ, 0, 0], [-R_OBJ, 0, 0]], [[0, 0, 0.05], [0.02, 0, 0.05]]])
    n = np.array([[[1.0, 0, 0], [-1, 0, 0]], [[0, 0, 1.0], [0, 0, 1]]])
    ok, q = force_closure(p, n)
    assert ok.tolist() == [True, False]
    assert q[0] == pytest.approx(1.0) and q[1] == 0.0
    tilt = np.radians(20)  # inside the 26.6 deg cone of mu = 0.5, not inside a cone of mu = 0.3
    n2 = np.array([[[np.cos(tilt), np.sin(tilt), 0], [-1, 0, 0]]])
    assert antipodal(p[:1], n2, 0.5)[0] and not antipodal(p[:1], n2, 0.3)[0]
    assert antipodal_quality(p[:1], n2, 0.5)[0] == pytest.approx(1 - tilt / np.arctan(0.5))


def test_antipodal_against_angles() -> None:
    rng = np.random.default_rng(2)
    p, n = _random_grasps(rng, 20000, 2, spread=1.0)
    ok = antipodal(p, n, MU_TWO_FINGERS)
    d = _unit(p[:, 1] - p[:, 0])
    a1 = np.degrees(np.arccos(np.clip(-(n[:, 0] * d).sum(-1), -1, 1)))
    a2 = np.degrees(np.arccos(np.clip((n[:, 1] * d).sum(-1), -1, 1)))
    lim = np.degrees(np.arctan(MU_TWO_FINGERS))
    assert (ok == ((a1 < lim) & (a2 < lim))).all()
    assert 0.01 < ok.mean() < 0.5
    assert ((antipodal_quality(p, n) > 0) == ok).all()


def _ring(k: int, z: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    t = 2 * np.pi * np.arange(k) / k
    v = np.stack([np.cos(t), np.sin(t), np.full(k, z)], axis=1)
    return (R_OBJ * v)[None], _unit(v)[None]


def test_three_contacts_classic() -> None:
    p, n = _ring(3)
    ok, q = force_closure(p, n, centroid=np.zeros(3), radius=R_OBJ)
    assert ok[0] and q[0] > 10 * FC_QUALITY_MIN
    face = np.array([[[0, 0, 0.05], [0.03, 0, 0.05], [0, 0.03, 0.05]]])
    ok, q = force_closure(face, np.tile([0.0, 0, 1], (1, 3, 1)), centroid=np.zeros(3), radius=0.05)
    assert not ok[0] and q[0] == 0.0
    p4, n4 = _ring(4)  # four contacts on the equator: closure too
    assert force_closure(p4, n4, centroid=np.zeros(3), radius=R_OBJ)[0][0]
    p5 = np.concatenate([face, np.array([[[-0.02, 0, 0.05], [0.0, -0.02, 0.05]]])], axis=1)  # 5 on one face
    assert not force_closure(p5, np.tile([0.0, 0, 1], (1, 5, 1)), centroid=np.zeros(3), radius=0.05)[0][0]
    p2 = np.concatenate([p4[:, :2], -p4[:, :2] + [0, 0, 0.01]], axis=1)  # two pinches: friction resists all
    assert force_closure(p2, np.concatenate([n4[:, :2], -n4[:, :2]], axis=1), centroid=np.zeros(3), radius=R_OBJ)[0][0]


def _same(Q2: np.ndarray, Q: np.ndarray, k: int) -> None:
    """Decisions identical; Q identical for k = 3, and for k = 4, 5 wherever every local search is exact (the
    searches start from the same intrinsic directions but break ties in row order, see force_closure.py)."""
    assert ((Q2 > 0) == (Q > 0)).all()
    close = np.isclose(Q2, Q, rtol=1e-7, atol=1e-9)
    assert close.all() if k == 3 else close.mean() >= 0.95
    assert np.allclose(Q2, Q, rtol=0.1)


def test_quality_invariances() -> None:
    rng = np.random.default_rng(3)
    for k in (3, 4, 5):
        p, n = _random_grasps(rng, 300, k)
        c, rad = _frame(p)
        Q = wrench_quality(p, n, MU_MULTI_FINGERS, c, rad)
        assert (Q > 0).mean() > 0.1
        perm = rng.permutation(k)
        _same(wrench_quality(p[:, perm], n[:, perm], MU_MULTI_FINGERS, c, rad), Q, k)
        Rm, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        Rm *= np.sign(np.linalg.det(Rm))
        t = rng.normal(size=3)
        _same(wrench_quality(p @ Rm.T + t, n @ Rm.T, MU_MULTI_FINGERS, c @ Rm.T + t, rad), Q, k)


def test_inputs_checked() -> None:
    p, n = _ring(3)
    with pytest.raises(ValueError, match="shape"):
        force_closure(p[0], n[0])
    with pytest.raises(ValueError, match="unit"):
        force_closure(p, 2 * n)
    with pytest.raises(ValueError, match="contacts"):
        force_closure(np.zeros((1, 6, 3)), np.tile([0.0, 0, 1], (1, 6, 1)))
    with pytest.raises(ValueError, match="positive"):
        force_closure(p, n, mu=-1.0)
    with pytest.raises(ValueError, match="radius"):
        wrench_quality(p, n, radius=0.0)
    with pytest.raises(ValueError, match="centroid"):
        wrench_quality(p, n, centroid=np.zeros(2))
    assert force_closure(np.zeros((0, 3, 3)), np.zeros((0, 3, 3)))[0].shape == (0,)


def test_a_singular_basis_is_decided_not_raised() -> None:
    """Three contacts (from a capsule's estimated normals) whose wrench basis becomes singular during the
    simplex walk: np.linalg.inv used to raise for the whole batch (a crash of the baseline). Now the
    candidate is set aside and decided by the exact LP, alone and inside a batch."""
    p = np.array([[0.0084436600901753, 0.05533655642239588, 0.03126183055127235],
                  [-0.04792405513705578, 0.02913112455870559, 0.04219507073581169],
                  [-0.05613331135543054, 0.04242695558240506, 0.03646799464241701]])
    n = np.array([[0.8956522214066432, 0.4441050708605739, 0.02403714469877804],
                  [-0.8551094188662056, -0.41882007866835536, 0.30557752448524883],
                  [-0.8864505640449093, -0.427092802377747, 0.1783175136142976]])
    c, rad = np.array([0.00022512676680531, -0.00028393461393566, 0.04552684065819641]), 0.13673262426727312
    ref = lp_inside(contact_wrenches(p[None], n[None], MU_MULTI_FINGERS, c, rad)[0])
    fc, _ = force_closure(p[None], n[None], centroid=c, radius=rad)
    assert bool(fc[0]) == ref
    rng = np.random.default_rng(0)
    pb, nb = _random_grasps(rng, 63, 3)
    P, N = np.concatenate([pb * rad, p[None]]), np.concatenate([nb, n[None]])
    fc_batch, _ = force_closure(P, N, centroid=c, radius=rad)
    assert bool(fc_batch[-1]) == ref


@pytest.mark.parametrize("k", [3, 4, 5])
def test_compiled_walk_matches_numpy_reference(k: int) -> None:
    """The compiled walk (fc_kernel) is the numpy reference's algorithm candidate by candidate: the same
    decisions everywhere, the same Q to rounding on nearly every candidate; elsewhere both are upper
    bounds of qhull's exact Q that stopped at different local maxima (a tie broken another way)."""
    from unigrasp.grasp.force_closure import _axis_directions, hull_quality, hull_quality_reference

    rng = np.random.default_rng(7 + k)
    p, n = _random_grasps(rng, 600, k)
    c, rad = _frame(p)
    W = contact_wrenches(p, n, MU_MULTI_FINGERS, c, rad)
    D = _axis_directions(p, c, rad)
    keep = 2 if k == 3 else 4
    Q, R = hull_quality(W, D, keep), hull_quality_reference(W, D, keep)
    assert 0.2 < np.mean(R > 0) < 0.9
    assert ((Q > 0) == (R > 0)).all() and ((Q > FC_QUALITY_MIN) == (R > FC_QUALITY_MIN)).all()
    inside = R > 0
    same = np.abs(Q[inside] - R[inside]) <= 1e-9 * R[inside]
    assert same.mean() >= 0.98
    odd = np.flatnonzero(inside)[~same]
    if len(odd):
        X = qhull_quality(W[odd])
        assert (Q[odd] >= X - 1e-9).all() and (Q[odd] / X < 1.05).all()
    # one candidate alone gets what it gets in the batch
    i = int(np.flatnonzero(inside)[0])
    assert hull_quality(W[i:i + 1], D[i:i + 1], keep)[0] == Q[i]
    assert hull_quality(np.zeros((0, 16 * k, 6)), np.zeros((0, k * (k - 1), 6)), keep).shape == (0,)
