"""Training configurations: dataclasses loaded from YAML; ``--set key=value`` overrides one field
(``model.hidden=32`` reaches into the nested model config).

Shipped configs live in ``training/configs/`` (package data) and are named by their stem
(``--config autoencoder-tiny``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import yaml

from training.data.config import find_config
from training.models.config import AutoencoderConfig, PSSNConfig


@dataclass
class AutoencoderTrainConfig:
    """The gripper autoencoder on ``grippers`` procedural grippers x ``configurations`` each (paper: 2000 x
    10); ``held_out`` of the grippers (by gripper, never by configuration) are the held-out split."""

    name: str
    out: str
    grippers: int = 2000
    gripper_stream: int = 0
    configurations: int = 10
    held_out: float = 0.1
    seed: int = 0
    steps: int = 20_000
    batch: int = 16
    lr: float = 1e-3
    eval_every: int = 500
    checkpoint_every: int = 500
    model: AutoencoderConfig = field(default_factory=AutoencoderConfig)


@dataclass
class PSSNTrainConfig:
    """PSSN for ``model.n_fingers`` contacts, trained stage by stage (``stage``: which one now; the
    earlier stages come frozen from ``init``). lrs : Adam learning rate per stage (the original: 5e-5,
    5e-5, 1e-3, then stage 3's for 4 and 5); lr_normals : the normal head's (2e-3); batch : (object, hand)
    samples per step (the original: one object x 3 hands)."""

    name: str
    out: str
    dataset: str  # a dataset folder, or several separated by commas (their samples together)
    autoencoder: str | None = None  # checkpoint whose encoder gives the hand features (None: zeros, tests)
    init: str | None = None  # checkpoint of the earlier stages
    stage: int = 1
    split: str = "train"
    seed: int = 0
    steps: int = 10_000
    batch: int = 3
    lrs: list[float] = field(default_factory=lambda: [5e-5, 5e-5, 1e-3, 1e-3, 1e-3])
    lr_normals: float = 2e-3
    normal_weight: float = 1.0
    #: Positives only from the oracle's own checks: the 5 mm relaxation agrees with the oracle on 85 % of
    #: audited sets (docs/dataset-card.md), under the 95 % the labels must reach.
    verified_only: bool = True
    #: Later stages train on lists that hold the labelled positives: the frozen earlier stages keep them
    #: (training.train_pssn.positive_marks). Off, most stage-2 and 3 lists held none (docs/design-notes.md).
    teacher_forcing: bool = False
    #: With teacher_forcing, the earlier stages keep the parts of at most this many of a sample's positives
    #: of the stage trained (drawn afresh each step; training.train_pssn.forced_subset); null keeps all.
    forced_sets: int | None = None
    #: With teacher_forcing, the earlier stages also keep the parts of at most this many of a sample's
    #: oracle-checked negatives (sets in force closure by the filters that the hand cannot reach or that
    #: collide; drawn afresh each step; training.train_pssn.with_negatives), so that the trained stage's
    #: list holds the failures a serve-time list is full of beside its positives. Needs verified_only.
    forced_negatives: int | None = None
    #: Each sample is turned about the vertical through its centroid by a fresh random angle whenever it is
    #: drawn. The labels stay true (the table is the plane z = 0 and the hand may turn with the object), and
    #: the encoder sees coordinates, so it is not invariant to that turn by itself.
    rotate_z: bool = False
    #: Draws weighted so each catalog hand, and the procedural grippers as one family, is drawn equally
    #: often (with replacement; an epoch is still len(samples) draws). Off, a hand is drawn in proportion to
    #: its samples: the 3-finger procedural grippers are 474 of 812 (labels revision 5).
    balance_hands: bool = False
    #: The positives kept, by the pad kind each verified set was found valid with (valid/pad: 0 the contact
    #: offsets, 1 the pads' distal points, 2 the round tips rolled); null keeps every kind. Needs
    #: verified_only. A set filtered out is a negative of its list, like any set not found valid.
    positive_pads: list[int] | None = None
    #: The trained stage's weights are averaged uniformly over its last this many steps
    #: (training.loop.WeightAverage), and the run writes them as ``average.pt`` beside ``last.pt`` (the
    #: file to export or to start the next stage from). One value serves a whole chain (each stage averages
    #: its own last steps). null keeps no average.
    average_last: int | None = None
    #: Weight of the shape-fit loss of the later stages (:func:`training.train_pssn.fit_loss`): a second
    #: ListNet, over up to ``fit_samples`` entries drawn from each list, whose target is how closely each
    #: set fits the hand's sampled fingertip shapes (unigrasp.grasp.reach.fit_distance: 1 - distance, 0 where
    #: it does not fit), on the hands whose shapes the samples cover (reach.DROP_COVERAGE). It teaches the
    #: network the reach the shape index finds at serve time, over many more sets than the oracle checked.
    #: null: off (as is 0). fit_samples null: 1024.
    fit_weight: float | None = None
    fit_samples: int | None = None
    eval_every: int = 500
    checkpoint_every: int = 500
    model: PSSNConfig = field(default_factory=PSSNConfig)


@dataclass
class OnPolicyConfig:
    """The last stage of the ``n_fingers`` PSSN in ``init`` trained on its own lists (training/onpolicy.py): its
    first ``top`` last-stage sets on ``objects`` training-split objects (drawn with ``object_seed``) at each of
    ``scales``, with each of ``hands`` and one of the first ``procedural`` procedural grippers of that finger
    count (of stream ``procedural_stream``) per instance, checked by the oracle; then ``steps`` steps of
    ``batch`` samples at ``lr``, ListNet over a sample's checked sets and ``negatives`` other sets of its list,
    the weights averaged over the last ``average_last`` steps. ``workers`` label in parallel."""

    name: str
    out: str
    init: str  # the network's checkpoint (every stage; the last one is trained)
    autoencoder: str | None = "models/gripper_encoder.onnx"  # None: zero hand features (tests)
    n_fingers: int = 3
    objects: int = 240
    object_seed: int = 31
    scales: list[int] = field(default_factory=lambda: [1, 2, 3])
    hands: list[str] = field(default_factory=lambda: ["allegro-3f", "jaco-3f", "robotiq-3f"])
    procedural: int = 40
    procedural_stream: int = 0  # 0: the 2- and 3-finger family; 100: the many-finger family (4 and 5)
    top: int = 48
    workers: int = 2
    seed: int = 0
    steps: int = 1500
    batch: int = 8
    lr: float = 2e-4
    negatives: int = 256
    average_last: int = 750
    checkpoint_every: int = 250


C = TypeVar("C")

#: The shipped configurations (package data).
CONFIG_DIR = Path(__file__).with_name("configs")


def config_path(name_or_path: str | Path) -> Path:
    """A shipped training config by name or any YAML file by path."""
    return find_config(name_or_path, CONFIG_DIR, "training")


def _build(cls: type[C], data: dict[str, Any], where: str) -> C:
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ValueError(f"{where}: unknown fields {unknown}; known: {sorted(fields)}")
    kw: dict[str, Any] = {}
    for key, value in data.items():
        sub = fields[key].default_factory if fields[key].default_factory is not dataclasses.MISSING else None
        if isinstance(value, dict) and sub is not None and dataclasses.is_dataclass(sub):
            kw[key] = _build(sub, value, f"{where}.{key}")
        else:
            kw[key] = value
    return cls(**kw)


def _coerce(text: str, current: Any) -> Any:
    """A CLI value as YAML (12, 0.5, null, [1, 2], true), as a float where the field holds a float."""
    value = yaml.safe_load(text)
    if isinstance(current, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if isinstance(current, str) and value is not None and not isinstance(value, str):
        return text
    return value


def load_config(cls: type[C], path: str | Path, overrides: dict[str, str] | None = None) -> C:
    """The ``cls`` config in a YAML file (or a shipped one by name) with ``overrides`` (dotted key -> text)."""
    path = config_path(path)
    data = yaml.safe_load(path.read_text()) or {}
    if not isinstance(data, dict):
        raise ValueError(f"{path}: a training config is a YAML mapping")
    defaults = dataclasses.asdict(_build(cls, data, str(path)))  # type: ignore[call-overload]
    for key, text in (overrides or {}).items():
        *parents, leaf = key.split(".")
        node, current = data, defaults
        for p in parents:
            if not isinstance(current.get(p), dict):
                raise ValueError(f"unknown config field {key!r}")
            node, current = node.setdefault(p, {}), current[p]
        if leaf not in current:
            raise ValueError(f"unknown config field {key!r}; known: {sorted(current)}")
        node[leaf] = _coerce(text, current[leaf])
    return _build(cls, data, str(path))


def config_dict(cfg: Any) -> dict[str, Any]:
    """A config as plain data (for checkpoints and the manifest)."""
    return dataclasses.asdict(cfg)
