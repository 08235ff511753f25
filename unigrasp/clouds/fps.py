"""Farthest point sampling.

Two implementations of the same greedy rule: the compiled bucket-kd-tree FPS of ``fpsample``
(about 2 ms for 4096 -> 2048 points), and a numpy one vectorised over the batch (k passes over a
(B, N) array) that serves as the reference and as the fallback. Their selections differ only in how
ties and rounding fall; the coverage radius they reach is the same (tests/clouds/test_fps.py).
"""

from __future__ import annotations

import numpy as np


def farthest_point_sample(points: np.ndarray, k: int, start: int = 0, *, fast: bool = True) -> np.ndarray:
    """Indices of k farthest-point samples.

    points : (N, 3) or (B, N, 3) float; k <= N; start : first index (the fast path may start elsewhere).
    Returns idx : (k,) or (B, k) int. Deterministic for a given start. ``fast`` uses ``fpsample``
    (whose indices come in no particular order; the reference returns them in selection order).
    """
    pts = np.asarray(points, dtype=np.float64)
    single = pts.ndim == 2
    if single:
        pts = pts[None]
    if pts.ndim != 3 or pts.shape[2] != 3:
        raise ValueError(f"points must be (N, 3) or (B, N, 3), got {np.shape(points)}")
    B, N, _ = pts.shape
    if not 0 < k <= N:
        raise ValueError(f"k must be in 1..{N}, got {k}")
    if fast:
        import fpsample

        h = int(np.clip(np.log2(N) - 5, 1, 7))  # kd-tree height: fpsample's advice, ~7 for 4096 points
        out = np.stack([fpsample.bucket_fps_kdline_sampling(c, k, h=h, start_idx=start) for c in pts])
        out = out.astype(np.int64)
        return out[0] if single else out
    idx = np.empty((B, k), dtype=np.int64)
    idx[:, 0] = start
    rows = np.arange(B)
    last = pts[rows, idx[:, 0]]
    dist = np.full((B, N), np.inf)
    for i in range(1, k):
        d = np.einsum("bnj,bnj->bn", pts - last[:, None], pts - last[:, None])
        np.minimum(dist, d, out=dist)
        idx[:, i] = np.argmax(dist, axis=1)
        last = pts[rows, idx[:, i]]
    return idx[0] if single else idx
