"""unigrasp.arrays: the hot paths' helpers give numpy's own answers."""

from __future__ import annotations

import numpy as np
import pytest

from unigrasp.arrays import nonzero_2d


@pytest.mark.parametrize("shape", [(4096, 256), (1, 7), (9, 1), (0, 5), (5, 0)])
@pytest.mark.parametrize("density", [0.0, 0.03, 0.5, 1.0])
def test_nonzero_2d_is_numpys_nonzero(shape: tuple[int, int], density: float) -> None:
    mask = np.random.default_rng(0).random(shape) < density
    rows, cols = nonzero_2d(mask)
    want_rows, want_cols = np.nonzero(mask)
    np.testing.assert_array_equal(rows, want_rows)
    np.testing.assert_array_equal(cols, want_cols)
    assert rows.dtype == want_rows.dtype and cols.dtype == want_cols.dtype


def test_nonzero_2d_takes_a_non_contiguous_view() -> None:
    mask = (np.random.default_rng(1).random((60, 40)) < 0.2)[::3, ::2].T
    for got, want in zip(nonzero_2d(mask), np.nonzero(mask), strict=True):
        np.testing.assert_array_equal(got, want)


def test_nonzero_2d_refuses_other_ranks() -> None:
    with pytest.raises(ValueError, match="2-D"):
        nonzero_2d(np.ones(5, dtype=bool))
