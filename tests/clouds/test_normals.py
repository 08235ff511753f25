"""PCA normals: outward on a sphere, the face normals on a box away from its edges."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from unigrasp.clouds.normals import estimate_normals


def test_sphere_normals_point_outward() -> None:
    rng = np.random.default_rng(0)
    d = rng.normal(size=(4000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    centre = np.array([0.3, -0.2, 0.5])
    points = centre + 0.05 * d
    n = estimate_normals(points)
    assert n.shape == (4000, 3)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0)
    assert np.mean(np.einsum("ij,ij->i", n, d) > 0.99) > 0.99


def test_box_normals_are_face_normals() -> None:
    rng = np.random.default_rng(1)
    half = np.array([0.04, 0.03, 0.02])
    axis = rng.integers(0, 3, 6000)
    sign = rng.choice([-1.0, 1.0], 6000)
    points = rng.uniform(-half, half, size=(6000, 3))
    points[np.arange(6000), axis] = sign * half[axis]
    truth = np.zeros((6000, 3))
    truth[np.arange(6000), axis] = sign
    n = estimate_normals(points, k=30)
    # Away from the edges (farther than the 30-neighbour radius) PCA sees one flat face.
    dist_edge = np.min(np.where(truth == 0, half - np.abs(points), np.inf), axis=1)
    radius = cKDTree(points).query(points, k=30)[0][:, -1]
    inner = dist_edge > radius
    assert inner.mean() > 0.4
    assert np.all(np.einsum("ij,ij->i", n[inner], truth[inner]) > 0.999)


def test_input_errors() -> None:
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        estimate_normals(np.zeros((10, 2)))
    with pytest.raises(ValueError, match="at least 3 points"):
        estimate_normals(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="finite"):
        estimate_normals(np.full((10, 3), np.nan))
    with pytest.raises(ValueError, match="k must be at least 3"):
        estimate_normals(np.random.default_rng(0).random((10, 3)), k=2)
    # k larger than the cloud is clipped, not an error.
    assert estimate_normals(np.random.default_rng(0).random((10, 3)), k=30).shape == (10, 3)
