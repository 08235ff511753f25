"""The committed object split: what make_split produces, disjoint, 80/20 per group, by object id."""

from __future__ import annotations

import json

import pytest

from unigrasp.clouds.objects.split import SPLIT_PATH, load_split, make_split, object_groups


def test_committed_file_is_what_the_function_makes() -> None:
    assert json.loads(SPLIT_PATH.read_text()) == make_split()


def test_split_is_disjoint_complete_and_80_20_in_every_group() -> None:
    train, test = set(load_split("train")), set(load_split("test"))
    assert not train & test
    groups = object_groups()
    everything = {i for ids in groups.values() for i in ids}
    assert train | test == everything and len(everything) == 1240
    for name, ids in groups.items():
        n_test = len(test & set(ids))
        assert n_test == round(0.2 * len(ids)), name
    assert "bullet_168" in train | test  # broken objects stay in the split; instances skip them


def test_split_depends_on_the_seed_only() -> None:
    assert make_split(0) == make_split(0)
    assert make_split(1)["test"] != make_split(0)["test"]
    with pytest.raises(ValueError, match="split must be"):
        load_split("val")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="test_fraction"):
        make_split(test_fraction=1.5)
