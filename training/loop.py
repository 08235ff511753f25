"""What every training run shares: its folder, checkpoints (atomic, resumable), history and curves.

A run folder holds ``last.pt`` (model, optimiser, step, history, config, and the running weight average
of a run that keeps one), ``curves.png`` and ``metrics.json``; such a run also writes ``average.pt``, a
checkpoint whose model is the averaged weights (:class:`WeightAverage`). Starting a run whose folder has
a ``last.pt`` of the same config resumes it; a different config refuses (a resumed run must be the run
that was started).
"""

from __future__ import annotations

import json
import os
from collections.abc import Collection
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from torch import nn

History = dict[str, list[tuple[int, float]]]

#: Fields that may change between a run and its resumption (how long and how often, not what).
RESUMABLE = ("steps", "eval_every", "checkpoint_every", "out", "name")


@dataclass
class Checkpoint:
    kind: str
    config: dict[str, Any]
    model: dict[str, Any]
    optim: dict[str, Any] | None = None
    step: int = 0
    history: History = field(default_factory=dict)
    #: The running weight average (WeightAverage.state) of a run that keeps one.
    average: dict[str, Any] | None = None

    def save(self, path: Path) -> Path:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
        torch.save({"kind": self.kind, "config": self.config, "model": self.model, "optim": self.optim,
                    "step": self.step, "history": self.history, "average": self.average,
                    "torch": str(torch.__version__)}, tmp)
        os.replace(tmp, path)
        return path


def load_checkpoint(path: str | Path, kind: str | None = None) -> Checkpoint:
    """A checkpoint written by :meth:`Checkpoint.save` (weights only: no pickled code is run)."""
    d = torch.load(Path(path), map_location="cpu", weights_only=True)
    if kind is not None and d.get("kind") != kind:
        raise ValueError(f"{path}: a {d.get('kind')!r} checkpoint, expected {kind!r}")
    return Checkpoint(d["kind"], d["config"], d["model"], d.get("optim"), int(d.get("step", 0)),
                      {k: [(int(s), float(v)) for s, v in pts] for k, pts in (d.get("history") or {}).items()},
                      d.get("average"))


class WeightAverage:
    """The uniform average of some parameters over the steps after ``start`` (a tail average, as SWA takes
    at a constant learning rate): one short stage's last weights move with its last few batches, and
    between seeds that moved 3-finger Top1 by 13-17 points (docs/design-notes.md, "Known gaps").

    ``update(step)`` after each optimiser step; ``weights(model)`` is the model's state with the averaged
    parameters in place (their current values until the first averaged step). The parameters are few
    tensors (one stage's modules), so the loop over them is per step, not per candidate."""

    def __init__(self, params: dict[str, torch.Tensor], start: int) -> None:
        self.params = params
        self.start = start
        self.count = 0
        self.mean = {k: p.detach().clone() for k, p in params.items()}

    def update(self, step: int) -> None:
        if step <= self.start:
            return
        self.count += 1
        with torch.no_grad():
            for k, p in self.params.items():
                self.mean[k].add_(p.detach() - self.mean[k], alpha=1.0 / self.count)

    def weights(self, model: nn.Module) -> dict[str, Any]:
        state = model.state_dict()
        if self.count:
            state.update({k: v.clone() for k, v in self.mean.items()})
        return state

    def state(self) -> dict[str, Any]:
        return {"start": self.start, "count": self.count, "mean": self.mean}

    def load(self, state: dict[str, Any] | None, where: str | Path) -> None:
        """Continue a resumed run's average; a checkpoint without one is refused (it is another run)."""
        if state is None or set(state["mean"]) != set(self.mean):
            raise ValueError(f"{where} holds no weight average of these parameters")
        if int(state["start"]) != self.start:
            raise ValueError(f"{where} averages the weights from step {int(state['start'])}, this run from step "
                             f"{self.start}: resume it with the steps and average window it was started with")
        self.count = int(state["count"])
        self.mean = {k: v.clone() for k, v in state["mean"].items()}


def _without(d: dict[str, Any], keys: tuple[str, ...]) -> dict[str, Any]:
    """d without the dotted ``keys`` (``model.masks`` removes d["model"]["masks"])."""
    out = dict(d)
    for key in keys:
        head, _, rest = key.partition(".")
        if rest and isinstance(out.get(head), dict):
            out[head] = _without(out[head], (rest,))
        elif not rest:
            out.pop(head, None)
    return out


def _non_null(d: dict[str, Any]) -> dict[str, Any]:
    """d without its null values, at every depth: an optional field added after a run started is null in
    the config that resumes it and absent from the run's checkpoint, and both mean "off"."""
    return {k: _non_null(v) if isinstance(v, dict) else v for k, v in d.items() if v is not None}


def same_run(a: dict[str, Any], b: dict[str, Any], inert: tuple[str, ...] = ()) -> bool:
    """Whether two configurations train the same run: equal but for RESUMABLE and ``inert`` (dotted) keys,
    and for null fields the other lacks."""
    return _non_null(_without(a, RESUMABLE + inert)) == _non_null(_without(b, RESUMABLE + inert))


def load_weights(model: nn.Module, state: dict[str, Any], where: str | Path,
                 missing_ok: Collection[str] = ()) -> None:
    """Load ``state`` into model; it may lack only the parameters named in ``missing_ok`` (they keep their
    fresh values) and may hold nothing the model does not have."""
    missing, unexpected = model.load_state_dict(state, strict=False)
    foreign = [k for k in missing if k not in missing_ok]
    if unexpected or foreign:
        raise ValueError(f"{where} does not fit this model: missing {foreign}, unexpected {unexpected}")


def resume(out: Path, kind: str, config: dict[str, Any], model: nn.Module,
           optim: torch.optim.Optimizer, inert: tuple[str, ...] = (),
           missing_ok: Collection[str] = (), average: WeightAverage | None = None) -> tuple[int, History]:
    """Load ``out/last.pt`` into model and optimiser (and ``average``) if it is this run's; (0, {}) when
    there is none. inert : dotted config keys that this run does not use (a checkpoint may differ in them,
    or lack them); missing_ok : names of parameters this run does not train, which such a checkpoint may
    lack."""
    path = out / "last.pt"
    if not path.is_file():
        return 0, {}
    ck = load_checkpoint(path, kind)
    if not same_run(ck.config, config, inert):
        raise ValueError(f"{path} belongs to another configuration; use another out folder or delete it")
    load_weights(model, ck.model, path, missing_ok)
    if ck.optim is not None:
        optim.load_state_dict(ck.optim)
    if average is not None:
        average.load(ck.average, path)
    return ck.step, ck.history


def record(history: History, key: str, step: int, value: float) -> None:
    history.setdefault(key, []).append((step, float(value)))


def plot_curves(history: History, path: Path, title: str) -> Path | None:
    """Loss curves (log scale where positive) as a PNG; None when matplotlib is missing."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    fig, ax = plt.subplots(figsize=(7, 4))
    for key, pts in sorted(history.items()):
        if pts:
            s, v = zip(*pts, strict=True)
            ax.plot(s, v, label=key, marker="." if len(pts) < 50 else None)
    if all(v > 0 for pts in history.values() for _, v in pts) and history:
        ax.set_yscale("log")
    ax.set_xlabel("step")
    ax.set_title(title)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def write_metrics(out: Path, metrics: dict[str, Any]) -> Path:
    path = out / "metrics.json"
    path.write_text(json.dumps(metrics, indent=2) + "\n")
    return path
