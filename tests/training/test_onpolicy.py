"""The last stage trained on its own lists (training/onpolicy.py): the oracle's labels of the network's first
sets, the cached last stage against the whole network, and a fine-tune that learns them and resumes."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import trimesh

torch = pytest.importorskip("torch")

from training.config import OnPolicyConfig  # noqa: E402
from training.loop import Checkpoint, load_checkpoint  # noqa: E402
from training.models.config import PSSNConfig  # noqa: E402
from training.models.pssn import PSSN, extension_sets  # noqa: E402
from training.onpolicy import (  # noqa: E402
    _label_one,
    finetune,
    instances,
    last_stage_logits,
    model_inputs,
    prepare,
    ranked_sets,
    sample_path,
)


def _box() -> tuple[np.ndarray, np.ndarray]:
    mesh = trimesh.creation.box(extents=(0.06, 0.05, 0.08))
    mesh.apply_translation([0, 0, -mesh.bounds[0, 2]])
    pts, face = trimesh.sample.sample_surface_even(mesh, 512, seed=0)
    return np.asarray(pts), mesh.face_normals[face]


@pytest.fixture(scope="module")
def network(tmp_path_factory: pytest.TempPathFactory) -> tuple[PSSN, Path]:
    torch.manual_seed(0)
    cfg = PSSNConfig(n_fingers=3, ks=[32], normals_input=True, set_geometry=True, masks="recall")
    model = PSSN(cfg).eval()
    path = tmp_path_factory.mktemp("net") / "pssn.pt"
    Checkpoint("pssn", {"model": dataclasses.asdict(cfg)}, model.state_dict()).save(path)
    return model, path


@pytest.fixture(scope="module")
def two(tmp_path_factory: pytest.TempPathFactory) -> tuple[PSSN, Path]:
    """A 2-finger network: its last stage is stage 2, over the stage-1 points (no earlier sets)."""
    torch.manual_seed(1)
    cfg = PSSNConfig(n_fingers=2, ks=[128, 64], normals_input=True, set_geometry=True, masks="recall")
    model = PSSN(cfg).eval()
    path = tmp_path_factory.mktemp("net2") / "pssn-2.pt"
    Checkpoint("pssn", {"model": dataclasses.asdict(cfg)}, model.state_dict()).save(path)
    return model, path


@pytest.fixture(scope="module")
def grown(network: tuple[PSSN, Path], tmp_path_factory: pytest.TempPathFactory) -> tuple[PSSN, Path]:
    """The 3-finger network grown to 4 fingers (training/grow.py), as the shipped 4-finger one is made."""
    from training.grow import grow_state

    model, _ = network
    state, cfg = grow_state(model.state_dict(), model.cfg, 4)
    four = PSSN(cfg).eval()
    four.load_state_dict(state)
    path = tmp_path_factory.mktemp("net4") / "pssn-4.pt"
    Checkpoint("pssn", {"model": dataclasses.asdict(cfg)}, four.state_dict()).save(path)
    return four, path


def _labelled(model: PSSN, root: Path, name: str, hand: str, seed: int) -> Path:
    """A labels file as ``label`` writes it, with drawn verdicts over the network's first 12 sets."""
    pts, nrm = _box()
    feature = np.random.default_rng(seed).normal(size=768).astype(np.float32)
    sets = ranked_sets(model, pts, nrm, feature)[:12]
    valid = np.random.default_rng(seed).random(len(sets)) < 0.4
    valid[:2] = [False, True]  # both kinds, whatever the draw
    path = root / "labels" / f"{name}.npz"
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, points=pts.astype(np.float32), normals=nrm.astype(np.float32), feature=feature, sets=sets,
             valid=valid, hand=hand)
    return path


@pytest.mark.parametrize("fingers", [2, 3, 4])
def test_the_cached_last_stage_gives_the_networks_logits_and_finds_the_checked_sets(
        fingers: int, request: pytest.FixtureRequest, tmp_path: Path) -> None:
    model, _ = request.getfixturevalue({2: "two", 3: "network", 4: "grown"}[fingers])
    assert model.cfg.n_fingers == fingers
    path = _labelled(model, tmp_path, "a", "allegro-3f", 0)
    sample, logits = prepare(model, path)
    assert sample is not None and logits is not None
    again = last_stage_logits(model, [sample])[0]
    assert torch.allclose(again[sample.ok], logits[sample.ok], atol=1e-5)
    d = np.load(path)
    pts, centres, hand, nrm = model_inputs(model, d["points"], d["normals"], d["feature"])
    with torch.no_grad():
        out = model(pts, centres, hand, normals=nrm)
    grid = extension_sets(out["s1"], out[f"prev{fingers}"])[0].reshape(-1, fingers)
    found = np.sort(grid[sample.pos].numpy(), axis=1)
    assert len(sample.pos) == len(d["sets"])  # every checked set is an unmasked entry of the list
    assert np.array_equal(found, np.sort(d["sets"], axis=1))  # ... at the entry found for it
    assert sample.y.tolist() == d["valid"].astype(float).tolist()
    assert bool(sample.ok[sample.pos].all())


def test_a_list_whose_checked_sets_agree_teaches_nothing(network: tuple[PSSN, Path], tmp_path: Path) -> None:
    model, _ = network
    path = _labelled(model, tmp_path, "a", "allegro-3f", 0)
    d = dict(np.load(path))
    for verdict in (True, False):
        d["valid"] = np.full(len(d["sets"]), verdict)
        np.savez(path, **d)
        assert prepare(model, path) == (None, None)


def test_the_fine_tune_learns_the_verdicts_leaves_the_earlier_stages_and_resumes(
        network: tuple[PSSN, Path], tmp_path: Path) -> None:
    model, init = network
    for i, hand in enumerate(("allegro-3f", "jaco-3f", "proc_00001")):
        _labelled(model, tmp_path, f"s{i}", hand, i)
    cfg = OnPolicyConfig(name="t", out=str(tmp_path), init=str(init), steps=40, batch=3, lr=1e-2, negatives=16,
                         average_last=10, checkpoint_every=20)
    m = finetune(cfg, progress=False)
    assert m["samples"] == 3 and m["step"] == 40 and m["averaged_steps"] == 10
    ck = load_checkpoint(tmp_path / "last.pt", "pssn")
    losses = [v for _, v in ck.history["rank"]]
    assert np.mean(losses[-10:]) < np.mean(losses[:10])
    avg = load_checkpoint(tmp_path / "average.pt", "pssn")
    start = model.state_dict()
    changed = {k for k, v in avg.model.items() if not torch.equal(v, start[k])}
    assert changed and all(k.startswith("stages.1.") for k in changed)  # only the last stage trains
    again = finetune(dataclasses.replace(cfg), progress=False)  # done: resumes at its last step, trains nothing
    assert again["step"] == 40
    assert load_checkpoint(tmp_path / "last.pt", "pssn").history["rank"] == ck.history["rank"]


def test_the_procedural_grippers_are_the_streams_with_the_networks_finger_count() -> None:
    from training.data.hands import procedural_fingers
    from training.onpolicy import procedural_grippers

    four = procedural_grippers(3, 4, stream=100)  # the many-finger family
    assert len(four) == 3 and all(g.startswith("proc100_") and procedural_fingers(g) == 4 for g in four)
    three = procedural_grippers(3, 3)
    assert len(three) == 3 and all(g.startswith("proc_") and procedural_fingers(g) == 3 for g in three)
    cfg = OnPolicyConfig(name="t", out="unused", init="unused", n_fingers=4, objects=2, scales=[1, 2],
                         hands=["allegro"], procedural=3, procedural_stream=100)
    tasks = instances(cfg)
    assert [t[2] for t in tasks if t[2] != "allegro"] and {t[2] for t in tasks if t[2] != "allegro"} <= set(four)
    assert sum(t[2] == "allegro" for t in tasks) == 4


def test_labels_are_the_oracles_verdicts_on_the_networks_first_sets(network: tuple[PSSN, Path],
                                                                     tmp_path: Path) -> None:
    from training.data.generate import TABLE
    from training.data.hands import load_dataset_hand
    from unigrasp.grasp.oracle import Cloud, validate

    _, init = network
    cfg = OnPolicyConfig(name="t", out=str(tmp_path), init=str(init), autoencoder=None, objects=1, scales=[1],
                         hands=["allegro-3f"], procedural=0, top=6, workers=1)
    (task,) = instances(cfg)
    assert task[1] == 1 and task[2] == "allegro-3f"
    path, err = _label_one((dataclasses.asdict(cfg), task))
    assert err is None and Path(path) == sample_path(cfg, *task)
    d = np.load(path)
    assert d["sets"].shape == (6, 3)
    hand = load_dataset_hand("allegro-3f")
    again = validate(hand, Cloud(d["points"].astype(np.float64), d["normals"].astype(np.float64)), d["sets"],
                     support_plane=TABLE, seed=0).valid
    assert again.tolist() == d["valid"].tolist()
    stamp = Path(path).stat().st_mtime_ns
    assert _label_one((dataclasses.asdict(cfg), task))[1] is None and Path(path).stat().st_mtime_ns == stamp
