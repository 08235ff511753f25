"""A PSSN for more fingers grown from a trained one: its stages kept, each added stage started as a copy of the
stage before it that does not look at the added member.

Stage s (2..N) scores extensions of sets of m = s - 1 points; its set term is W_set [f_1; ..; f_m] and its
geometry term W_geo [g_1; ..; g_m], one block of columns per member (:class:`training.models.pssn.SetStage`,
:func:`training.models.pssn.set_geometry`). A stage s + 1 made from stage s with the same weights and zero
columns for member m + 1 scores the set (p_1 .. p_m, p_{m+1}) extended by a candidate c exactly as stage s scores
(p_1 .. p_m) extended by c: it picks the next contact the way the trained stage picked the last one, and its
masks (the larger set's geometry) apply on top. The 4- and 5-finger chains trained from scratch on their own
sparse labels lost the labelled pairs in their first stages (docs/RESULTS.md "Label recall"); the 3-finger
network grown this way keeps its first three stages as they are::

    python -m training.grow runs/recovered/pssn-3.pt runs/grown-4.pt --fingers 4
    unigrasp train pssn --config pssn-4 --stage 4 --init runs/grown-4.pt ...   (stages 1-3 frozen)

``--first S`` rebuilds stages S..N from stage S - 1 of a checkpoint that already has N fingers (e.g. the
5-finger stage 5 from its trained stage 4). ``--unseen first`` makes each added stage look at the set's last
members instead of its first (measured lower: docs/RESULTS.md "PSSN accuracy", session 24).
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
#: Parameters of a set stage whose columns are laid out per member of the set (one block each).
PER_MEMBER = ("w_set.weight", "w_geo.weight")
#: Which member of its sets a made stage does not look at (grow_state).
UNSEEN = ("last", "first")


def grow_state(state: dict[str, torch.Tensor], cfg: PSSNConfig, fingers: int, first: int | None = None,
               unseen: str = "last") -> tuple[dict[str, torch.Tensor], PSSNConfig]:
    """The state dict and config of ``cfg``'s network grown to ``fingers``: stages ``first`` .. ``fingers``
    (default: the new ones, n + 1 ..) each made from the stage before it (:mod:`training.grow`). ``unseen``:
    the member of its sets a made stage does not look at, "last" (it scores (p_1 .. p_m) + c as its source
    does) or "first" (it scores (p_2 .. p_{m+1}) + c as its source scores (p_1 .. p_m) + c)."""
    if unseen not in UNSEEN:
        raise ValueError(f"unseen must be one of {', '.join(UNSEEN)}, got {unseen!r}")
    n = cfg.n_fingers
    first = n + 1 if first is None else first
    if fingers < max(n, 3):
        raise ValueError(f"fingers must be at least the network's {n} and 3, got {fingers}")
    if not 3 <= first <= fingers or first > n + 1:
        raise ValueError(f"first must be in 3..{min(n + 1, fingers)} (a stage after the pair stage), got {first}")
    if cfg.set_shape:
        raise ValueError("a network whose last stage sees the set's shape (set_shape) cannot be grown")
    widths = None if cfg.stage_hidden is None else list(cfg.stage_hidden)
    out = {k: v for k, v in state.items()
           if not (k.startswith("stages.") and int(k.split(".")[1]) + 2 >= first)}
    for s in range(first, fingers + 1):
        src, dst = f"stages.{s - 3}.", f"stages.{s - 2}."
        m = s - 2  # members of the sets stage s - 1 extends
        for key, w in out.copy().items():
            if not key.startswith(src):
                continue
            name = key[len(src):]
            w = w.clone()
            if name in PER_MEMBER:
                if w.shape[1] % m:
                    raise ValueError(f"{key}: {tuple(w.shape)} is not {m} blocks of columns")
                zero = torch.zeros(w.shape[0], w.shape[1] // m, dtype=w.dtype)
                w = torch.cat([w, zero] if unseen == "last" else [zero, w], dim=1)
            out[dst + name] = w
        if widths is not None:
            widths[s - 2:s - 1] = [widths[s - 3]]
    ks = list(cfg.ks)[:fingers]
    ks += ks[-1:] * (fingers - len(ks))
    grown = dataclasses.replace(cfg, n_fingers=fingers, ks=ks, stage_hidden=widths)
    return out, grown


def grow_checkpoint(path: Path, out: Path, fingers: int, first: int | None = None, unseen: str = "last") -> Path:
    """Grow the PSSN checkpoint ``path`` to ``fingers`` and save it at ``out`` (its config says how)."""
    ck = load_checkpoint(path, KIND)
    cfg = PSSNConfig(**ck.config["model"])
    state, grown = grow_state(ck.model, cfg, fingers, first, unseen)
    model = dataclasses.asdict(grown)
    config: dict[str, Any] = {**ck.config, "model": {**ck.config["model"], **{k: model[k] for k in (
        "n_fingers", "ks", "stage_hidden")}}, "grown_from": f"{path} ({cfg.n_fingers} -> {fingers} fingers"
        + ("" if first is None else f", stages {first}..{fingers} rebuilt")
        + ("" if unseen == "last" else f", the {unseen} member unseen") + ")"}
    return Checkpoint(KIND, config, state).save(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--fingers", type=int, required=True)
    ap.add_argument("--first", type=int, default=None, help="the first stage made anew (default: the new ones)")
    ap.add_argument("--unseen", choices=UNSEEN, default="last",
                    help="the member a made stage does not look at ('first' measured lower, docs/RESULTS.md)")
    args = ap.parse_args()
    print(f"-> {grow_checkpoint(args.checkpoint, args.out, args.fingers, args.first, args.unseen)}")


if __name__ == "__main__":
    main()
