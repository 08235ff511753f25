"""Pictures of grasps: the object cloud, the contacts with their normals, and the hand at its IK pose.

A grasp that passes the oracle but looks wrong here means the oracle is wrong, so look at them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from unigrasp.grasp.response import Grasp
from unigrasp.hands.model.hand import Hand
from unigrasp.viz import pyplot, save_figure, set_axes_equal

NORMAL_LENGTH = 0.02


def render_grasps(hand: Hand, points: np.ndarray, normals: np.ndarray, grasps: list[Grasp], out: Path,
                  title: str = "", max_panels: int = 4) -> Path:
    """PNG with up to ``max_panels`` grasps, each from two sides: cloud (grey), contacts (red) with their
    surface normals, the hand's surface at the IK pose (blue), its approach direction (green)."""
    plt = pyplot()
    shown: list[Grasp | None] = list(grasps[:max_panels]) or [None]
    fig = plt.figure(figsize=(4.5 * len(shown), 9))
    hand_pts, owner = hand.surface_samples
    for c, g in enumerate(shown):
        for row, (elev, azim) in enumerate(((25, -60), (10, 30))):
            ax = fig.add_subplot(2, len(shown), row * len(shown) + c + 1, projection="3d")
            ax.scatter(*points[::2].T, s=1, c="0.55", alpha=0.5, depthshade=False)
            everything = [points]
            if g is not None and g.R is not None and g.t is not None and g.x is not None:
                Rl, pl = hand.link_poses(g.x)
                local = np.einsum("sij,sj->si", Rl[0, owner], hand_pts) + pl[0, owner]
                world = local @ g.R.T + g.t
                ax.scatter(*world[::2].T, s=1, c="tab:blue", alpha=0.35, depthshade=False)
                cp, cn = points[g.indices], normals[g.indices]
                ax.scatter(*cp.T, s=45, c="red", depthshade=False)
                ax.quiver(*cp.T, *(cn * NORMAL_LENGTH).T, color="red", linewidth=2)
                a = g.R @ hand.approach
                ax.quiver(*g.t, *(a * 0.05), color="green", linewidth=2)
                for f, p in zip(hand.fingers, cp, strict=True):
                    ax.text(*p, f" {f.name}", fontsize=7, color="darkred")
                everything.append(world)
                ax.set_title(f"#{c + 1}: Q={g.quality:.3g}, IK {(g.ik_error_m or 0.0) * 1e3:.2f} mm", fontsize=9)
            set_axes_equal(ax, np.vstack(everything))
            ax.view_init(elev=elev, azim=azim)
    fig.suptitle(title or f"{hand.name}: {len(grasps)} grasp(s)", fontsize=11)
    return save_figure(fig, out)
