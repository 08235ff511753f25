"""unigrasp.geometry: each rotation helper against an independent reference (scipy, pinocchio) and its
own inverse, batched shapes included."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

from unigrasp.geometry import (
    axis_angle_matrix,
    exp_so3,
    homogeneous,
    matrix_quat_wxyz,
    matrix_rpy,
    quat_wxyz_matrix,
    rpy_matrix,
    skew,
)

RNG = np.random.default_rng(0)


def test_skew_is_the_cross_product() -> None:
    v, u = RNG.normal(size=(2, 5, 3))
    assert np.allclose(np.einsum("bij,bj->bi", skew(v), u), np.cross(v, u), atol=1e-15)
    assert np.array_equal(skew(v[0]), -skew(v[0]).T)


def test_axis_angle_matches_scipy_batched() -> None:
    axis = RNG.normal(size=(4, 6, 3))
    angle = RNG.uniform(-np.pi, np.pi, size=(4, 6))
    R = axis_angle_matrix(axis, angle)
    unit = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
    ref = Rotation.from_rotvec((unit * angle[..., None]).reshape(-1, 3)).as_matrix().reshape(4, 6, 3, 3)
    assert R.shape == (4, 6, 3, 3)
    assert np.abs(R - ref).max() < 1e-14


def test_exp_so3_matches_pinocchio_and_is_safe_at_zero() -> None:
    w = RNG.normal(size=(20, 3))
    R = exp_so3(w)
    for k in range(len(w)):
        assert np.abs(R[k] - pin.exp3(w[k])).max() < 1e-14
    assert np.array_equal(exp_so3(np.zeros(3)), np.eye(3))
    tiny = np.array([1e-14, 0.0, 0.0])
    assert np.abs(exp_so3(tiny) - pin.exp3(tiny)).max() < 1e-15


def test_rpy_round_trip_and_urdf_convention() -> None:
    rpy = np.column_stack([RNG.uniform(-np.pi, np.pi, 50), RNG.uniform(-1.5, 1.5, 50), RNG.uniform(-np.pi, np.pi, 50)])
    R = rpy_matrix(rpy)
    ref = Rotation.from_euler("ZYX", rpy[:, ::-1]).as_matrix()  # R = Rz(y) Ry(p) Rx(r)
    assert np.abs(R - ref).max() < 1e-14
    for k in range(len(rpy)):
        assert matrix_rpy(R[k]) == pytest.approx(tuple(rpy[k]), abs=1e-12)
        assert np.abs(pin.rpy.rpyToMatrix(*rpy[k]) - R[k]).max() < 1e-14


def test_matrix_rpy_at_gimbal_lock() -> None:
    for pitch in (np.pi / 2, -np.pi / 2):
        R = rpy_matrix(np.array([0.3, pitch, -0.4]))
        back = rpy_matrix(np.array(matrix_rpy(R)))
        assert np.abs(back - R).max() < 1e-12
        assert matrix_rpy(R)[1] == pytest.approx(pitch)


def test_quaternion_round_trip_and_scipy_order() -> None:
    q = RNG.normal(size=(30, 4))
    R = quat_wxyz_matrix(q)
    ref = Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_matrix()  # scipy is (x, y, z, w)
    assert np.abs(R - ref).max() < 1e-14
    for k in range(len(q)):
        back = matrix_quat_wxyz(R[k])
        assert back[0] >= 0 and np.linalg.norm(back) == pytest.approx(1.0)
        assert np.abs(quat_wxyz_matrix(back) - R[k]).max() < 1e-12


def test_homogeneous() -> None:
    R, p = axis_angle_matrix(np.array([0.0, 0.0, 1.0]), 0.5), np.array([1.0, 2.0, 3.0])
    T = homogeneous(R, p)
    x = np.array([0.1, -0.2, 0.3])
    assert np.allclose(T @ np.append(x, 1.0), np.append(R @ x + p, 1.0))
    assert np.array_equal(T[3], [0.0, 0.0, 0.0, 1.0])
