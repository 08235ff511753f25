"""Pictures of a hand: its surface at a few configurations with the tip contact frames drawn.

A wrong contact frame (on the back of a finger, normal pointing away from the grasp) is easy to
see in these and hard to see in numbers, so every catalog hand has one under ``docs/hands/``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from unigrasp.hands.model.hand import Hand
from unigrasp.viz import pyplot, save_figure, set_axes_equal

#: Drawn length of a contact normal, metres.
NORMAL_LENGTH = 0.03


def render_hand(
    hand: Hand, out: Path, configs: np.ndarray | None = None, titles: list[str] | None = None
) -> Path:
    """Write a PNG of the hand at its central, all-lower and all-upper configurations (or ``configs``).

    Points are coloured by link; each tip's contact point is a red dot and its pad normal a red arrow.
    """
    plt = pyplot()
    if configs is None:
        C = hand.configurations()
        configs = np.stack([C[0], hand.lower, hand.upper])
        titles = ["central", "all lower", "all upper"]
    titles = titles or [f"config {i}" for i in range(len(configs))]
    clouds = hand.surface_clouds(configs)
    tips, normals = hand.tip_frames(configs)
    pts_all, owner = hand.surface_samples
    tip_set = set(hand.tip_links.tolist())
    n = len(configs)
    fig = plt.figure(figsize=(5 * n, 10))
    for c in range(n):
        R, p = hand.link_poses(configs[c])
        world = np.einsum("sij,sj->si", R[0, owner], pts_all) + p[0, owner]
        near_tips = np.isin(owner, list(tip_set))
        # Top row: the whole hand. Bottom row: a close-up of the fingertips from another side.
        for row, (elev, azim) in enumerate(((20, -60), (35, 30))):
            ax = fig.add_subplot(2, n, row * n + c + 1, projection="3d")
            ax.scatter(*world.T, c=owner, cmap="tab20", s=1.5 if row == 0 else 4, alpha=0.35, depthshade=False)
            ax.scatter(*tips[c].T, c="red", s=40, depthshade=False)
            scale = NORMAL_LENGTH if row == 0 else NORMAL_LENGTH / 2
            ax.quiver(*tips[c].T, *(normals[c] * scale).T, color="red", linewidth=2)
            for k, f in enumerate(hand.fingers):
                ax.text(*tips[c, k], f" {f.name}", fontsize=7, color="darkred")
            focus = clouds[c] if row == 0 else world[near_tips]
            set_axes_equal(ax, np.vstack([focus, tips[c]]))
            ax.view_init(elev=elev, azim=azim)
            ax.set_title(f"{titles[c]}" + (" (fingertips)" if row else ""), fontsize=10)
            ax.set_xlabel("x")
            ax.set_ylabel("y")
            ax.set_zlabel("z")
    fig.suptitle(f"{hand.name} — {hand.n_fingers} fingers, {hand.dof} DoF; red: tip contact frames", fontsize=11)
    return save_figure(fig, out)
