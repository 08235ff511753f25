"""Shard schema, atomic writes, and the checks that find corrupt, partial and stale shards."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from training.data.samples import SampleRef, index_samples, load_sample
from training.data.shards import SCHEMA_VERSION, read_shard, shard_problem, stale_temporaries, write_shard


def _tree():
    return {"name": "x@1", "n": 3, "hands": ["a", "b"], "points": np.arange(3000, dtype=np.float32).reshape(-1, 3),
            "g": {"rows": np.array([1, 2], np.int32), "mu": 0.5}}


def test_roundtrip_gives_numpy_arrays(tmp_path):
    p = write_shard(tmp_path / "s.h5", "instance", "k1", _tree())
    t = read_shard(p)
    assert t["schema_version"] == SCHEMA_VERSION and t["kind"] == "instance" and t["complete"] is True
    assert t["hands"] == ["a", "b"] and t["n"] == 3 and t["g"]["mu"] == 0.5
    assert isinstance(t["points"], np.ndarray) and t["points"].dtype == np.float32
    np.testing.assert_array_equal(t["points"], _tree()["points"])
    with h5py.File(p) as f:  # no pickled / object data anywhere
        f.visititems(lambda _n, o: None if not isinstance(o, h5py.Dataset) else (
            None if o.dtype.kind in "fiub" else (_ for _ in ()).throw(AssertionError(o.dtype))))
    assert stale_temporaries(tmp_path) == []


def test_problems_are_found(tmp_path):
    p = write_shard(tmp_path / "s.h5", "pair", "k1", _tree())
    assert shard_problem(p, "pair", "k1", {"name": "x@1"}) is None
    assert shard_problem(tmp_path / "nope.h5", "pair", "k1") == "missing"
    assert shard_problem(p, "instance", "k1").startswith("kind")
    assert shard_problem(p, "pair", "k2") == "made with another configuration"
    assert shard_problem(p, "pair", "k1", {"name": "y@1"}).startswith("name")
    with h5py.File(p, "a") as f:
        f.attrs["schema_version"] = SCHEMA_VERSION + 1
    assert shard_problem(p, "pair", "k1").startswith("schema version")
    p2 = write_shard(tmp_path / "t.h5", "pair", "k1", _tree())
    with h5py.File(p2, "a") as f:
        f.attrs["complete"] = False
    assert shard_problem(p2, "pair", "k1") == "incomplete"
    p3 = write_shard(tmp_path / "u.h5", "pair", "k1", _tree())
    data = p3.read_bytes()
    p3.write_bytes(data[: len(data) // 2])  # truncated, as by a full disk or a killed copy
    assert shard_problem(p3, "pair", "k1").startswith("unreadable")
    p3.write_bytes(b"\0" * 100)
    assert shard_problem(p3, "pair", "k1").startswith("unreadable")


def test_a_failed_write_leaves_nothing(tmp_path):
    bad = {"x": object()}
    try:
        write_shard(tmp_path / "s.h5", "pair", "k", bad)
    except TypeError:
        pass
    else:
        raise AssertionError("an object must not be stored")
    assert list(tmp_path.iterdir()) == []


def test_schema_1_is_refused_with_what_to_do(tmp_path):
    """A dataset written before schema 2 fails on read, naming its version and the rebuild; the build redoes it."""
    assert SCHEMA_VERSION == 2
    inst = write_shard(tmp_path / "instances" / "train" / "o@1.h5", "instance", "k",
                       {"points": np.zeros((8, 3), np.float32), "normals": np.zeros((8, 3), np.float32)})
    pair = write_shard(tmp_path / "pairs" / "train" / "o@1" / "g000.h5", "pair", "k",
                       {"hands": ["h"], "h": {"k": 2, "stage1_points": np.ones(8, np.uint8),
                                              "stage2_pairs": np.array([[0, 1]], np.int32)}})
    assert len(index_samples(tmp_path, "train")) == 1  # schema 2 reads
    for p in (pair, inst):
        with h5py.File(p, "a") as f:
            f.attrs["schema_version"] = 1
    assert shard_problem(pair, "pair", "k") == "schema version 1 != 2"  # so `dataset build` recomputes it
    with pytest.raises(ValueError, match=r"schema version 1.*version 2 only.*Rebuild.*unigrasp dataset build"):
        index_samples(tmp_path, "train")
    with pytest.raises(ValueError, match=r"schema version 1.*Rebuild"):
        load_sample(SampleRef(str(pair), "h", str(inst), "o@1", 2))


def test_pad_kinds_reads_each_rows_stored_kind(tmp_path):
    """valid/rows names the candidate rows stored, in pick order (not sorted); a row not stored has no kind."""
    from training.data.samples import pad_kinds

    with h5py.File(tmp_path / "p.h5", "w") as f:
        g = f.create_group("h")
        g.create_dataset("valid/rows", data=np.array([9, 2, 5], np.int32))
        g.create_dataset("valid/pad", data=np.array([1, 2, 0], np.uint8))
        assert pad_kinds(g, np.array([2, 5, 7, 9, 0])).tolist() == [2, 0, -1, 1, -1]
        assert pad_kinds(f.create_group("empty"), np.array([3])).tolist() == [-1]
        e = f.create_group("none_stored")
        e.create_dataset("valid/rows", data=np.zeros(0, np.int32))
        e.create_dataset("valid/pad", data=np.zeros(0, np.uint8))
        assert pad_kinds(e, np.array([0, 4])).tolist() == [-1, -1]
