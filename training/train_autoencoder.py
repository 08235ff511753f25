"""``unigrasp train autoencoder``: the gripper autoencoder on procedural grippers x configurations.

The clouds are made once per run folder (``clouds.npz``, keyed by the fields that decide them) with a
progress bar, split by gripper (held-out grippers are never seen in any configuration), then Adam on
the Chamfer loss; held-out Chamfer every ``eval_every`` steps; checkpoint, curves, metrics and pictures
(reconstructions of held-out clouds, an interpolation from a training to a held-out gripper) in ``out``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from training.config import AutoencoderTrainConfig, config_dict
from training.loop import Checkpoint, plot_curves, record, resume, write_metrics
from training.losses import chamfer
from training.models.autoencoder import GripperAutoencoder

KIND = "autoencoder"


def gripper_configurations(lower: np.ndarray, upper: np.ndarray, corners: np.ndarray, n: int,
                           rng: np.random.Generator) -> np.ndarray:
    """n configurations of a hand: its central one, a sample of its corners (what the embedding sees),
    and uniform draws within the limits for the rest. corners : (C, d) central first -> (n, d)."""
    take = min(n, len(corners), max(1, n // 2))
    pick = np.concatenate([[0], 1 + rng.permutation(len(corners) - 1)[: take - 1]]).astype(int)
    extra = rng.uniform(lower, upper, size=(n - take, len(lower)))
    return np.vstack([corners[pick], extra])


@dataclass
class Clouds:
    train: np.ndarray  # (N, P, 3) float32
    held_out: np.ndarray  # (M, P, 3)
    train_grippers: list[str]
    held_out_grippers: list[str]


def make_clouds(cfg: AutoencoderTrainConfig, progress: bool = True) -> Clouds:
    """Surface clouds of ``cfg.grippers`` procedural grippers at ``cfg.configurations`` each, cached in out."""
    from unigrasp.hands.model.loader import load_hand
    from unigrasp.hands.sources.procedural import generate_grippers

    out = Path(cfg.out)
    key = json.dumps({k: getattr(cfg, k) for k in ("grippers", "gripper_stream", "configurations", "held_out",
                                                    "seed")} | {"n_points": cfg.model.n_points}, sort_keys=True)
    cache = out / "clouds.npz"
    if cache.is_file():
        z = np.load(cache)
        if str(z["key"]) == key:
            return Clouds(z["train"], z["held_out"], list(z["train_grippers"]), list(z["held_out_grippers"]))
    rng = np.random.default_rng(cfg.seed)
    n_held = round(cfg.held_out * cfg.grippers) if cfg.grippers > 1 else 0
    held = set(rng.permutation(cfg.grippers)[:n_held].tolist())
    tr: list[np.ndarray] = []
    ho: list[np.ndarray] = []
    names: tuple[list[str], list[str]] = ([], [])
    grippers = generate_grippers(cfg.grippers, seed=cfg.gripper_stream)
    for i, (name, urdf) in enumerate(tqdm(grippers, total=cfg.grippers, desc="gripper clouds", disable=not progress)):
        hand = load_hand(urdf.encode(), filename=f"{name}.urdf")
        X = gripper_configurations(hand.lower, hand.upper, hand.configurations(), cfg.configurations, rng)
        clouds = hand.surface_clouds(X, cfg.model.n_points).astype(np.float32)
        (ho if i in held else tr).extend(clouds)
        names[1 if i in held else 0].append(name)
    c = Clouds(np.stack(tr), np.stack(ho) if ho else np.zeros((0, cfg.model.n_points, 3), np.float32), *names)
    out.mkdir(parents=True, exist_ok=True)
    np.savez(cache, key=key, train=c.train, held_out=c.held_out, train_grippers=c.train_grippers,
             held_out_grippers=c.held_out_grippers)
    return c


@torch.no_grad()
def evaluate(model: GripperAutoencoder, clouds: np.ndarray, batch: int) -> float | None:
    """Mean Chamfer over ``clouds`` (N, P, 3); None when there are none."""
    if not len(clouds):
        return None
    model.eval()
    total = 0.0
    for i in range(0, len(clouds), batch):
        x = torch.from_numpy(clouds[i:i + batch])
        total += float(chamfer(model(x)[0], x)) * len(x)
    model.train()
    return total / len(clouds)


def train_autoencoder(cfg: AutoencoderTrainConfig, progress: bool = True) -> dict[str, Any]:
    """Train (or resume) the autoencoder of ``cfg``; returns the metrics written to ``out/metrics.json``."""
    out = Path(cfg.out)
    torch.manual_seed(cfg.seed)
    data = make_clouds(cfg, progress)
    model = GripperAutoencoder(cfg.model)
    optim = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    conf = config_dict(cfg)
    step, history = resume(out, KIND, conf, model, optim)
    rng = np.random.default_rng([cfg.seed, step])  # a resumed run draws fresh batches, reproducibly
    model.train()

    def checkpoint() -> None:
        Checkpoint(KIND, conf, model.state_dict(), optim.state_dict(), step, history).save(out / "last.pt")
        plot_curves(history, out / "curves.png", f"{cfg.name}: Chamfer")

    bar = tqdm(total=cfg.steps, initial=step, desc=cfg.name, disable=not progress)
    while step < cfg.steps:
        x = torch.from_numpy(data.train[rng.integers(0, len(data.train), size=cfg.batch)])
        loss = chamfer(model(x)[0], x)
        optim.zero_grad()
        loss.backward()
        optim.step()
        step += 1
        record(history, "train", step, loss.item())
        bar.update(1)
        bar.set_postfix(chamfer=f"{loss.item():.3g}")
        if step % cfg.eval_every == 0 or step == cfg.steps:
            held = evaluate(model, data.held_out, cfg.batch)
            if held is not None:
                record(history, "held_out", step, held)
        if step % cfg.checkpoint_every == 0 or step == cfg.steps:
            checkpoint()
    bar.close()
    if not (out / "last.pt").is_file():
        checkpoint()
    metrics = {"step": step, "train_chamfer": evaluate(model, data.train, cfg.batch),
               "held_out_chamfer": evaluate(model, data.held_out, cfg.batch),
               "train_clouds": len(data.train), "held_out_clouds": len(data.held_out),
               "held_out_grippers": data.held_out_grippers,
               "parameters": sum(p.numel() for p in model.parameters())}
    write_metrics(out, metrics)
    from training.plots import plot_interpolation, plot_reconstructions

    shown = data.held_out if len(data.held_out) else data.train
    plot_reconstructions(model, shown, out / "reconstructions.png")
    if len(data.held_out):  # from a training gripper to a held-out one
        plot_interpolation(model, data.train[0], data.held_out[0], out / "interpolation.png")
    return metrics
