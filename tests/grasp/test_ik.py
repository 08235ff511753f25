"""Batched IK: targets made by FK of random configurations are solved; unreachable ones are refused."""

from __future__ import annotations

import math

import numpy as np
import pytest

from unigrasp.constants import CONTACT_TOL_M
from unigrasp.grasp.ik import IKResult, _exp_so3, assignments, other_orders, pad_variant, solve_ik
from unigrasp.hands.model.hand import Hand
from unigrasp.hands.sources.catalog import catalog, load_catalog_hand


def _reachable_targets(hand: Hand, B: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Contacts where the hand's tips are at random configurations and root poses, in shuffled cyclic order."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(hand.lower, hand.upper, (B, hand.dof))
    p, n = hand.tip_frames(x)
    R = _exp_so3(rng.normal(size=(B, 3)) * 2)
    t = rng.normal(size=(B, 3)) * 0.1
    c = np.einsum("bij,bkj->bki", R, p) + t[:, None]
    m = -np.einsum("bij,bkj->bki", R, n)  # surface normals face the pads
    shift = rng.integers(0, hand.n_fingers, B)
    order = (np.arange(hand.n_fingers)[None] + shift[:, None]) % hand.n_fingers
    return np.take_along_axis(c, order[..., None], 1), np.take_along_axis(m, order[..., None], 1), order


def _tip_errors(hand: Hand, res: IKResult, c: np.ndarray) -> np.ndarray:
    """(B, k) distances, by FK of the answer's pose and joints, from each tip (the pad point ``pad`` names) to
    the contact its assignment gives it."""
    p = np.concatenate([pad_variant(hand, int(pad)).tip_frames(x[None])[0] for x, pad in zip(res.x, res.pad,
                                                                                              strict=True)])
    pw = np.einsum("bij,bkj->bki", res.R, p) + res.t[:, None]
    return np.linalg.norm(pw - np.take_along_axis(c, res.assignment[..., None], 1), axis=-1)


@pytest.mark.parametrize("name", list(catalog()))
def test_reachable_targets_are_solved(name: str) -> None:
    hand = load_catalog_hand(name)
    c, m, _ = _reachable_targets(hand, 100, seed=3)
    res = solve_ik(hand, c, m)
    assert res.success.mean() >= 0.99, f"{name}: {res.success.mean():.3f} solved"
    assert np.median(res.residual) < 0.001
    # The reported pose and joints really put the tips on the contacts (the points ``pad`` names).
    err = _tip_errors(hand, res, c)
    np.testing.assert_allclose(err, res.pos_err, atol=1e-9)
    assert np.all(err[res.success] < CONTACT_TOL_M)
    assert np.all((res.x >= hand.lower - 1e-12) & (res.x <= hand.upper + 1e-12))


@pytest.mark.parametrize("name", ["panda-hand", "robotiq-3f", "allegro-3f"])
def test_targets_beyond_the_span_are_refused(name: str) -> None:
    hand = load_catalog_hand(name)
    c, m, _ = _reachable_targets(hand, 30, seed=4)
    centre = c.mean(1, keepdims=True)
    out = c - centre + 1e-6 * np.random.default_rng(0).standard_normal(c.shape)
    far = centre + 0.5 * out / np.linalg.norm(out, axis=-1, keepdims=True)  # contacts ~1 m apart
    res = solve_ik(hand, far, m)
    assert not res.success.any()


def test_assignments_are_the_cyclic_shifts_and_their_reversals() -> None:
    assert assignments(2).tolist() == [[0, 1], [1, 0]]
    assert assignments(3).tolist() == [[0, 1, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0], [1, 0, 2], [0, 2, 1]]
    a5 = assignments(5)
    assert len(a5) == 10 and len({tuple(r) for r in a5.tolist()}) == 10


def test_other_orders_are_every_permutation_the_cyclic_shifts_miss() -> None:
    assert other_orders(3).shape == (0, 3) and other_orders(2).shape == (0, 2)
    for k in (4, 5):
        both = np.concatenate([assignments(k), other_orders(k)])
        assert len({tuple(a) for a in both.tolist()}) == len(both) == math.factorial(k)


@pytest.mark.parametrize("orders", ["both", "union"])
@pytest.mark.parametrize("name", ["allegro", "shadow"])
def test_many_finger_contacts_in_any_order_are_solved(name: str, orders: str) -> None:
    """Contacts of 4 and 5 fingers listed in an order that is no cyclic shift of the fingers' (nor of its
    reverse), as a network ranks them: the IK's other orders hold the right assignment, tried after the given
    ones (``orders="both"``, the oracle) or with them in one pass (``"union"``, the service's quick pass)."""
    hand = load_catalog_hand(name)
    rng = np.random.default_rng(6)
    B, k = 30, hand.n_fingers
    x = np.clip(hand.central + 0.1 * rng.normal(size=(B, hand.dof)) * (hand.upper - hand.lower), hand.lower,
                hand.upper)
    p, n = hand.tip_frames(x)
    R = _exp_so3(rng.normal(size=(B, 3)) * 2)
    c = np.einsum("bij,bkj->bki", R, p)
    m = -np.einsum("bij,bkj->bki", R, n)
    cyclic = {tuple(a) for a in assignments(k).tolist()}
    perms = [q for q in (tuple(rng.permutation(k)) for _ in range(200)) if q not in cyclic][:B]
    order = np.array(perms)
    c, m = np.take_along_axis(c, order[..., None], 1), np.take_along_axis(m, order[..., None], 1)
    res = solve_ik(hand, c, m, orders=orders)
    assert res.success.mean() >= 0.9, f"{name}: {res.success.mean():.2f} solved"
    err = _tip_errors(hand, res, c)
    assert (err[res.success] < CONTACT_TOL_M).all()  # FK of the answer: every tip on its assigned contact
    given = solve_ik(hand, c, m, orders="given")
    assert given.success.mean() <= res.success.mean() - 0.2, f"{name}: the given order's shifts solved as many"


@pytest.mark.parametrize("name", ["allegro-3f", "robotiq-3f"])
def test_contacts_in_mirrored_order_are_reached_from_above_the_table(name: str) -> None:
    """Contacts the hand touches coming down onto a table, listed in the mirror order of its fingers: no
    rotation of the hand fits them in a cyclic order from above (it would come from under the table),
    so the reversed orders must be tried, and the one from above chosen first."""
    hand = load_catalog_hand(name)
    rng = np.random.default_rng(5)
    B = 40
    x = np.broadcast_to(hand.central, (B, hand.dof))
    p, n = hand.tip_frames(x)
    # Root poses that point the approach straight down (-z), rolled at random about it.
    a = hand.approach / np.linalg.norm(hand.approach)
    axis = np.cross(a, [0.0, 0.0, -1.0])
    flip = _exp_so3((axis / np.linalg.norm(axis) * np.arccos(np.clip(a @ [0.0, 0.0, -1.0], -1, 1)))[None])[0]
    roll = _exp_so3(np.outer(rng.uniform(-np.pi, np.pi, B), [0.0, 0.0, 1.0]))
    R = roll @ flip
    c = np.einsum("bij,bkj->bki", R, p)
    c[..., 2] -= c[..., 2].min() - 0.15  # contacts 15 cm or more above the table: the whole hand fits over it
    m = -np.einsum("bij,bkj->bki", R, n)
    mirror = np.arange(hand.n_fingers)[::-1]
    table = (np.array([0.0, 0.0, 1.0]), 0.0)
    res = solve_ik(hand, c[:, mirror], m[:, mirror], prefer=np.array([0.0, 0.0, -1.0]), support_plane=table,
                   distal=False)
    assert res.success.mean() >= 0.95
    assert res.clear is not None and res.clear[res.success].all()
    down = np.einsum("bij,j->bi", res.R, hand.approach)[:, 2] / np.linalg.norm(hand.approach)
    assert np.all(down[res.success] < -0.9), "solved from above, as the contacts were made"


def test_bad_shapes() -> None:
    hand = load_catalog_hand("panda-hand")
    with pytest.raises(ValueError, match="must be"):
        solve_ik(hand, np.zeros((4, 3, 3)), np.zeros((4, 3, 3)))


@pytest.mark.parametrize("seed", [3, 16], ids=["sphere-pads", "box-pads"])
def test_tips_roll_onto_contacts_their_pad_centres_do_not_face(seed: int) -> None:
    """Contacts made by the forward kinematics of a procedural gripper with curling fingers touching with its
    tips rolled (Hand.rolled_frames: sphere pads roll, box pads tip onto their end edge) at random
    configurations and root poses: the IK solves them (it tries the rolled tips after the pad centres), where
    with the pad centres alone it solves few; every solution touches with the points its ``pad`` names,
    within the oracle's 5 mm and 30 degrees."""
    import unigrasp.hands.model.loader as loader
    from unigrasp.constants import CONTACT_TOL_M, NORMAL_TOL_DEG
    from unigrasp.grasp.ik import PAD_ROLLED, rolled_hand
    from unigrasp.hands.sources.procedural import generate_gripper, sample_spec

    spec = sample_spec(seed)
    assert (spec.n_fingers, spec.family, spec.pad_shape) == (3, "revolute", "sphere" if seed == 3 else "box")
    name, urdf = generate_gripper(seed)
    hand = loader.load_hand(urdf.encode(), filename=f"{name}.urdf")
    turned = rolled_hand(hand)
    assert turned is not None
    rng = np.random.default_rng(0)
    B = 60
    x = rng.uniform(hand.lower, hand.upper, (B, hand.dof))
    p, n = turned.tip_frames(x)
    R = _exp_so3(rng.normal(size=(B, 3)))
    t = rng.normal(size=(B, 3)) * 0.1
    c = np.einsum("bij,bkj->bki", R, p) + t[:, None]
    m = -np.einsum("bij,bkj->bki", R, n)
    res = solve_ik(hand, c, m)
    centres = solve_ik(hand, c, m, rolled=False)
    assert res.success.mean() >= 0.95 and centres.success.mean() <= 0.5, (res.success.mean(), centres.success.mean())
    assert (res.pad[res.success] == PAD_ROLLED).any()
    for b in np.flatnonzero(res.success):
        tp, tn = pad_variant(hand, int(res.pad[b])).tip_frames(res.x[b][None])
        world = res.R[b] @ tp[0].T + res.t[b][:, None]
        normals = res.R[b] @ tn[0].T
        target, outward = c[b][res.assignment[b]], m[b][res.assignment[b]]
        assert np.linalg.norm(world.T - target, axis=1).max() < CONTACT_TOL_M
        cos = np.einsum("ki,ki->k", normals.T, -outward)
        assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() < NORMAL_TOL_DEG
