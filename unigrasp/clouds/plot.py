"""Pictures of object clouds with their normals (matplotlib 3D), for people to look at.

A normal pointing into the object or a view that missed a side is easy to see here and hard to see
in numbers.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from unigrasp.viz import save_figure

#: Drawn length of a normal, as a fraction of the cloud's longest side.
NORMAL_FRAC = 0.08
#: At most this many normals are drawn per cloud (a random, seeded subset) so the arrows stay readable.
MAX_ARROWS = 250


def plot_clouds(
    clouds: Sequence[tuple[np.ndarray, np.ndarray | None]], titles: Sequence[str], out: Path, cols: int = 3
) -> Path:
    """Write a PNG with one 3D panel per cloud: points coloured by height, normals as short segments.

    clouds : list of (points (N, 3), normals (N, 3) or None). titles : one per cloud.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if len(titles) != len(clouds) or not clouds:
        raise ValueError(f"need one title per cloud and at least one cloud, got {len(clouds)} and {len(titles)}")
    rows = -(-len(clouds) // cols)
    fig = plt.figure(figsize=(4 * cols, 4 * rows))
    rng = np.random.default_rng(0)
    for i, ((P, N), title) in enumerate(zip(clouds, titles, strict=True)):
        ax = fig.add_subplot(rows, cols, i + 1, projection="3d")
        ax.scatter(P[:, 0], P[:, 1], P[:, 2], c=P[:, 2], cmap="viridis", s=2, depthshade=False)
        size = float(np.ptp(P, axis=0).max())
        if N is not None:
            pick = rng.choice(len(P), min(MAX_ARROWS, len(P)), replace=False)
            a, b = P[pick], P[pick] + NORMAL_FRAC * size * N[pick]
            for s, e in zip(a, b, strict=True):
                ax.plot([s[0], e[0]], [s[1], e[1]], [s[2], e[2]], color="crimson", linewidth=0.6)
        lo, hi = P.min(0), P.max(0)
        c, r = (lo + hi) / 2, size / 2 * (1 + 2 * NORMAL_FRAC)
        ax.set_xlim(c[0] - r, c[0] + r)
        ax.set_ylim(c[1] - r, c[1] + r)
        ax.set_zlim(lo[2], lo[2] + 2 * r)  # the table (the lowest points) at the bottom
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=25, azim=-60)
        ax.set_title(title, fontsize=9)
        ax.tick_params(labelsize=6)
    return save_figure(fig, out, dpi=60)
