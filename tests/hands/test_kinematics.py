"""Batched kinematics equal pinocchio's to 1e-9 on every catalog hand, the held-out hands and procedural grippers."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from unigrasp.hands.model.hand import Hand
from unigrasp.hands.model.loader import load_hand
from unigrasp.hands.sources.catalog import catalog, load_catalog_hand
from unigrasp.hands.sources.heldout import HELD_OUT_HANDS, load_held_out_hand
from unigrasp.hands.sources.procedural import generate_gripper, generate_grippers

CATALOG = list(catalog())


def _random_x(hand: Hand, B: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(hand.lower, hand.upper, size=(B, hand.dof))


def _pinocchio_reference(hand: Hand, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Link poses (m, 4, 4) and tip Jacobians (k, 6, d) in the root frame, by pinocchio itself."""
    tree = hand.tree
    model, tip_frames = tree.pin_model_with_points(hand.tip_links, hand.tip_offsets)
    data = model.createData()
    q = tree.pin_q(x)
    pin.framesForwardKinematics(model, data, q)
    pin.computeJointJacobians(model, data, q)
    root_inv = np.linalg.inv(tree.pin_root)
    poses = np.stack([root_inv @ data.oMf[model.getFrameId(n)].homogeneous for n in tree.link_names])
    R0t = root_inv[:3, :3]
    # Columns of pinocchio's Jacobian (v space) in our joint order, then through the coupling.
    cols = [model.joints[model.getJointId(n)].idx_v for n in tree.joint_names]
    J = []
    for fid in tip_frames:
        Jw = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        Jr = np.vstack([R0t @ Jw[:3], R0t @ Jw[3:]])[:, cols]
        J.append(Jr @ tree.A)
    return poses, np.stack(J), q


def _check_against_pinocchio(hand: Hand, B: int = 4) -> None:
    x = _random_x(hand, B)
    R, p = hand.link_poses(x)
    _tip_p, _, J = hand.tip_jacobians(x)
    for b in range(B):
        poses, Jref, _ = _pinocchio_reference(hand, x[b])
        np.testing.assert_allclose(R[b], poses[:, :3, :3], atol=1e-9)
        np.testing.assert_allclose(p[b], poses[:, :3, 3], atol=1e-9)
        np.testing.assert_allclose(J[b], Jref, atol=1e-9)


@pytest.mark.parametrize("name", CATALOG)
def test_catalog_hand_matches_pinocchio(name: str) -> None:
    _check_against_pinocchio(load_catalog_hand(name))


@pytest.mark.parametrize("name", list(HELD_OUT_HANDS))
def test_held_out_hand_matches_pinocchio(name: str) -> None:
    _check_against_pinocchio(load_held_out_hand(name))


@pytest.mark.parametrize("i", range(0, 2000, 97))
def test_procedural_gripper_matches_pinocchio(i: int) -> None:
    name, urdf = generate_gripper(i)  # item i of generate_grippers(2000)
    _check_against_pinocchio(load_hand(urdf.encode(), filename=f"{name}.urdf"))


def _finite_difference_check(hand: Hand, eps: float = 1e-6) -> None:
    x = _random_x(hand, 3, seed=1)
    x = np.clip(x, hand.lower + 2 * eps, hand.upper - 2 * eps)
    _p, _, J = hand.tip_jacobians(x)
    _R, _ = hand.tree.link_poses(x, hand.tip_links)
    for i in range(hand.dof):
        dx = np.zeros(hand.dof)
        dx[i] = eps
        pp, _ = hand.tip_frames(x + dx)
        pm, _ = hand.tip_frames(x - dx)
        np.testing.assert_allclose((pp - pm) / (2 * eps), J[:, :, :3, i], atol=1e-6)
        Rp, _ = hand.tree.link_poses(x + dx, hand.tip_links)
        Rm, _ = hand.tree.link_poses(x - dx, hand.tip_links)
        dR = np.einsum("bkij,bkjl->bkil", Rp, np.swapaxes(Rm, -1, -2))  # ~ I + [w]x 2eps
        w = np.stack([dR[..., 2, 1] - dR[..., 1, 2], dR[..., 0, 2] - dR[..., 2, 0], dR[..., 1, 0] - dR[..., 0, 1]],
                     axis=-1) / (4 * eps)
        np.testing.assert_allclose(w, J[:, :, 3:, i], atol=1e-6)


@pytest.mark.parametrize("name", CATALOG)
def test_catalog_jacobians_match_finite_differences(name: str) -> None:
    _finite_difference_check(load_catalog_hand(name))


def test_mimic_coupling_matches_pinocchio_mimic_model() -> None:
    """Where pinocchio's own mimic support reads the file, our coupling gives the same poses."""
    checked = 0
    for name, urdf in generate_grippers(60):
        if "<mimic" not in urdf:
            continue
        hand = load_hand(urdf.encode(), filename=f"{name}.urdf")
        model = pin.buildModelFromXML(urdf, True)
        data = model.createData()
        x = _random_x(hand, 3, seed=2)
        _R, p = hand.link_poses(x)
        for b in range(3):
            q = pin.neutral(model)
            for j, v in zip(hand.tree.independent, x[b], strict=True):
                q[model.joints[model.getJointId(j)].idx_q] = v
            pin.framesForwardKinematics(model, data, q)
            for li, ln in enumerate(hand.tree.link_names):
                np.testing.assert_allclose(p[b, li], data.oMf[model.getFrameId(ln)].translation, atol=1e-9)
        checked += 1
    assert checked >= 3, "the procedural generator should emit mimic grippers"


def test_fk_batch_equals_single() -> None:
    hand = load_catalog_hand("allegro")
    x = _random_x(hand, 16)
    R, p = hand.link_poses(x)
    for b in (0, 7, 15):
        R1, p1 = hand.link_poses(x[b])
        np.testing.assert_allclose(R1[0], R[b], atol=1e-12)
        np.testing.assert_allclose(p1[0], p[b], atol=1e-12)
