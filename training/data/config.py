"""The dataset configuration: one dataclass, loaded from YAML; CLI flags override single fields.

The hand lists live in the YAML files (``training/data/configs/{tiny,cpu,full}.yaml``, package data, named
by their stem: ``--config cpu``), not here.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from unigrasp.constants import CONTACT_TOL_M, OBJECT_SCALES_M


@dataclass
class DatasetConfig:
    """Everything that decides what a build computes (and so which shards are reusable).

    Sizes: ``train_objects`` / ``test_objects`` evenly spaced ids of each side of the committed split (None = all),
    each moved ``object_phase`` places along its side (a second build on other objects), x ``scales`` (indices into
    OBJECT_SCALES_M) instances; every train instance gets every ``train_hands`` hand plus
    ``procedural_per_instance`` of the ``procedural_count`` procedural grippers (rotating, so each gripper sees
    about the same number of instances; None = all of them), of those with ``procedural_fingers`` fingers when given
    (a build for one chain: ``[3]``); every test instance gets ``held_out_hands`` (and ``train_hands`` when
    ``test_with_train_hands``).
    Per (instance, hand) the oracle checks ``checks_per_pair`` candidates that pass the tip-distance
    filter, keeps at most ``valid_cap`` valid sets (spread out), and audits ``audit_per_pair`` unchecked
    ones to measure how well the 5 mm relaxation agrees with the oracle. Per (instance, hand) up to
    ``proposals_per_pair`` of the hand's own tip-shaped sets (:func:`unigrasp.grasp.proposals.propose`)
    join the instance's heuristic sets (matched against ``proposal_configs`` of the hand's configurations),
    and up to ``proposal_check_share`` of the oracle's checks go to them; for 3 to 5 fingers so do the sets of
    ``sweeps_per_pair`` closing sweeps (:func:`unigrasp.grasp.closing.closing_sets`, 2048 poses each).
    """

    name: str
    out: str
    seed: int = 0
    train_objects: int | None = None
    test_objects: int | None = None
    object_phase: int = 0
    scales: list[int] = field(default_factory=lambda: list(range(len(OBJECT_SCALES_M))))
    train_hands: list[str] = field(default_factory=list)
    held_out_hands: list[str] = field(default_factory=list)
    procedural_count: int = 0
    procedural_stream: int = 0
    procedural_per_instance: int | None = None
    procedural_fingers: list[int] | None = None
    test_with_train_hands: bool = True
    max_pairs: int = 20_000
    max_triplets: int = 20_000
    checks_per_pair: int = 128
    valid_cap: int = 128
    audit_per_pair: int = 16
    proposals_per_pair: int = 256
    proposal_check_share: float = 0.5
    proposal_configs: int = 96
    sweeps_per_pair: int = 1
    hands_per_unit: int = 4
    range_samples: int = 2000
    range_margin_m: float = 2 * CONTACT_TOL_M
    relax_tol_m: float = CONTACT_TOL_M
    oracle_batch: int = 256
    workers: int | None = None
    address: str | None = None

    def __post_init__(self) -> None:
        if not self.name or not self.out:
            raise ValueError("a dataset config needs a name and an out folder")
        bad = [s for s in self.scales if not 0 <= s < len(OBJECT_SCALES_M)]
        if bad or not self.scales:
            raise ValueError(f"scales must be indices in 0..{len(OBJECT_SCALES_M) - 1}, got {self.scales}")
        for f in ("checks_per_pair", "valid_cap", "hands_per_unit", "max_pairs", "max_triplets", "oracle_batch",
                  "range_samples", "proposal_configs", "sweeps_per_pair"):
            if getattr(self, f) < 1:
                raise ValueError(f"{f} must be positive, got {getattr(self, f)}")
        if self.object_phase < 0:
            raise ValueError(f"object_phase must be >= 0, got {self.object_phase}")
        if self.audit_per_pair < 0 or self.procedural_count < 0 or self.proposals_per_pair < 0:
            raise ValueError("audit_per_pair, procedural_count and proposals_per_pair must be >= 0")
        if not 0.0 <= self.proposal_check_share <= 1.0:
            raise ValueError(f"proposal_check_share must be in [0, 1], got {self.proposal_check_share}")
        if self.workers is not None and self.workers < 0:
            raise ValueError(f"workers must be >= 0 (0 = serial, no Ray), got {self.workers}")
        if self.procedural_fingers is not None and not self.procedural_fingers:
            raise ValueError("procedural_fingers must name at least one finger count (or be left out: all)")
        dup = set(self.train_hands) & set(self.held_out_hands)
        if dup:
            raise ValueError(f"hands both trained on and held out: {sorted(dup)}")

    def identity(self) -> dict[str, Any]:
        """The fields that decide shard contents (not where or how fast they are computed)."""
        d = dataclasses.asdict(self)
        for f in ("name", "out", "workers", "address"):
            d.pop(f)
        return d


def _coerce(cfg_field: dataclasses.Field[Any], text: str) -> Any:
    """A CLI ``key=value`` string as the field's type (YAML parsing: 12, 0.5, null, [1, 2], true)."""
    value = yaml.safe_load(text)
    if value is None:
        return None
    kind = str(cfg_field.type)
    if kind.startswith("float"):
        return float(value)
    if kind.startswith("str"):
        return str(value)
    return value


#: The shipped configurations (package data).
CONFIG_DIR = Path(__file__).with_name("configs")


def find_config(name_or_path: str | Path, folder: Path, what: str) -> Path:
    """A YAML file by path, or a shipped one of ``folder`` by its stem."""
    path = Path(name_or_path)
    if path.is_file():
        return path
    shipped = folder / f"{name_or_path}.yaml"
    if shipped.is_file():
        return shipped
    names = sorted(p.stem for p in folder.glob("*.yaml"))
    raise ValueError(f"no {what} config {str(name_or_path)!r}: give a YAML file or one of {names}")


def config_path(name_or_path: str | Path) -> Path:
    """A shipped dataset config by name (``tiny``, ``cpu``, ``full``) or any YAML file by path."""
    return find_config(name_or_path, CONFIG_DIR, "dataset")


def load_config(path: str | Path, overrides: dict[str, str] | None = None) -> DatasetConfig:
    """The config in a YAML file (or a shipped one by name), with ``overrides`` (field name -> value text)."""
    path = config_path(path)
    data = yaml.safe_load(path.read_text()) or {}
    if not isinstance(data, dict):
        raise ValueError(f"{path}: a dataset config is a YAML mapping")
    fields = {f.name: f for f in dataclasses.fields(DatasetConfig)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ValueError(f"{path}: unknown config fields {unknown}; known: {sorted(fields)}")
    for key, text in (overrides or {}).items():
        if key not in fields:
            raise ValueError(f"unknown config field {key!r}; known: {sorted(fields)}")
        data[key] = _coerce(fields[key], text)
    return DatasetConfig(**data)
