"""Small plotting helpers shared by the pictures of hands, clouds and grasps (matplotlib, Agg backend)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


def pyplot() -> Any:
    """matplotlib.pyplot on the non-interactive Agg backend (no display needed)."""
    try:
        import matplotlib
    except ImportError:
        raise ImportError("pictures need matplotlib: pip install 'unigrasp[viz]'") from None

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def set_axes_equal(ax: Any, pts: np.ndarray) -> None:
    """Equal scale on the three axes of a 3-D plot, framing pts : (N, 3)."""
    lo, hi = pts.min(0), pts.max(0)
    c, r = (lo + hi) / 2, (hi - lo).max() / 2 + 1e-3
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_box_aspect((1, 1, 1))


def save_figure(fig: Any, out: Path | str, dpi: int = 70) -> Path:
    """Write the figure as a PNG (folders created) and close it."""
    plt = pyplot()
    fig.tight_layout()
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
