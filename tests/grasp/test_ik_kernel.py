"""The compiled IK kernel equals its numpy reference, problem by problem, and solve_ik agrees on both."""

from __future__ import annotations

import numpy as np
import pytest

from unigrasp.grasp.ik import (
    _exp_so3,
    lm_compiled,
    lm_reference,
    rank_assignments,
    seed_poses,
    solve_ik,
)
from unigrasp.grasp.ik_kernel import kabsch_centred
from unigrasp.hands.model.hand import Hand
from unigrasp.hands.sources.catalog import load_catalog_hand


def _problems(hand: Hand, B: int, seed: int) -> tuple[np.ndarray, ...]:
    """B LM problems as solve_ik's first round makes them: FK targets (a third of them at joint limits),
    the best-ranked assignment, the seed pose of the central configuration."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(hand.lower, hand.upper, (B, hand.dof))
    x[: B // 3] = np.where(rng.random((B // 3, hand.dof)) < 0.5, hand.lower, hand.upper)
    p, n = hand.tip_frames(x)
    R = _exp_so3(rng.normal(size=(B, 3)) * 2)
    t = rng.normal(size=(B, 3)) * 0.1
    c = np.einsum("bij,bkj->bki", R, p) + t[:, None] + rng.normal(size=p.shape) * 0.002
    m = -np.einsum("bij,bkj->bki", R, n)
    a = rank_assignments(hand, c, m)[:, 0]
    c, m = np.take_along_axis(c, a[..., None], 1), np.take_along_axis(m, a[..., None], 1)
    R0, t0 = seed_poses(hand, c, hand.central[None], normals=m)
    return R0[:, 0], t0[:, 0], np.repeat(hand.central[None], B, 0), c, m


@pytest.mark.parametrize("name", ["panda-hand", "robotiq-2f-85", "robotiq-3f", "allegro-3f", "shadow"])
def test_compiled_lm_equals_the_reference(name: str) -> None:
    hand = load_catalog_hand(name)
    R0, t0, x0, c, m = _problems(hand, 60, seed=1)
    group = np.repeat(np.arange(30), 2)  # pairs stop together, as a candidate's assignments do
    for iterations in (3, 40):
        ref = lm_reference(hand, R0, t0, x0, c, m, iterations, group)
        out = lm_compiled(hand, R0, t0, x0, c, m, iterations, group)
        # Angles near 0 come from arccos(1 - eps): 1e-9 of rounding in a cosine is 3e-6 degrees.
        for name_, a, b, tol in zip(("R", "t", "x", "pos", "ang"), out, ref, (1e-7, 1e-7, 1e-7, 1e-7, 1e-4),
                                    strict=True):
            np.testing.assert_allclose(a, b, atol=tol, rtol=0, err_msg=f"{name}: {name_} after {iterations} steps")
    # The inputs are not modified in place.
    R1, t1, x1, _, _ = _problems(hand, 60, seed=1)
    assert np.array_equal(R0, R1) and np.array_equal(t0, t1) and np.array_equal(x0, x1)


def test_groups_stop_together_and_iterations_matter() -> None:
    hand = load_catalog_hand("allegro-3f")
    R0, t0, x0, c, m = _problems(hand, 20, seed=2)
    one = lm_compiled(hand, R0, t0, x0, c, m, 1)
    many = lm_compiled(hand, R0, t0, x0, c, m, 40)
    assert np.median(many[3].max(1)) < np.median(one[3].max(1))  # more steps, smaller tip errors
    # Grouped with a problem that is already solved (its own target), a problem does not move.
    p, n = hand.tip_frames(x0[:1])
    c2 = np.concatenate([c[:1], (p @ R0[0].T + t0[0])], axis=0)
    m2 = np.concatenate([m[:1], -(n @ R0[0].T)], axis=0)
    R2 = np.repeat(R0[:1], 2, 0)
    t2 = np.repeat(t0[:1], 2, 0)
    x2 = np.repeat(x0[:1], 2, 0)
    alone = lm_compiled(hand, R2, t2, x2, c2, m2, 40)
    together = lm_compiled(hand, R2, t2, x2, c2, m2, 40, np.zeros(2, dtype=int))
    assert not np.allclose(alone[2][0], x0[0])
    np.testing.assert_array_equal(together[2][0], x0[0])


@pytest.mark.parametrize("name", ["panda-hand", "robotiq-3f", "allegro-3f"])
def test_solve_ik_backends_agree(name: str) -> None:
    hand = load_catalog_hand(name)
    rng = np.random.default_rng(5)
    x = rng.uniform(hand.lower, hand.upper, (40, hand.dof))
    p, n = hand.tip_frames(x)
    R = _exp_so3(rng.normal(size=(40, 3)))
    c, m = np.einsum("bij,bkj->bki", R, p), -np.einsum("bij,bkj->bki", R, n)
    a = solve_ik(hand, c, m, backend="compiled")
    b = solve_ik(hand, c, m, backend="reference")
    assert np.array_equal(a.success, b.success) and a.success.mean() >= 0.99
    np.testing.assert_allclose(a.residual, b.residual, atol=1e-7)
    with pytest.raises(ValueError, match="backend"):
        solve_ik(hand, c, m, backend="fortran")


def test_kabsch_is_the_best_proper_rotation() -> None:
    rng = np.random.default_rng(0)
    src = rng.normal(size=(300, 6, 3))
    R = _exp_so3(rng.normal(size=(300, 3)) * 2)
    for noise in (0.0, 1.0, 10.0):  # large noise: the unconstrained best fit is often a reflection
        dst = np.einsum("bij,bkj->bki", R, src) + noise * rng.normal(size=src.shape)
        Rk = kabsch_centred(src, dst)
        np.testing.assert_allclose(np.linalg.det(Rk), 1.0, atol=1e-9)
        H = np.einsum("bki,bkj->bij", src, dst)
        U, _, Vt = np.linalg.svd(H)
        D = np.ones((300, 3))
        D[:, 2] = np.sign(np.linalg.det(U @ Vt))
        ref = np.einsum("bji,bj,bkj->bik", Vt, D, U)
        np.testing.assert_allclose(Rk, ref, atol=1e-8)
