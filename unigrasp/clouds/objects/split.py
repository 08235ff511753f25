"""The fixed train/test split of objects: 80 % / 20 % by object id, never by instance.

All 5 scales of an object fall on the same side, so no test object is seen at another scale in training.
The split is drawn once per group (the Bullet objects, then each procedural kind) by a seeded
permutation, committed as ``unigrasp/clouds/objects/split.json`` (package data) and read from that file at run time;
a test checks that the file is what :func:`make_split` produces. Broken objects stay in the split (it
depends on ids only) and are skipped when instances are made.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Literal

import numpy as np

from unigrasp.clouds.objects.bullet import bullet_ids
from unigrasp.clouds.objects.procedural import KINDS, procedural_ids
from unigrasp.constants import OBJECT_SEED

Split = Literal["train", "test"]

TEST_FRACTION = 0.2

#: The committed split, at the repository root.
SPLIT_PATH = Path(__file__).with_name("split.json")  # package data


def object_groups() -> dict[str, list[str]]:
    """Object ids by group: 'bullet', then 'proc_<kind>' for every procedural kind."""
    groups = {"bullet": bullet_ids()}
    proc = procedural_ids()
    for kind in KINDS:
        groups[f"proc_{kind}"] = [i for i in proc if i.startswith(f"proc_{kind}_")]
    return groups


def make_split(seed: int = OBJECT_SEED, test_fraction: float = TEST_FRACTION) -> dict[str, object]:
    """The split as the JSON document that is committed: seed, test_fraction, train and test id lists (sorted)."""
    if not 0 < test_fraction < 1:
        raise ValueError(f"test_fraction must be in (0, 1), got {test_fraction}")
    rng = np.random.default_rng(seed)
    train: list[str] = []
    test: list[str] = []
    for ids in object_groups().values():
        order = rng.permutation(len(ids))
        n_test = round(test_fraction * len(ids))
        test += [ids[i] for i in order[:n_test]]
        train += [ids[i] for i in order[n_test:]]
    return {"seed": seed, "test_fraction": test_fraction, "train": sorted(train), "test": sorted(test)}


def write_split(path: Path = SPLIT_PATH) -> None:
    """Write make_split() to path (only to regenerate the committed file)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(make_split(), indent=1) + "\n")


def load_split(split: Split, path: Path = SPLIT_PATH) -> list[str]:
    """The object ids of one side of the committed split."""
    if split not in ("train", "test"):
        raise ValueError(f"split must be 'train' or 'test', got {split!r}")
    if not path.is_file():
        raise FileNotFoundError(f"the object split {path} is missing; regenerate it with write_split()")
    doc = json.loads(path.read_text())
    return list(doc[split])


if __name__ == "__main__":
    write_split()
