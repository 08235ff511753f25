"""Array helpers for the hot paths that numpy's general forms make slow."""

from __future__ import annotations

import numpy as np


def nonzero_2d(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.nonzero`` of a 2-D array, the same (rows, columns) in the same row-major order, several times
    faster: numpy's N-d nonzero walks the array per dimension, the flat one once (3-8x on the (4096, 256)
    masks of the proposals)."""
    if mask.ndim != 2:
        raise ValueError(f"nonzero_2d takes a 2-D array, not {mask.ndim}-D")
    flat = np.flatnonzero(mask)
    rows, cols = np.divmod(flat, mask.shape[1])
    return rows, cols
