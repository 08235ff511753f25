"""Farthest point sampling: the fast path and the numpy reference reach the same coverage."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from unigrasp.clouds.fps import farthest_point_sample


def _coverage(points: np.ndarray, idx: np.ndarray) -> float:
    """Largest distance from any point to its nearest selected point."""
    d, _ = cKDTree(points[idx]).query(points)
    return float(d.max())


@pytest.mark.parametrize("seed", [0, 1])
def test_fast_and_reference_agree_on_coverage(seed: int) -> None:
    pts = np.random.default_rng(seed).random((3000, 3))
    fast = farthest_point_sample(pts, 500)
    ref = farthest_point_sample(pts, 500, fast=False)
    assert len(set(fast.tolist())) == 500 and len(set(ref.tolist())) == 500
    assert ref[0] == 0
    np.testing.assert_array_equal(farthest_point_sample(pts, 500), fast)  # deterministic
    assert _coverage(pts, fast) == pytest.approx(_coverage(pts, ref), rel=0.05)
    # Far better than a random subset of the same size.
    rand = np.random.default_rng(seed).choice(3000, 500, replace=False)
    assert _coverage(pts, fast) < 0.7 * _coverage(pts, rand)


def test_reference_is_exact_greedy() -> None:
    pts = np.array([[0.0, 0, 0], [1, 0, 0], [0.4, 0, 0], [0.9, 0, 0], [0.2, 0, 0]])
    idx = farthest_point_sample(pts, 3, fast=False)
    assert idx.tolist() == [0, 1, 2]


def test_batched_shapes_and_errors() -> None:
    pts = np.random.default_rng(0).random((4, 100, 3))
    assert farthest_point_sample(pts, 10).shape == (4, 10)
    assert farthest_point_sample(pts, 10, fast=False).shape == (4, 10)
    with pytest.raises(ValueError, match="k must be"):
        farthest_point_sample(pts, 101)
    with pytest.raises(ValueError, match="points must be"):
        farthest_point_sample(np.zeros((5, 2)), 2)
