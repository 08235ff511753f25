"""Training end to end on tiny data: the autoencoder through `unigrasp train`, PSSN stages on shards
written in the dataset's schema, configs and their overrides, checkpoints and resume."""

from __future__ import annotations

import json
from pathlib import Path
from typing import cast

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("h5py")

from typer.testing import CliRunner  # noqa: E402

import training.train_pssn as train_mod  # noqa: E402
from training.config import AutoencoderTrainConfig, PSSNTrainConfig, load_config  # noqa: E402
from training.data.pssn_dataset import PSSNDataset  # noqa: E402
from training.data.samples import SampleRef, index_samples, load_sample  # noqa: E402
from training.data.shards import write_shard  # noqa: E402
from training.loop import WeightAverage, load_checkpoint, same_run  # noqa: E402
from training.train_pssn import fit_loss, forced_subset, train_pssn, with_negatives  # noqa: E402
from unigrasp.cli import app  # noqa: E402


def test_unigrasp_train_autoencoder_end_to_end_and_resume(tmp_path: Path) -> None:
    out = tmp_path / "ae"
    r = CliRunner().invoke(app, ["train", "autoencoder", "--config", "autoencoder-tiny", "--out", str(out), "--quiet"])
    assert r.exit_code == 0, r.output
    for f in ("last.pt", "curves.png", "metrics.json", "clouds.npz", "reconstructions.png", "interpolation.png"):
        assert (out / f).is_file(), f
    m = json.loads((out / "metrics.json").read_text())
    ck = load_checkpoint(out / "last.pt", "autoencoder")
    first = ck.history["train"][0][1]
    assert ck.step == 6 and len(ck.history["train"]) == 6 and len(ck.history["held_out"]) == 2
    assert m["train_chamfer"] < first  # a few steps reduce the loss on the training clouds
    assert m["held_out_clouds"] == 3 and m["train_clouds"] == 9  # 4 grippers x 3, one held out
    r = CliRunner().invoke(app, ["train", "autoencoder", "--config", "autoencoder-tiny", "--out", str(out), "--quiet",
                                 "--steps", "8"])
    assert r.exit_code == 0, r.output
    ck2 = load_checkpoint(out / "last.pt", "autoencoder")
    assert ck2.step == 8 and [s for s, _ in ck2.history["train"]] == list(range(1, 9))
    assert ck2.history["train"][:6] == ck.history["train"]  # resumed, not restarted
    r = CliRunner().invoke(app, ["train", "autoencoder", "--config", "autoencoder-tiny", "--out", str(out), "--quiet",
                                 "--set", "lr=0.5"])
    assert r.exit_code != 0 and "another configuration" in str(r.exception or r.output)


def test_config_overrides(tmp_path: Path) -> None:
    cfg = load_config(AutoencoderTrainConfig, "autoencoder-tiny", {"model.n_points": "256", "lr": "1"})
    assert cfg.model.n_points == 256 and cfg.lr == 1.0 and isinstance(cfg.lr, float)
    p = load_config(PSSNTrainConfig, "pssn-3", {"model.ks": "[64]", "stage": "2"})
    assert p.model.ks == [64, 64, 64] and p.stage == 2 and p.model.encoder.npoints == [512, 128, 64, 16, 4]
    with pytest.raises(ValueError, match="unknown config field"):
        load_config(AutoencoderTrainConfig, "autoencoder-tiny", {"model.nope": "1"})
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nout: y\nmodel:\n  n_points: 64\n  widths: [1]\n")
    with pytest.raises(ValueError, match="unknown fields"):
        load_config(AutoencoderTrainConfig, bad)
    with pytest.raises(ValueError, match="no training config"):
        load_config(AutoencoderTrainConfig, "nonexistent")


def _synthetic_dataset(root: Path, L: int = 600, seed: int = 0) -> dict[str, np.ndarray]:
    """One instance and one 3-finger hand in the shard schema the dataset build writes (schema 1)."""
    rng = np.random.default_rng(seed)
    n = rng.normal(size=(L, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    pts = (0.04 * n + [0.0, 0.0, 0.05]).astype(np.float32)  # a 4 cm sphere, outward normals
    pos = rng.choice(L, 40, replace=False)
    trip = np.unique(np.sort(rng.choice(pos, size=(60, 3)), axis=1), axis=0)
    trip = trip[(np.diff(trip, axis=1) > 0).all(1)]
    pairs = np.unique(np.concatenate([trip[:, [0, 1]], trip[:, [1, 2]], trip[:, [0, 2]]]), axis=0)
    s1 = np.zeros(L, np.uint8)
    s1[np.unique(trip)] = 1
    write_shard(root / "instances" / "train" / "obj7@2.h5", "instance", "k",
                {"points": pts, "normals": n.astype(np.float32), "instance_id": "obj7@2", "split": "train"})
    write_shard(root / "pairs" / "train" / "obj7@2" / "g000.h5", "pair", "k",
                {"instance_id": "obj7@2", "hands": ["proc_00001"],
                 "proc_00001": {"k": 3, "stage1_points": s1, "stage2_pairs": pairs.astype(np.int32),
                                "stage3_triplets": trip.astype(np.int32),
                                "valid": {"sets": trip.astype(np.int32)}}})
    # A defective instance, as the build writes it: hands listed, none computed, the reason kept.
    write_shard(root / "pairs" / "train" / "thin9@1" / "g000.h5", "pair", "k",
                {"instance_id": "thin9@1", "hands": ["proc_00001"], "skipped": "too thin"})
    return {"s1": s1, "pairs": pairs, "trip": trip}


def test_samples_read_the_shard_schema(tmp_path: Path) -> None:
    truth = _synthetic_dataset(tmp_path)
    refs = index_samples(tmp_path, "train", 3)
    assert len(refs) == 1 and refs[0].hand == "proc_00001" and refs[0].instance == "obj7@2"
    assert index_samples(tmp_path, "train", 2) == []
    s = load_sample(refs[0])
    assert s.points.shape == (600, 3) and s.normals.shape == (600, 3)
    assert np.array_equal(s.positives[0][:, 0], np.flatnonzero(truth["s1"]))
    assert np.array_equal(s.positives[1], truth["pairs"]) and np.array_equal(s.positives[2], truth["trip"])
    ds = PSSNDataset(tmp_path, "train", 3, [512, 128, 64, 16, 4], lambda name: np.ones(768, np.float32))
    item = ds[0]
    assert [tuple(c.shape) for c in item["centres"]] == [(512,), (128,), (64,), (16,), (4,)]  # type: ignore[union-attr]
    # Turned about the vertical: every pairwise distance, height and normal-to-vertical angle stays, the
    # cloud moves, and the positives (index sets) are the same ones.
    turned = PSSNDataset(tmp_path, "train", 3, [512, 128, 64, 16, 4], lambda name: np.ones(768, np.float32),
                         rotate_z=True, seed=3)
    a, b = ds[0], turned[0]
    pa, pb = np.asarray(a["points"]), np.asarray(b["points"])
    na, nb = np.asarray(a["normals"]), np.asarray(b["normals"])
    assert np.abs(pa - pb).max() > 1e-3
    np.testing.assert_allclose(pb[:, 2], pa[:, 2], atol=1e-6)
    np.testing.assert_allclose(nb[:, 2], na[:, 2], atol=1e-6)
    np.testing.assert_allclose(pb[:, :2].mean(0), pa[:, :2].mean(0), atol=1e-5)
    np.testing.assert_allclose(np.linalg.norm(pb[:50, None] - pb[None, :50], axis=-1),
                               np.linalg.norm(pa[:50, None] - pa[None, :50], axis=-1), atol=1e-5)
    np.testing.assert_allclose(np.einsum("ij,ij->i", pb - pb.mean(0), nb), np.einsum("ij,ij->i", pa - pa.mean(0), na),
                               atol=1e-5)
    pos_a, pos_b = cast(list[torch.Tensor], a["positives"]), cast(list[torch.Tensor], b["positives"])
    assert len(pos_a) == 3 and all(torch.equal(x, y) for x, y in zip(pos_a, pos_b, strict=True))
    assert not np.allclose(np.asarray(turned[0]["points"]), pb, atol=1e-4)  # a fresh angle per draw


def test_several_dataset_folders_give_their_samples_together(tmp_path: Path) -> None:
    _synthetic_dataset(tmp_path / "a")
    _synthetic_dataset(tmp_path / "b")
    one = PSSNDataset(tmp_path / "a", "train", 3, [512, 128], lambda name: np.ones(768, np.float32))
    both = PSSNDataset(f"{tmp_path / 'a'},{tmp_path / 'b'}", "train", 3, [512, 128],
                       lambda name: np.ones(768, np.float32))
    assert len(one) == 1 and len(both) == 2
    assert [Path(r.pair_path).parents[3] for r in both.refs] == [tmp_path / "a", tmp_path / "b"]
    with pytest.raises(ValueError, match="empty dataset folder"):
        PSSNDataset(f"{tmp_path / 'a'},", "train", 3, [512], lambda name: np.ones(768, np.float32))


def test_balanced_draws_give_each_catalog_hand_and_the_procedural_family_one_share(tmp_path: Path) -> None:
    _synthetic_dataset(tmp_path / "data")
    ds = PSSNDataset(tmp_path / "data", "train", 3, [512, 128], lambda name: np.ones(768, np.float32))
    hands = ["proc_00001"] * 6 + ["proc_00002"] * 2 + ["allegro-3f"] * 3 + ["jaco-3f"]
    ds.refs = [SampleRef("p.h5", h, "i.h5", f"obj{i}@0", 3) for i, h in enumerate(hands)]
    w = ds.balanced_weights()
    share = {g: w[[hand.startswith(g) for hand in hands]].sum() for g in ("proc", "allegro-3f", "jaco-3f")}
    np.testing.assert_allclose(list(share.values()), [1 / 3] * 3)
    np.testing.assert_allclose(w[:8], 1 / 24)  # the 8 procedural samples share their family's third
    # and it trains: the weighted sampler draws the same number of samples per epoch
    over = {"dataset": str(tmp_path / "data"), "out": str(tmp_path / "run"), "steps": "2", "batch": "1",
            "verified_only": "false", "balance_hands": "true"}
    assert train_pssn(load_config(PSSNTrainConfig, "pssn-tiny", over), progress=False)["step"] == 2


def test_pssn_stage_by_stage_reduces_the_loss_and_freezes_earlier_stages(tmp_path: Path) -> None:
    _synthetic_dataset(tmp_path / "data")
    over = {"dataset": str(tmp_path / "data"), "out": str(tmp_path / "run"), "steps": "10", "batch": "1",
            "lrs": "[0.003, 0.003, 0.003]", "checkpoint_every": "5",
            "verified_only": "false"}  # the synthetic shard has positives but no oracle flags
    cfg = load_config(PSSNTrainConfig, "pssn-tiny", over)
    m1 = train_pssn(cfg, progress=False)
    ck1 = load_checkpoint(tmp_path / "run" / "stage1" / "last.pt", "pssn")
    rank = [v for _, v in ck1.history["rank"]]
    normal = [v for _, v in ck1.history["normal"]]
    assert m1["step"] == 10 and len(rank) == 10
    assert np.mean(rank[-3:]) < rank[0] and np.mean(normal[-3:]) < normal[0], (rank, normal)
    assert (tmp_path / "run" / "stage1" / "curves.png").is_file()
    cfg2 = load_config(PSSNTrainConfig, "pssn-tiny", {**over, "stage": "2", "steps": "3",
                                                      "init": str(tmp_path / "run" / "stage1" / "last.pt")})
    train_pssn(cfg2, progress=False)
    ck2 = load_checkpoint(tmp_path / "run" / "stage2" / "last.pt", "pssn")
    frozen = [k for k in ck1.model if not k.startswith("stages.")]
    assert all(torch.equal(ck1.model[k], ck2.model[k]) for k in frozen)
    assert all(torch.equal(ck1.model[k], ck2.model[k]) for k in ck1.model if k.startswith("stages.1."))
    with pytest.raises(ValueError, match="needs init"):
        train_pssn(load_config(PSSNTrainConfig, "pssn-tiny", {**over, "stage": "2"}), progress=False)


def test_pssn_later_stage_with_teacher_forcing_and_set_geometry(tmp_path: Path) -> None:
    """A stage with geometry inputs starts from a stage-1 checkpoint without them (its new weights start
    fresh); forcing puts the positives in its lists, so every step has a signal; a checkpoint that lacks
    anything but the trained stage is refused."""
    _synthetic_dataset(tmp_path / "data")
    over = {"dataset": str(tmp_path / "data"), "out": str(tmp_path / "run"), "steps": "4", "batch": "1",
            "lrs": "[0.003, 0.003, 0.003]", "checkpoint_every": "5", "verified_only": "false",
            "model.normals_input": "true"}  # the sphere's true normals reach the masks
    train_pssn(load_config(PSSNTrainConfig, "pssn-tiny", over), progress=False)
    init = str(tmp_path / "run" / "stage1" / "last.pt")
    geo = {**over, "teacher_forcing": "true", "model.set_geometry": "true",
           "model.masks": "recall"}
    # stage 1 does not use the later stages' settings: the same run folder resumes it, nothing retrained
    assert train_pssn(load_config(PSSNTrainConfig, "pssn-tiny", geo), progress=False)["step"] == 4
    assert len(load_checkpoint(init, "pssn").history["rank"]) == 4
    for stage in (2, 3):
        prev = tmp_path / "run" / f"stage{stage - 1}" / "last.pt"
        train_pssn(load_config(PSSNTrainConfig, "pssn-tiny", {**geo, "stage": str(stage), "init": str(prev)}),
                   progress=False)
        ck = load_checkpoint(tmp_path / "run" / f"stage{stage}" / "last.pt", "pssn")
        assert f"stages.{stage - 2}.w_geo.weight" in ck.model
        ranks = [v for _, v in ck.history["rank"]]
        assert len(ranks) == 4 and all(v > 0 for v in ranks), (stage, ranks)  # forced positives: no empty list
    # the shape-fit loss beside the ranking, on a stage that sees its sets' shape (its new weights fresh)
    fit = {**geo, "stage": "3", "init": str(prev), "fit_weight": "1.0", "fit_samples": "256",
           "model.set_shape": "true", "out": str(tmp_path / "f")}
    train_pssn(load_config(PSSNTrainConfig, "pssn-tiny", fit), progress=False)
    ck = load_checkpoint(tmp_path / "f" / "stage3" / "last.pt", "pssn")
    assert "stages.1.w_inner.weight" in ck.model and "stages.0.w_inner.weight" not in ck.model
    fits = [v for _, v in ck.history["fit"]]
    assert len(fits) == 4 and any(v > 0 for v in fits), fits  # the procedural hand's fitting sets: a target
    totals, ranks = [v for _, v in ck.history["total"]], [v for _, v in ck.history["rank"]]
    assert np.allclose(totals, np.add(ranks, fits), atol=1e-4)
    capped = {**geo, "stage": "3", "init": str(prev), "forced_sets": "1", "out": str(tmp_path / "c")}
    train_pssn(load_config(PSSNTrainConfig, "pssn-tiny", capped), progress=False)
    ranks = [v for _, v in load_checkpoint(tmp_path / "c" / "stage3" / "last.pt", "pssn").history["rank"]]
    assert len(ranks) == 4 and all(v > 0 for v in ranks), ranks  # one forced positive is a signal too
    unforced = {**geo, "stage": "3", "init": str(prev), "teacher_forcing": "false", "out": str(tmp_path / "u")}
    train_pssn(load_config(PSSNTrainConfig, "pssn-tiny", unforced), progress=False)
    ranks = [v for _, v in load_checkpoint(tmp_path / "u" / "stage3" / "last.pt", "pssn").history["rank"]]
    assert ranks.count(0.0) > 0, ranks  # the untrained stage 2 keeps no positive pair: empty lists
    # stage 3 from the geometry-free stage 2: stage 2's new weights would be missing -> refused
    plain = tmp_path / "plain"
    train_pssn(load_config(PSSNTrainConfig, "pssn-tiny", {**over, "stage": "2", "init": init, "out": str(plain)}),
               progress=False)
    with pytest.raises(ValueError, match="does not fit"):
        train_pssn(load_config(PSSNTrainConfig, "pssn-tiny", {**geo, "stage": "3", "out": str(tmp_path / "g3"),
                                                              "init": str(plain / "stage2" / "last.pt")}),
                   progress=False)


def test_the_fit_loss_is_lower_when_the_fitting_sets_rank_first() -> None:
    """fit_loss against the shape index, on a cloud made of the Jaco's own fingertip shapes (they fit) and
    the same shapes made five times larger (they do not): logits that favour the first give the lower loss,
    and a sample without a hand gives none."""
    from unigrasp.hands.sources.catalog import load_catalog_hand

    jaco = load_catalog_hand("jaco-3f")
    rng = np.random.default_rng(3)
    p, pad = jaco.tip_frames(rng.uniform(jaco.lower, jaco.upper, (8, jaco.dof)))  # (8, 3, 3)
    wide = (p - p.mean(1, keepdims=True)) * 5 + p.mean(1, keepdims=True)
    points = torch.from_numpy(np.concatenate([p, wide]).reshape(1, -1, 3))
    normals = torch.from_numpy(-np.concatenate([pad, pad]).reshape(1, -1, 3))  # outward: against the pads
    sets = torch.arange(48).reshape(1, 16, 3)
    favour = torch.cat([torch.full((8,), 2.0), torch.zeros(8)]).reshape(1, 16).double()
    good = fit_loss(favour, sets, points, normals, [jaco], 64)
    bad = fit_loss(-favour, sets, points, normals, [jaco], 64)
    assert 0 < good < bad
    assert fit_loss(favour, sets, points, normals, [None], 64) == 0


def test_positive_pads_and_forced_negatives_need_the_verified_positives(tmp_path: Path) -> None:
    _synthetic_dataset(tmp_path / "data")
    with pytest.raises(ValueError, match="verified_only"):
        PSSNDataset(tmp_path / "data", "train", 3, [512, 128], lambda name: np.ones(768, np.float32), pads=(0,))
    over = {"dataset": str(tmp_path / "data"), "out": str(tmp_path / "run"), "steps": "1", "batch": "1",
            "verified_only": "false", "forced_negatives": "4"}
    with pytest.raises(ValueError, match="verified_only"):
        train_pssn(load_config(PSSNTrainConfig, "pssn-tiny", over), progress=False)


def test_forced_subset_keeps_the_parts_of_at_most_cap_positives() -> None:
    """The earlier stages' forced positives are the members and pairs of the drawn sets; the trained
    stage's own positives (its labels) stay whole; a cap above the count keeps every set's parts."""
    from training.data.labels import sub_sets

    triplets = torch.tensor([[0, 1, 2], [0, 3, 4], [5, 6, 7], [1, 6, 8]])
    whole = [torch.from_numpy(sub_sets(triplets.numpy(), 1)), torch.from_numpy(sub_sets(triplets.numpy(), 2)),
             triplets]
    gen = torch.Generator().manual_seed(0)
    for _ in range(10):
        (kept,) = forced_subset([whole], 3, 2, gen)
        assert kept[2] is triplets
        drawn = {tuple(t) for t in triplets.tolist() if set(t) <= set(kept[0].ravel().tolist())}
        assert len(drawn) >= 1 and len(kept[0]) <= 6 and len(kept[1]) <= 6
        pairs = {tuple(p) for p in kept[1].tolist()}
        assert pairs <= {tuple(p) for p in whole[1].tolist()}
        assert all(any(set(p) <= set(t) for t in drawn) for p in pairs)
    (every,) = forced_subset([whole], 3, 9, gen)
    assert all(torch.equal(a, b) for a, b in zip(every, whole, strict=True))


def test_weight_average_is_the_mean_of_the_steps_after_start() -> None:
    lin = torch.nn.Linear(2, 1)
    avg = WeightAverage(dict(lin.named_parameters()), start=2)
    seen = []
    for step in range(1, 6):
        with torch.no_grad():
            lin.weight.fill_(float(step))
        avg.update(step)
        if step > 2:
            seen.append(float(step))
    w = avg.weights(lin)
    assert avg.count == 3
    np.testing.assert_allclose(w["weight"].numpy(), np.mean(seen))  # (3 + 4 + 5) / 3
    assert torch.equal(w["bias"], lin.bias.detach())  # never moved: its mean is itself
    assert lin.weight[0, 0].item() == 5.0  # the model keeps its own weights
    fresh = WeightAverage(dict(lin.named_parameters()), start=2)
    fresh.load(avg.state(), "here")
    assert fresh.count == 3 and torch.equal(fresh.weights(lin)["weight"], w["weight"])
    with pytest.raises(ValueError, match="no weight average"):
        fresh.load(None, "here")
    with pytest.raises(ValueError, match="no weight average"):
        WeightAverage(dict(torch.nn.Linear(3, 1).named_parameters()), start=2).load(
            {**avg.state(), "mean": {"other": torch.zeros(1)}}, "here")
    with pytest.raises(ValueError, match="from step 2"):
        WeightAverage(dict(lin.named_parameters()), start=1).load(avg.state(), "here")


def test_pssn_average_last_writes_the_tail_average_and_resumes_it(tmp_path: Path,
                                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    """average.pt holds the trained parameters' mean over the last average_last steps, the frozen ones as
    they are; a run stopped and resumed writes the same average as one run straight through."""
    _synthetic_dataset(tmp_path / "data")
    over = {"dataset": str(tmp_path / "data"), "steps": "6", "batch": "1", "lrs": "[0.003, 0.003, 0.003]",
            "checkpoint_every": "1", "verified_only": "false", "average_last": "3"}
    straight = tmp_path / "a"
    metrics = train_pssn(load_config(PSSNTrainConfig, "pssn-tiny", {**over, "out": str(straight)}), progress=False)
    assert metrics["averaged_steps"] == 3
    last = load_checkpoint(straight / "stage1" / "last.pt", "pssn")
    mean = load_checkpoint(straight / "stage1" / "average.pt", "pssn")
    assert mean.optim is None and mean.step == 6 and set(mean.model) == set(last.model)
    assert last.average is not None and last.average["count"] == 3
    trained = set(last.average["mean"])
    assert any(not torch.equal(mean.model[k], last.model[k]) for k in trained)  # the weights moved after step 3
    assert all(torch.equal(mean.model[k], last.model[k]) for k in set(last.model) - trained)
    # Interrupted during step 5 and resumed from step 4's checkpoint: the same average (the run is
    # deterministic on one thread, and the one sample makes every batch the same).
    split = tmp_path / "b"
    real, calls = train_mod.stage_loss, []

    def failing(*args: object, **kwargs: object) -> object:
        calls.append(1)
        if len(calls) == 5:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(train_mod, "stage_loss", failing)
    with pytest.raises(KeyboardInterrupt):
        train_pssn(load_config(PSSNTrainConfig, "pssn-tiny", {**over, "out": str(split)}), progress=False)
    monkeypatch.setattr(train_mod, "stage_loss", real)
    assert load_checkpoint(split / "stage1" / "last.pt", "pssn").step == 4
    train_pssn(load_config(PSSNTrainConfig, "pssn-tiny", {**over, "out": str(split)}), progress=False)
    again = load_checkpoint(split / "stage1" / "average.pt", "pssn")
    for k in trained:
        torch.testing.assert_close(again.model[k], mean.model[k], rtol=0, atol=1e-6)
    # More steps move the window: refused, with what to do
    with pytest.raises(ValueError, match="average window"):
        train_pssn(load_config(PSSNTrainConfig, "pssn-tiny", {**over, "out": str(split), "steps": "8"}),
                   progress=False)
    for bad in ("0", "7"):
        with pytest.raises(ValueError, match="average_last"):
            train_pssn(load_config(PSSNTrainConfig, "pssn-tiny", {**over, "out": str(tmp_path / "c"),
                                                                   "average_last": bad}), progress=False)


def test_with_negatives_forces_the_parts_of_at_most_cap_negatives_and_keeps_the_labels() -> None:
    from training.data.labels import sub_sets

    triplets = torch.tensor([[0, 1, 2], [0, 3, 4]])
    kept = [torch.from_numpy(sub_sets(triplets.numpy(), 1)), torch.from_numpy(sub_sets(triplets.numpy(), 2)),
            triplets]
    negatives = torch.tensor([[10, 11, 12], [13, 14, 15], [16, 17, 18]])
    gen = torch.Generator().manual_seed(0)
    for _ in range(5):
        (out,) = with_negatives([kept], [negatives], 3, 2, gen)
        assert out[2] is triplets  # the trained stage's labels: the positives alone
        extra_points = set(out[0].ravel().tolist()) - set(kept[0].ravel().tolist())
        drawn = [t for t in negatives.tolist() if set(t) <= extra_points]
        assert len(drawn) == 2 and extra_points == {i for t in drawn for i in t}
        extra_pairs = {tuple(p) for p in out[1].tolist()} - {tuple(p) for p in kept[1].tolist()}
        assert extra_pairs == {tuple(p) for p in sub_sets(np.array(drawn), 2).tolist()}
    (none,) = with_negatives([kept], [torch.zeros((0, 3), dtype=torch.int64)], 3, 4, gen)
    assert all(torch.equal(a, b) for a, b in zip(none, kept, strict=True))
    # stage 2 of a 3-finger hand: only the points are forced; pairs and triplets stay
    (two,) = with_negatives([kept], [negatives], 2, 9, gen)
    assert set(two[0].ravel().tolist()) == set(range(5)) | set(range(10, 19)) and two[1] is kept[1]


def test_a_run_resumes_across_optional_fields_added_after_it_started() -> None:
    """A checkpoint's config lacks the fields added since (null, off, in today's config); any set value differs."""
    old = {"steps": 10, "seed": 0, "model": {"ks": [256]}}
    assert same_run(old, {**old, "average_last": None, "model": {"ks": [256], "extra": None}})
    assert not same_run(old, {**old, "average_last": 500})
    assert not same_run(old, {**old, "seed": 1})
    assert same_run(old, {**old, "steps": 20})  # how long is resumable
