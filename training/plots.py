"""Pictures of the autoencoder: clouds against their reconstructions, and decodes along a line between two
grippers' codes (the latent space should morph one gripper into the other)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from training.models.autoencoder import GripperAutoencoder


def _plt():  # type: ignore[no-untyped-def]
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    return plt


def _scatter(ax, pts: np.ndarray, title: str) -> None:  # type: ignore[no-untyped-def]
    ax.scatter(pts[:, 0], pts[:, 1], pts[:, 2], s=0.5, c=pts[:, 2], cmap="viridis")
    ax.set_title(title, fontsize=8)
    ax.set_axis_off()
    r = float(np.abs(pts).max()) or 1.0
    ax.set_xlim(-r, r)
    ax.set_ylim(-r, r)
    ax.set_zlim(-r, r)


@torch.no_grad()
def plot_reconstructions(model: GripperAutoencoder, clouds: np.ndarray, path: Path, n: int = 4) -> Path | None:
    """clouds : (M, P, 3); the first n with their reconstructions, one column each."""
    plt = _plt()
    if plt is None or not len(clouds):
        return None
    x = torch.from_numpy(clouds[:n])
    rec = model.eval()(x)[0].numpy()
    fig = plt.figure(figsize=(3 * len(x), 6))
    for i in range(len(x)):
        _scatter(fig.add_subplot(2, len(x), i + 1, projection="3d"), clouds[i], "input")
        _scatter(fig.add_subplot(2, len(x), len(x) + i + 1, projection="3d"), rec[i], "reconstruction")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


@torch.no_grad()
def plot_interpolation(model: GripperAutoencoder, a: np.ndarray, b: np.ndarray, path: Path, steps: int = 6
                       ) -> Path | None:
    """a, b : (P, 3) two gripper clouds; decodes of (1 - t) code(a) + t code(b) for t in [0, 1]."""
    plt = _plt()
    if plt is None:
        return None
    model.eval()
    codes = model.encoder(torch.from_numpy(np.stack([a, b])))
    t = torch.linspace(0, 1, steps).unsqueeze(1)
    dec = model.decoder((1 - t) * codes[0] + t * codes[1]).reshape(steps, -1, 3).numpy()
    fig = plt.figure(figsize=(3 * steps, 3))
    for i in range(steps):
        _scatter(fig.add_subplot(1, steps, i + 1, projection="3d"), dec[i], f"t = {float(t[i]):.2f}")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
