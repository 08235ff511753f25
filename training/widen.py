"""A later stage of a trained PSSN made wider without changing what it computes (function-preserving widening).

Each hidden unit of the stage is copied ``factor`` times: the rows of every layer into the hidden layer (the set,
candidate, geometry, hand, shape and gain terms) and the layer norm's scale and shift repeat, and the output
layer's weights repeat divided by ``factor``. A layer norm over copies has the mean and variance of the
originals, so the widened stage scores every set as before; ``noise`` (relative to each weight's spread) is then
added to the copies' input rows so that training can tell them apart. The checkpoint it writes starts a run of
that stage at the new width::

    python -m training.widen runs/s21/B/stage3/average.pt runs/wide128.pt --stage 3 --factor 2
    unigrasp train pssn --config pssn-3 --set model.stage_hidden=[64,128] --stage 3 --init runs/wide128.pt ...
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from typing import Any

import torch

from training.loop import Checkpoint, load_checkpoint
from training.models.config import PSSNConfig

KIND = "pssn"


def widen_state(state: dict[str, torch.Tensor], cfg: PSSNConfig, stage: int, factor: int, noise: float = 0.0,
                seed: int = 0) -> tuple[dict[str, torch.Tensor], PSSNConfig]:
    """The state dict and config of ``cfg``'s network with stage ``stage`` (2..N) ``factor`` times as wide."""
    if not 2 <= stage <= cfg.n_fingers:
        raise ValueError(f"stage must be a later stage, 2..{cfg.n_fingers}, got {stage}")
    if factor < 2:
        raise ValueError(f"factor must be 2 or more, got {factor}")
    width = cfg.stage_width(stage)
    widths = [cfg.stage_width(s) for s in range(2, cfg.n_fingers + 1)]
    widths[stage - 2] = width * factor
    new_cfg = dataclasses.replace(cfg, stage_hidden=widths)
    prefix = f"stages.{stage - 2}."
    gen = torch.Generator().manual_seed(seed)
    out = dict(state)
    for key, w in state.items():
        if not key.startswith(prefix) or key == prefix + "out.bias":
            continue
        if key == prefix + "out.weight":  # (1, width): each copy carries 1 / factor of the unit's weight
            out[key] = w.repeat(1, factor) / factor
            continue
        if w.shape[0] != width:
            raise ValueError(f"{key}: {tuple(w.shape)} does not start with the stage's width {width}")
        wide = w.repeat(factor, *([1] * (w.dim() - 1)))
        if noise > 0 and w.dim() == 2:  # the copies' input rows, not the originals'
            spread = float(w.std()) if w.numel() > 1 else 1.0
            jitter = torch.randn(wide[width:].shape, generator=gen, dtype=w.dtype) * noise * spread
            wide[width:] += jitter
        out[key] = wide
    return out, new_cfg


def widen_checkpoint(path: Path, out: Path, stage: int, factor: int, noise: float, seed: int = 0) -> Path:
    """Widen stage ``stage`` of the PSSN checkpoint ``path`` and save it at ``out`` (its config says the widths)."""
    ck = load_checkpoint(path, KIND)
    cfg = PSSNConfig(**ck.config["model"])
    state, wide = widen_state(ck.model, cfg, stage, factor, noise, seed)
    config: dict[str, Any] = {**ck.config, "model": {**ck.config["model"], "stage_hidden": wide.stage_hidden},
                              "widened_from": f"{path} (stage {stage} x {factor}, noise {noise})"}
    return Checkpoint(KIND, config, state).save(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--stage", type=int, required=True)
    ap.add_argument("--factor", type=int, default=2)
    ap.add_argument("--noise", type=float, default=0.01, help="on the copies' input rows, times each weight's spread")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    print(f"-> {widen_checkpoint(args.checkpoint, args.out, args.stage, args.factor, args.noise, args.seed)}")


if __name__ == "__main__":
    main()
