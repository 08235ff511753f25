"""Estimated normals for clouds that come without them: PCA of the k nearest neighbours.

This is the paper's baseline: the normal at a point is the direction of least variance of its k
nearest neighbours (itself included), oriented away from the cloud's centroid. The orientation rule
is right for convex-ish objects and wrong in concavities, as in the paper; rendered clouds carry the
mesh face normals instead.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from unigrasp.constants import NORMAL_K


def estimate_normals(points: np.ndarray, k: int = NORMAL_K) -> np.ndarray:
    """Unit normals by PCA of the k nearest neighbours, pointing away from the centroid.

    points : (N, 3) float, N >= 3, finite. k : neighbours per point (itself included), 3 <= k;
    clipped to N. Returns normals : (N, 3) float64, unit length. One batched ``eigh`` over all N
    covariance matrices; no loop over points.
    """
    P = np.asarray(points, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3), got {np.shape(points)}")
    if P.shape[0] < 3:
        raise ValueError(f"need at least 3 points to estimate normals, got {P.shape[0]}")
    if not np.isfinite(P).all():
        raise ValueError("points must be finite (no NaN or inf)")
    if k < 3:
        raise ValueError(f"k must be at least 3, got {k}")
    k = min(k, P.shape[0])
    _, idx = cKDTree(P).query(P, k=k)  # (N, k)
    nbrs = P[idx]  # (N, k, 3)
    centred = nbrs - nbrs.mean(axis=1, keepdims=True)
    cov = np.einsum("nki,nkj->nij", centred, centred) / k  # (N, 3, 3)
    _, vecs = np.linalg.eigh(cov)  # eigenvalues ascending
    n = vecs[:, :, 0]  # (N, 3): direction of least variance
    outward = np.einsum("ni,ni->n", n, P - P.mean(axis=0))
    n = np.where((outward < 0)[:, None], -n, n)
    return n / np.linalg.norm(n, axis=1, keepdims=True)
