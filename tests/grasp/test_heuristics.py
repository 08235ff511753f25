"""The paper's contact-set filters on hand-made cases, and candidate enumeration from clouds."""

from __future__ import annotations

import numpy as np
import pytest

from unigrasp.grasp.heuristics import _brute_force, enumerate_candidates, pair_ok, triplet_ok


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _deg(a: float) -> np.ndarray:
    t = np.radians(a)
    return np.array([np.cos(t), np.sin(t), 0.0])


def test_pairs() -> None:
    p = np.tile([[0.05, 0, 0], [-0.05, 0, 0]], (4, 1, 1))
    n = np.stack([np.stack([_deg(0), _deg(a)]) for a in (180, 130, 110, 90)])
    assert pair_ok(p, n).tolist() == [True, True, False, False]  # normals at 180, 130, 110, 90 deg


def _ring(angles: list[float], r: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    v = np.stack([_deg(a) for a in angles])
    return r * v[None], v[None]


def test_triplets() -> None:
    p, n = _ring([0, 120, 240])
    assert triplet_ok(p, n)[0]  # equilateral around a sphere, normals out
    assert not triplet_ok(p, -n)[0]  # normals into the triangle
    assert not triplet_ok(*_ring([0, 120, 240], r=0.004))[0]  # sides 6.9 mm < 1 cm
    p2 = np.array([[[0.0, 0, 0], [0.10, 0, 0], [0.05, 0.01, 0]]])  # inner angle ~157 deg at the third point
    n2 = _unit(np.array([[[-1.0, -0.2, 0], [1, -0.2, 0], [0, 1, 0]]]))
    assert not triplet_ok(p2, n2)[0]
    p3 = np.array([[[0.0, 0, 0], [0.04, 0, 0], [0.02, 0.03, 0]]])  # acute triangle
    n_out = _unit(p3 - p3.mean(axis=1, keepdims=True))
    assert triplet_ok(p3, n_out)[0]
    n_up = np.tile([0.0, 0, 1], (1, 3, 1))  # all on one face: normal at 90 deg to the edges
    assert not triplet_ok(p3, n_up)[0]
    n_bad = n_out.copy()
    n_bad[0, 0] = _unit(np.array([1.0, -1.0, 0]))  # at 135 deg to the outward edge p0 - p1 = -x
    assert not triplet_ok(p3, n_bad)[0]
    n_bad[0, 0] = _unit(np.array([-1.0, 1.0, 0]))  # 45 deg to p0 - p1 but 101 deg to p0 - p2: still fails
    assert not triplet_ok(p3, n_bad)[0]


def test_shapes_checked() -> None:
    with pytest.raises(ValueError, match="shape"):
        triplet_ok(np.zeros((2, 2, 3)), np.zeros((2, 2, 3)))
    with pytest.raises(ValueError, match="k = 2 or 3"):
        enumerate_candidates(np.zeros((10, 3)), np.zeros((10, 3)), 4)


def _sphere(L: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    v = _unit(np.random.default_rng(seed).normal(size=(L, 3)))
    return 0.05 * v, v


@pytest.mark.parametrize("k", [2, 3])
def test_exhaustive_matches_brute_force(k: int) -> None:
    pts, nrm = _sphere(70)
    got = enumerate_candidates(pts, nrm, k, max_candidates=10**9)
    ref = _brute_force(pts, nrm, k)
    assert len(ref) > 100
    assert np.array_equal(got, ref)
    cap = enumerate_candidates(pts, nrm, k, max_candidates=50, seed=1)
    assert len(cap) == 50 and {tuple(r) for r in cap} <= {tuple(r) for r in ref}


def test_sampled_enumeration() -> None:
    pts, nrm = _sphere(2048)  # C(2048, 3) = 1.4e9: sampled, never materialised
    kw = {"max_candidates": 5000, "chunk": 100_000}
    a = enumerate_candidates(pts, nrm, 3, seed=3, **kw)
    b = enumerate_candidates(pts, nrm, 3, seed=3, **kw)
    c = enumerate_candidates(pts, nrm, 3, seed=4, **kw)
    assert a.shape == (5000, 3) and np.array_equal(a, b) and not np.array_equal(a, c)
    assert (np.diff(a, axis=1) > 0).all() and len(np.unique(a, axis=0)) == len(a)
    assert triplet_ok(pts[a], nrm[a]).all()
    pairs = enumerate_candidates(pts, nrm, 2, max_candidates=5000, seed=3)
    assert pairs.shape == (5000, 2) and pair_ok(pts[pairs], nrm[pairs]).all()
