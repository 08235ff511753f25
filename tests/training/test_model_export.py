"""Export: ONNX files with dynamic batch and L, a manifest whose hashes match, ONNX Runtime = PyTorch,
and the ONNX ranker and embedder on top of them."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("onnxscript")

from model_export.parity import fixture_clouds, session  # noqa: E402
from unigrasp.inference.network_io import MASKED_BELOW, network_inputs, sample_centres  # noqa: E402
from unigrasp.inference.sessions import read_manifest, sha256_file  # noqa: E402

#: The issue's bound: these random-weight networks meet it (the shipped 3-finger one does not: 8e-4, see
#: model_export.parity.SCORE_TOL).
SCORE_TOL = 1e-4


@pytest.fixture(scope="module")
def models(untrained_models: Path) -> Path:
    """The session's random-weight export (tests/conftest.py): read only, changes go to a test's tmp_path."""
    return untrained_models


def test_manifest_names_every_file_with_its_hash(models: Path, tmp_path: Path) -> None:
    m = json.loads((models / "manifest.json").read_text())
    assert m["opset"] >= 17 and {"torch", "onnx", "onnxruntime", "unigrasp"} <= set(m["versions"])
    roles = sorted((e["role"], e.get("n_fingers")) for e in m["models"])
    assert roles == [("gripper_encoder", None), ("pssn", 2), ("pssn", 3)]
    for e in m["models"]:
        assert sha256_file(models / e["file"]) == e["sha256"] and e["version"].endswith(e["sha256"][:12])
        assert e["trained"] is False and e["training"] is None
    pssn = [e for e in m["models"] if e["role"] == "pssn"]
    assert all(e["ks"] == [64] * e["n_fingers"] and e["npoints"] == [512, 128, 64, 16, 4] for e in pssn)
    assert m["metrics"]["accuracy"] is None and m["dataset_card"] is None  # not measured: null
    _, good, problems = read_manifest(models)
    assert len(good) == 3 and problems == []
    copy = tmp_path / "tampered"
    copy.mkdir()
    for e in m["models"]:
        (copy / e["file"]).write_bytes((models / e["file"]).read_bytes())
    (copy / "manifest.json").write_text(json.dumps(m))
    with (copy / "pssn_2f.onnx").open("ab") as f:
        f.write(b"\0")
    _, good, problems = read_manifest(copy)
    assert len(good) == 2 and "does not match its sha256" in problems[0]


def test_parity_was_measured_on_unmasked_sets(models: Path) -> None:
    par = json.loads((models / "manifest.json").read_text())["metrics"]["parity"]
    assert par["gripper_encoder"]["max_error"] <= SCORE_TOL
    for n in (2, 3):
        p = par[f"pssn_{n}f"]
        assert p["ok"] and p["top10_equal"] and p["max_score_error"] <= SCORE_TOL
        assert sum(p["unmasked"]) >= 10, p["unmasked"]  # the comparison compared real candidates


@pytest.mark.parametrize("set_shape", [None, True])
def test_onnx_equals_torch_on_another_cloud_batch_and_size(tmp_path: Path, set_shape: bool | None) -> None:
    """Dynamic batch and L: a batch of 2 clouds of 1500 points, checked against PyTorch here; with and without
    the last stage seeing its sets' shape (its new weights made nonzero)."""
    from model_export.bundle import calibrate_untrained
    from training.models.config import PSSNConfig
    from training.models.pssn import PSSN

    # rebuild the exported 3-finger network from its ONNX initialisers' twin: export again from known weights
    torch.manual_seed(5)
    net = PSSN(PSSNConfig(n_fingers=3, ks=[32], normals_input=True, set_geometry=True, masks="recall",
                          set_shape=set_shape)).eval()
    clouds = fixture_clouds(1500)
    hand = np.random.default_rng(0).normal(size=768).astype(np.float32)
    calibrate_untrained(net, clouds, [hand])
    last = net.stages[-1]
    assert last.sees_shape == bool(set_shape)
    if set_shape:
        with torch.no_grad():
            last.w_inner.weight.normal_(std=0.3)  # type: ignore[union-attr]
            last.w_gain.weight.normal_(std=0.01)  # type: ignore[union-attr]
    from model_export.export import export_pssn

    path = export_pssn(net, tmp_path / "extra.onnx", torch.from_numpy(clouds["box"][0]))
    pts = np.stack([clouds["cylinder"][0], clouds["sphere"][0]])
    feeds = {"points": pts, "hand": np.stack([hand, hand[::-1].copy()]),
             "point_normals": np.stack([clouds["cylinder"][1], clouds["sphere"][1]])}
    cs = [sample_centres(p, net.cfg.encoder.npoints) for p in pts]
    for i in range(5):
        feeds[f"centres{i + 1}"] = np.stack([c[i] for c in cs])
    sets, scores, normals, point_scores = session(path).run(None, feeds)
    assert sets.shape == (2, 32, 3) and scores.shape == (2, 32) and normals.shape == (2, 1500, 3)
    assert point_scores.shape == (2, 1500)
    with torch.no_grad():
        t = {k: torch.from_numpy(v) for k, v in feeds.items()}
        ref = net(t["points"], [t[f"centres{i + 1}"] for i in range(5)], t["hand"], normals=t["point_normals"])
    ok = ref["scores"].numpy() > MASKED_BELOW
    assert ok.sum() > 0
    assert np.abs(scores[ok] - ref["scores"].numpy()[ok]).max() <= SCORE_TOL
    assert np.abs(point_scores - ref["logits1"].numpy()).max() <= SCORE_TOL  # stage 1's logits
    for b in range(2):
        top = lambda s, c: {tuple(sorted(x)) for x in s[c > MASKED_BELOW][:10].tolist()}  # noqa: E731
        assert top(sets[b], scores[b]) == top(ref["sets"][b].numpy(), ref["scores"][b].numpy())


def test_onnx_ranker_and_embedder(models: Path) -> None:
    import dataclasses

    from unigrasp.grasp.oracle import Cloud
    from unigrasp.hands.model.loader import load_hand
    from unigrasp.hands.sources.procedural import generate_gripper
    from unigrasp.inference.hands import prepare_hand
    from unigrasp.inference.pssn import OnnxHandEmbedder, PSSNNetwork, PSSNRanker

    _, good, _ = read_manifest(models)
    by = {(f.role, f.entry.get("n_fingers")): f for f in good}
    emb = OnnxHandEmbedder.load(by[("gripper_encoder", None)], threads=1)
    # the network's own list first: the shape order (below) may leave out every set of this untrained model
    ranker = PSSNRanker({n: PSSNNetwork.load(by[("pssn", n)], threads=1) for n in (2, 3)}, emb, shape_order=False)
    name, urdf = generate_gripper(1)  # 3 fingers
    prepared = prepare_hand(load_hand(urdf.encode(), filename=f"{name}.urdf"), emb)
    assert prepared.embedding is not None and prepared.embedding.shape == (768,)
    assert prepared.embedding.dtype == np.float32 and np.isfinite(prepared.embedding).all()
    pts, nrm = fixture_clouds()["box"]
    r = ranker.rank(prepared, Cloud(pts, nrm), seed=0)
    assert r.sets.shape[1] == 3 and 0 < len(r.sets) <= 64 and r.enumerated == len(r.sets)
    assert (np.diff(r.scores) <= 0).all() and r.fc.shape == r.quality.shape == (len(r.sets),)
    assert (np.diff(np.sort(r.sets, axis=1), axis=1) > 0).all()
    # in shape order (unigrasp.grasp.reach): the sets that fit first, each part in the network's order; the
    # misfits left out where the index covers the gripper (tests/grasp/test_reach.py has sets that fit)
    from unigrasp.grasp.reach import DROP_COVERAGE, coverage, fits

    keep = fits(prepared.hand, pts, nrm, r.sets)
    ordered = dataclasses.replace(ranker, shape_order=True, drop_misfits=False).rank(prepared, Cloud(pts, nrm), seed=0)
    assert np.array_equal(ordered.sets, np.concatenate([r.sets[keep], r.sets[~keep]]))
    dropped = dataclasses.replace(ranker, shape_order=True).rank(prepared, Cloud(pts, nrm), seed=0)
    covered = coverage(prepared.hand) >= DROP_COVERAGE
    assert np.array_equal(dropped.sets, r.sets[keep] if covered else ordered.sets)
    small = Cloud(pts[:40], nrm[:40])  # fewer points than K1 = 64: padded, indices stay in the cloud
    rs = ranker.rank(prepared, small, seed=0)
    assert len(rs.sets) == 0 or rs.sets.max() < 40
    feeds = network_inputs(pts, prepared.embedding, [512, 128, 64, 16, 4], nrm)
    assert feeds["point_normals"].shape == (1, len(pts), 3) and ranker.networks[3].takes_normals
    assert feeds["centres1"].shape == (1, 512) and feeds["centres5"].max() < 16


def test_add_keeps_the_encoder_and_other_models_and_adds_a_finger_count(models: Path, tmp_path: Path) -> None:
    """``unigrasp export --add``: a finger count the folder lacks (2 here: the cheapest graph to export) joins
    it; the encoder and the 3-finger file stay byte for byte, the new one passes parity, and a folder that
    fails its own check is refused."""
    import dataclasses
    import shutil

    from model_export.bundle import _fixture_hand_clouds, add_models, calibrate_untrained
    from training.loop import Checkpoint
    from training.models.config import PSSNConfig
    from training.models.pssn import PSSN

    folder = tmp_path / "models"
    shutil.copytree(models, folder, ignore=shutil.ignore_patterns("pssn_2f.onnx"))
    before = json.loads((folder / "manifest.json").read_text())
    before["models"] = [e for e in before["models"] if e.get("n_fingers") != 2]
    (folder / "manifest.json").write_text(json.dumps(before))
    torch.manual_seed(3)
    net = PSSN(PSSNConfig(n_fingers=2, ks=[32], normals_input=True, set_geometry=True, masks="recall")).eval()
    enc = session(folder / "gripper_encoder.onnx")
    calibrate_untrained(net, fixture_clouds(), [enc.run(None, {"clouds": c})[0] for c in _fixture_hand_clouds()])
    ck = Checkpoint("pssn", {"name": "pssn-2-test", "model": dataclasses.asdict(net.cfg)}, net.state_dict())
    path = ck.save(tmp_path / "pssn2.pt")
    add_models(folder, [path], commands=["a test"])
    after = json.loads((folder / "manifest.json").read_text())
    assert [(e["role"], e.get("n_fingers")) for e in after["models"]] == [
        ("gripper_encoder", None), ("pssn", 2), ("pssn", 3)]
    for old in before["models"]:
        assert old in after["models"]  # the same entries, the same files
    added = next(e for e in after["models"] if e.get("n_fingers") == 2)
    assert added["ks"] == [32, 32] and added["dataset_card"] is None
    par = after["metrics"]["parity"]["pssn_2f"]
    assert par["ok"] and par["max_score_error"] <= SCORE_TOL and sum(par["unmasked"]) >= 10
    assert after["commands"] == before["commands"] + ["a test"]
    _, good, problems = read_manifest(folder)
    assert len(good) == 3 and problems == []
    with (folder / "pssn_3f.onnx").open("ab") as f:
        f.write(b"\0")
    with pytest.raises(ValueError, match="fix the folder"):
        add_models(folder, [path])


def test_add_with_accuracy_alone_replaces_the_record_and_keeps_every_file(models: Path, tmp_path: Path) -> None:
    """``unigrasp export --add --accuracy FILE`` with no ``--pssn``: the manifest's measured accuracy is FILE's,
    every model file and entry stays byte for byte; ``--add`` with neither is refused."""
    import shutil
    import subprocess
    import sys

    folder = tmp_path / "models"
    shutil.copytree(models, folder)
    before = json.loads((folder / "manifest.json").read_text())
    record = tmp_path / "accuracy.json"
    record.write_text(json.dumps({"benchmark": "accuracy", "rows": {"2|test|T panda-hand": {"cases": 1}}}))
    cli = [sys.executable, "-m", "unigrasp.cli", "export", "--out", str(folder), "--add"]
    done = subprocess.run([*cli, "--accuracy", str(record), "--command", "a record"], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    after = json.loads((folder / "manifest.json").read_text())
    assert after["metrics"]["accuracy"] == json.loads(record.read_text())
    assert after["models"] == before["models"] and after["commands"] == before["commands"] + ["a record"]
    assert {k: v for k, v in after["metrics"].items() if k != "accuracy"} == {
        k: v for k, v in before["metrics"].items() if k != "accuracy"}
    for e in before["models"]:
        assert sha256_file(folder / e["file"]) == e["sha256"]
    refused = subprocess.run(cli, capture_output=True, text=True, timeout=300)
    assert refused.returncode == 2 and "--accuracy" in refused.stderr


def test_a_network_is_recovered_from_its_graph_with_the_same_scores(models: Path) -> None:
    """model_export.recover: the initialisers of an exported graph load back into the PyTorch network and
    reproduce the graph's scores (the export's parity test); a file the manifest does not name is refused."""
    from model_export.bundle import fixture_hand_feature
    from model_export.parity import pssn_parity
    from model_export.recover import recover_pssn

    net, entry = recover_pssn(models, "pssn_3f.onnx")
    assert net.cfg.n_fingers == 3 and entry["file"] == "pssn_3f.onnx"
    par = pssn_parity(net, models / "pssn_3f.onnx", fixture_clouds(), fixture_hand_feature(models))
    assert par["ok"] and par["max_score_error"] <= SCORE_TOL
    with pytest.raises(ValueError, match="names no PSSN model"):
        recover_pssn(models, "gripper_encoder.onnx")


def test_a_recovered_network_exported_again_keeps_its_training_record(models: Path, tmp_path: Path) -> None:
    """``python -m model_export.recover`` then ``unigrasp export --add`` (the same weights in a new graph): the
    entry's training metrics go with the recovered checkpoint, the training config says where it came from,
    and the new graph scores as the old one did."""
    import shutil

    from model_export.bundle import add_models
    from model_export.recover import write_recovered

    folder = tmp_path / "models"
    shutil.copytree(models, folder)
    manifest = json.loads((folder / "manifest.json").read_text())
    entry = next(e for e in manifest["models"] if e.get("n_fingers") == 2)
    record = {"stage": 2, "step": 1500, "samples": 1527, "last_loss": 7.6}
    entry["training"], entry["training_metrics"] = {"name": "pssn-2", "seed": 0}, record
    (folder / "manifest.json").write_text(json.dumps(manifest))
    assert write_recovered(folder, "pssn_2f.onnx", tmp_path / "pssn-2.pt")["ok"]
    add_models(folder, [tmp_path / "pssn-2.pt"], commands=["again"])
    after = json.loads((folder / "manifest.json").read_text())
    again = next(e for e in after["models"] if e.get("n_fingers") == 2)
    assert again["training_metrics"] == record and again["trained"] is True
    assert again["training"]["name"] == "pssn-2" and entry["sha256"] in again["training"]["recovered_from"]
    assert after["metrics"]["parity"]["pssn_2f"]["ok"]


def test_float16_weights_halve_the_file_and_compute_the_rounded_network(models: Path, tmp_path: Path) -> None:
    """``unigrasp export --weights float16``: the weights rounded to float16 and stored so (a Cast to float32
    in front of each), the file about half, the parity test passed against the rounded network, and the
    stored weights are exactly the rounded ones (they recover as such); an unknown storage is refused."""
    import shutil

    import onnx
    from onnx import TensorProto

    from model_export.bundle import add_models
    from model_export.export import HALF_MIN_SIZE, round_to_half
    from model_export.recover import recover_pssn, write_recovered

    folder = tmp_path / "models"
    shutil.copytree(models, folder)
    before = next(e for e in json.loads((folder / "manifest.json").read_text())["models"] if e.get("n_fingers") == 2)
    assert write_recovered(folder, "pssn_2f.onnx", tmp_path / "pssn-2.pt")["ok"]
    original, _ = recover_pssn(folder, "pssn_2f.onnx")
    with pytest.raises(ValueError, match="weights must be one of"):
        add_models(folder, [tmp_path / "pssn-2.pt"], weights="bfloat16")
    add_models(folder, [tmp_path / "pssn-2.pt"], weights="float16")
    after = json.loads((folder / "manifest.json").read_text())
    entry = next(e for e in after["models"] if e.get("n_fingers") == 2)
    assert entry["weights"] == "float16" and before.get("weights", "float32") == "float32"
    assert entry["bytes"] < 0.6 * before["bytes"]
    par = after["metrics"]["parity"]["pssn_2f"]
    assert par["ok"] and par["max_score_error"] <= SCORE_TOL and sum(par["unmasked"]) >= 10
    _, good, problems = read_manifest(folder)
    assert problems == [] and any(m.name == "unigrasp-pssn-2f" for m in good)
    graph = onnx.load(str(folder / "pssn_2f.onnx")).graph
    big = [i for i in graph.initializer if np.prod(i.dims) >= HALF_MIN_SIZE]
    assert big and all(i.data_type == TensorProto.FLOAT16 for i in big)
    stored, _ = recover_pssn(folder, "pssn_2f.onnx")
    rounded = round_to_half(original)
    for (name, a), (_, b) in zip(rounded.state_dict().items(), stored.state_dict().items(), strict=True):
        assert torch.equal(a, b), name


def test_graphs_with_the_same_weights_store_them_once(models: Path, tmp_path: Path) -> None:
    """A 4-finger network grown from the folder's 3-finger one (training.grow, its first three stages as they
    are) added with ``unigrasp export --add``: the weights both graphs hold go to one file (model_export.shared),
    each graph computes what it computed, the service and the manifest check take the folder, a damaged shared
    file fails both graphs, and a 3-finger graph exported again with other weights is shared afresh."""
    import shutil

    from model_export.bundle import add_models
    from model_export.recover import recover_pssn, write_recovered
    from model_export.shared import SHARED_FILE
    from service.models import load_models
    from training.grow import grow_checkpoint
    from training.loop import Checkpoint, load_checkpoint

    folder = tmp_path / "models"
    shutil.copytree(models, folder)
    before = json.loads((folder / "manifest.json").read_text())
    assert write_recovered(folder, "pssn_3f.onnx", tmp_path / "pssn-3.pt")["ok"]
    grow_checkpoint(tmp_path / "pssn-3.pt", tmp_path / "pssn-4.pt", 4)
    pts, nrm = fixture_clouds()["box"]
    hand = np.random.default_rng(0).normal(size=768).astype(np.float32)
    feeds = network_inputs(pts, hand, [512, 128, 64, 16, 4], nrm)
    three = session(folder / "pssn_3f.onnx").run(None, feeds)
    add_models(folder, [tmp_path / "pssn-4.pt"])
    after = json.loads((folder / "manifest.json").read_text())
    by_file = {e["file"]: e for e in after["models"]}
    weights = by_file[SHARED_FILE]
    assert weights["role"] == "weights" and weights["used_by"] == ["pssn_3f.onnx", "pssn_4f.onnx"]
    assert by_file["pssn_3f.onnx"]["external_data"] == [SHARED_FILE] == by_file["pssn_4f.onnx"]["external_data"]
    old3 = next(e for e in before["models"] if e.get("n_fingers") == 3)
    assert by_file["pssn_3f.onnx"]["bytes"] + weights["bytes"] < 1.2 * old3["bytes"]
    assert by_file["pssn_3f.onnx"]["version"] != old3["version"]  # the version names the shared bytes too
    assert next(e for e in before["models"] if e.get("n_fingers") == 2) == by_file["pssn_2f.onnx"]  # untouched
    again = session(folder / "pssn_3f.onnx").run(None, feeds)
    assert np.array_equal(again[0], three[0]) and np.array_equal(again[1], three[1])
    _, good, problems = read_manifest(folder)
    assert problems == [] and len(good) == 5
    served = load_models(folder)
    assert served.problems == [] and served.describe()["pssn"]["finger_counts"] == [2, 3, 4]
    net4, _ = recover_pssn(folder, "pssn_4f.onnx")  # onnx.load reads the shared bytes back
    net3, _ = recover_pssn(folder, "pssn_3f.onnx")
    s3 = net3.state_dict()
    assert all(torch.equal(v, s3[k]) for k, v in net4.state_dict().items() if k in s3)
    # a damaged shared file: the file and both graphs that read it fail the check, nothing is served from them
    bad = tmp_path / "bad"
    shutil.copytree(folder, bad)
    with (bad / SHARED_FILE).open("r+b") as f:
        f.write(b"\1\2\3\4")
    _, good, problems = read_manifest(bad)
    assert {g.path.name for g in good} == {"gripper_encoder.onnx", "pssn_2f.onnx"} and len(problems) == 3
    assert sum("its weights file pssn_shared.weights" in p for p in problems) == 2
    # the 3-finger network exported again with other encoder weights: only the encoder's copy differs, so the
    # two graphs share what they still have in common, and the 4-finger graph still scores as it did
    four = session(folder / "pssn_4f.onnx").run(None, feeds)
    ck = load_checkpoint(tmp_path / "pssn-3.pt", "pssn")
    big = max((k for k in ck.model if k.startswith("encoder.")), key=lambda k: ck.model[k].numel())
    ck.model[big] = ck.model[big] * 1.01
    Checkpoint("pssn", ck.config, ck.model).save(tmp_path / "pssn-3b.pt")
    add_models(folder, [tmp_path / "pssn-3b.pt"])
    _, good, problems = read_manifest(folder)
    assert problems == [] and len(good) == 5
    four_again = session(folder / "pssn_4f.onnx").run(None, feeds)
    assert np.array_equal(four[0], four_again[0]) and np.array_equal(four[1], four_again[1])
    final = {e["file"]: e for e in json.loads((folder / "manifest.json").read_text())["models"]}
    assert final[SHARED_FILE]["bytes"] < weights["bytes"]  # the changed tensor left it
