"""Rotations and rigid transforms: the one place for the small maths every layer needs.

Conventions: rotation matrices act on column vectors (``p_parent = R @ p_child + t``); quaternions are
``(w, x, y, z)``; URDF roll-pitch-yaw is ``R = Rz(yaw) Ry(pitch) Rx(roll)``. Functions marked batched take
any leading shape ``(...)``; everything is float64 and deterministic (the procedural grippers' bytes
depend on it, see :func:`axis_angle_matrix`).
"""

from __future__ import annotations

import math

import numpy as np


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices, batched: v : (..., 3) -> K : (..., 3, 3) with ``K @ u == cross(v, u)``."""
    v = np.asarray(v, dtype=float)
    K = np.zeros((*v.shape[:-1], 3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    return K


def axis_angle_matrix(axis: np.ndarray, angle: np.ndarray | float) -> np.ndarray:
    """Rotations about unit axes (Rodrigues), batched: axis : (..., 3), angle : (...) -> (..., 3, 3).

    ``R = I + (sin a K + (1 - cos a) K^2)``, summed in that order (the grouping is part of the contract:
    the procedural grippers' URDF bytes were generated with it). ``axis`` is normalised here.
    """
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    th = np.asarray(angle, dtype=float)[..., None, None]
    K = skew(a)
    return np.eye(3) + (np.sin(th) * K + (1.0 - np.cos(th)) * (K @ K))


def exp_so3(w: np.ndarray) -> np.ndarray:
    """Rotation vectors to rotations, batched: w : (..., 3) -> (..., 3, 3); w = 0 gives the identity."""
    w = np.asarray(w, dtype=float)
    th = np.linalg.norm(w, axis=-1)
    safe = np.where(th > 1e-12, th, 1.0)
    K = skew(w / safe[..., None])
    small = (th <= 1e-12)[..., None, None]
    R = np.eye(3) + (np.sin(th)[..., None, None] * K + (1.0 - np.cos(th))[..., None, None] * (K @ K))
    return np.where(small, np.eye(3) + skew(w), R)


def rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    """URDF roll-pitch-yaw to rotations, batched: rpy : (..., 3) -> (..., 3, 3), ``Rz(y) Ry(p) Rx(r)``."""
    r, p, y = np.moveaxis(np.asarray(rpy, dtype=float), -1, 0)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.stack([
        np.stack([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr], axis=-1),
        np.stack([sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], axis=-1),
        np.stack([-sp, cp * sr, cp * cr], axis=-1),
    ], axis=-2)


def matrix_rpy(R: np.ndarray) -> tuple[float, float, float]:
    """(3, 3) rotation -> URDF (roll, pitch, yaw), the inverse of :func:`rpy_matrix` (pitch in
    [-pi/2, pi/2]; at gimbal lock, pitch = +-pi/2, the whole turn about z is put in yaw)."""
    sp = -R[2, 0]
    if abs(sp) < 1.0 - 1e-12:
        return (math.atan2(R[2, 1], R[2, 2]), math.asin(sp), math.atan2(R[1, 0], R[0, 0]))
    return (0.0, math.copysign(math.pi / 2, sp), math.atan2(-R[0, 1], R[1, 1]))


def quat_wxyz_matrix(q: np.ndarray) -> np.ndarray:
    """Quaternions (w, x, y, z) to rotations, batched: (..., 4) -> (..., 3, 3); q is normalised here."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = np.moveaxis(q / np.linalg.norm(q, axis=-1, keepdims=True), -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], axis=-1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], axis=-1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], axis=-1),
    ], axis=-2)


def matrix_quat_wxyz(R: np.ndarray) -> np.ndarray:
    """(3, 3) rotation -> unit quaternion (w, x, y, z) with w >= 0 (the inverse of :func:`quat_wxyz_matrix`)."""
    w = math.sqrt(max(0.0, 1 + R[0, 0] + R[1, 1] + R[2, 2])) / 2
    x = math.copysign(math.sqrt(max(0.0, 1 + R[0, 0] - R[1, 1] - R[2, 2])) / 2, R[2, 1] - R[1, 2])
    y = math.copysign(math.sqrt(max(0.0, 1 - R[0, 0] + R[1, 1] - R[2, 2])) / 2, R[0, 2] - R[2, 0])
    z = math.copysign(math.sqrt(max(0.0, 1 - R[0, 0] - R[1, 1] + R[2, 2])) / 2, R[1, 0] - R[0, 1])
    return np.array([w, x, y, z])


def homogeneous(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """(4, 4) transform of a rotation R : (3, 3) and a translation p : (3,)."""
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def unit_plane(plane: tuple[np.ndarray, float]) -> tuple[np.ndarray, float]:
    """A plane ``normal . x = offset`` with its normal made unit (and the offset scaled with it), so that
    ``x @ normal - offset`` is the signed distance above it."""
    n = np.asarray(plane[0], dtype=float)
    scale = max(float(np.linalg.norm(n)), 1e-12)
    return n / scale, float(plane[1]) / scale
