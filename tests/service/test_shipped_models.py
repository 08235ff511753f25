"""The models shipped in models/: the files match their manifest, they were trained (with the config, the
dataset card, the commands and the measured accuracy on record), the service loads them, and the network
ranks a cloud for a catalog hand. Serving-side only: nothing here imports torch."""

from __future__ import annotations

import json
from collections.abc import Iterator

import numpy as np
import pytest
from conftest import TABLE, Obj, Upload
from servers import ROOT, models_client

from unigrasp.client import UniGraspClient
from unigrasp.inference.sessions import read_manifest, sha256_file

MODELS = ROOT / "models"


@pytest.fixture(scope="module")
def manifest() -> dict[str, object]:
    path = MODELS / "manifest.json"
    assert path.is_file(), "models/manifest.json is missing: the shipped models are made by training/ship.sh"
    return json.loads(path.read_text())


def test_every_shipped_file_matches_its_manifest_hash(manifest: dict) -> None:
    files = {e["file"] for e in manifest["models"]}
    assert {"gripper_encoder.onnx", "pssn_2f.onnx", "pssn_3f.onnx", "pssn_4f.onnx", "pssn_5f.onnx"} <= files
    for e in manifest["models"]:
        f = MODELS / e["file"]
        assert f.stat().st_size == e["bytes"] and sha256_file(f) == e["sha256"], e["file"]
        # the version names the file's bytes, and those of the shared weights it reads (model_export.manifest)
        assert e["version"].endswith(e["sha256"][:12]) != bool(e.get("external_data"))
        assert f"+{e['sha256'][:12]}" in e["version"]
        for data in e.get("external_data", []):
            assert data in files, f"{e['file']} reads {data}, which the manifest must name"
    on_disk = {p.name for p in MODELS.iterdir() if p.name != "manifest.json"}
    assert on_disk == files, "every file in models/ is named by the manifest, and only those"
    _, good, problems = read_manifest(MODELS)
    assert problems == [] and len(good) == len(manifest["models"])
    # the 4- and 5-finger graphs are the 3-finger one grown (training/grow.py): its weights are stored once
    shared = [e for e in manifest["models"] if e["role"] == "weights"]
    assert len(shared) == 1 and {"pssn_3f.onnx", "pssn_4f.onnx", "pssn_5f.onnx"} <= set(shared[0]["used_by"])


def test_the_manifest_says_how_they_were_made_and_what_they_measured(manifest: dict) -> None:
    for e in manifest["models"]:
        if e["role"] != "weights":  # the shared weights file has its graphs' records
            assert e["trained"] is True and e["training"], e["name"]  # a training config, not random weights
    pssn = [e for e in manifest["models"] if e["role"] == "pssn"]
    assert all(e["training"]["verified_only"] for e in pssn)  # oracle-checked labels (dataset card)
    assert any("ship.sh" in c for c in manifest["commands"])
    card = manifest["dataset_card"]
    assert card and card["config"]["name"] == "cpu" and card["totals"]["pairs"] > 0
    acc = manifest["metrics"]["accuracy"]
    assert acc and acc["rows"], "the accuracy benchmark's result is recorded with the models"
    rows = acc["rows"]
    assert any(k.startswith("2|test|T ") for k in rows) and any(k.startswith("3|test|U ") for k in rows)
    assert "4|test|T allegro" in rows and "5|test|T shadow" in rows
    assert "4|test|B allegro" in rows and "5|test|B shadow" in rows  # the baseline on the same cases
    assert all(r["cases"] > 0 for r in rows.values())
    for n in (2, 3):
        assert manifest["metrics"]["parity"][f"pssn_{n}f"]["top10_equal"]
    for n in (4, 5):  # the grown stages score sets that differ only in an unseen member alike: ties
        assert manifest["metrics"]["parity"][f"pssn_{n}f"]["top10_equal_up_to_ties"]
    grown = [e for e in pssn if e["n_fingers"] in (4, 5)]
    assert len(grown) == 2 and all("grown_from" in e["training"] for e in grown)


def test_the_service_loads_the_shipped_models_and_serve_finds_them() -> None:
    from service.models import load_models
    from unigrasp.cli import shipped_models_dir

    assert shipped_models_dir() == MODELS
    m = load_models(MODELS)
    assert m.problems == [] and m.default_method == "pssn"
    assert m.describe()["pssn"]["finger_counts"] == [2, 3, 4, 5]


def test_the_shipped_network_ranks_a_box_for_catalog_hands(objects: dict[str, Obj]) -> None:
    from service.models import load_models
    from unigrasp.grasp.oracle import Cloud
    from unigrasp.hands.sources.catalog import load_catalog_hand
    from unigrasp.inference.hands import prepare_hand

    m = load_models(MODELS)
    ranker = m.rankers["pssn"]
    cloud = Cloud(objects["box"].points, objects["box"].normals)
    features = []
    for name in ("panda-hand", "robotiq-3f"):
        prepared = prepare_hand(load_catalog_hand(name), m.embedder)
        assert prepared.embedding is not None and np.isfinite(prepared.embedding).all()
        features.append(prepared.embedding)
        r = ranker.rank(prepared, cloud, seed=0)
        k = prepared.hand.n_fingers
        assert r.sets.shape[1] == k and len(r.sets) >= 10, name
        assert (np.diff(np.sort(r.sets, axis=1), axis=1) > 0).all()  # distinct points in every set
        assert (np.diff(r.scores) <= 1e-6).all()  # best first
    assert np.linalg.norm(features[0] - features[1]) > 1e-3  # two different hands, two different features


def test_every_shipped_graph_scores_every_point(objects: dict[str, Obj]) -> None:
    """Every graph's ``point_scores`` output is stage 1's logit per point: every member of every set it returns
    is among the K1 best-scored points (stage 1's list is the later stages' pool). The 2-finger graph has it
    since its re-export in session 33 (the service orders the baseline by it from 3 fingers on only)."""
    from service.models import load_models

    ranker = load_models(MODELS).rankers["pssn"]
    cloud = objects["box"]
    feature = np.random.default_rng(0).normal(size=768).astype(np.float32)
    for n, net in sorted(ranker.networks.items()):
        sets, _, point_scores = net.run(cloud.points.astype(np.float32), feature,
                                        cloud.normals.astype(np.float32))
        assert len(sets) > 0 and sets.shape[1] == n
        assert point_scores is not None and point_scores.shape == (len(cloud.points),)
        assert np.isfinite(point_scores).all()
        pool = np.argsort(-point_scores)[: net.ks[0]]
        assert np.isin(sets, pool).all(), n


def test_a_graph_exported_without_point_scores_still_ranks(objects: dict[str, Obj]) -> None:
    """A models folder exported before graphs had the ``point_scores`` output (the shipped 2-finger graph with
    that output cut off): the network gives the same sets and scores, and no point scores."""
    import dataclasses

    onnx = pytest.importorskip("onnx")
    import onnxruntime as ort

    from service.models import load_models

    net = load_models(MODELS).rankers["pssn"].networks[2]
    graph = onnx.load(str(MODELS / "pssn_2f.onnx"))
    assert graph.graph.output[-1].name == "point_scores"
    graph.graph.output.pop()
    old = dataclasses.replace(net, session=ort.InferenceSession(graph.SerializeToString()))
    cloud = objects["box"]
    feature = np.random.default_rng(0).normal(size=768).astype(np.float32)
    args = (cloud.points.astype(np.float32), feature, cloud.normals.astype(np.float32))
    sets, scores, point_scores = old.run(*args)
    new_sets, new_scores, new_points = net.run(*args)
    assert point_scores is None and new_points is not None and len(sets) > 0
    assert np.array_equal(sets, new_sets) and np.allclose(scores, new_scores, atol=1e-6)


@pytest.fixture(scope="module")
def shipped_client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[UniGraspClient]:
    with models_client(MODELS, tmp_path_factory.mktemp("shipped-server")) as c:
        yield c


@pytest.mark.parametrize("hand", ["panda-hand", "allegro-3f", "allegro", "inspire-hand"])
def test_the_service_grasps_with_the_shipped_network_by_default(shipped_client: UniGraspClient,
                                                                uploads: dict[str, Upload],
                                                                objects: dict[str, Obj], hand: str) -> None:
    """Over HTTP, a real uvicorn process on models/: registration embeds the hand, a request without a
    method is answered by the network, and its ranked sets survive the server's IK and collision checks."""
    up, o = uploads[hand], objects["box"]
    h = shipped_client.register_hand(up.data, filename=up.filename, options=up.options)
    assert h["embedding"] is not None and h["embedding"]["dim"] == 768
    res = shipped_client.grasps(h["id"], o.points, o.normals, top_k=3, timeout_ms=5000, support_plane=TABLE)
    assert res["model"]["name"] == "unigrasp-pssn"
    assert res["stats"]["candidates"] > 0 and len(res["grasps"]) >= 1, res["stats"]
    k = {"panda-hand": 2, "allegro-3f": 3, "allegro": 4, "inspire-hand": 5}[hand]
    for g in res["grasps"]:
        assert len(g["contacts"]) == k and g["ik_error_mm"] <= 5.0
