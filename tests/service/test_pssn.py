"""method=pssn end to end: models exported from random weights into a folder, a real uvicorn server loading
them from UNIGRASP_MODELS_DIR, and the serving path importing with torch hidden from the import system."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path

import pytest
from conftest import TABLE, Obj, Upload
from servers import ROOT, models_client

from tests.hiding import hide_imports
from unigrasp.client import UniGraspClient

FILES = ["gripper_encoder.onnx", "pssn_2f.onnx", "pssn_3f.onnx"]


@pytest.fixture(scope="module")
def models_dir(untrained_models: Path) -> Path:
    """The session's random-weight export (tests/conftest.py), shared with the export tests."""
    return untrained_models


@pytest.fixture(scope="module")
def pssn_client(models_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Iterator[UniGraspClient]:
    with models_client(models_dir, tmp_path_factory.mktemp("pssn-server")) as c:
        yield c


def test_ready_lists_the_models_and_pssn_is_the_default(pssn_client: UniGraspClient) -> None:
    r = pssn_client.ready()
    assert r["status"] == "ready" and r["reasons"] == []
    assert sorted(r["models"]) == FILES and r["methods"] == ["baseline", "pssn"]
    m = pssn_client.models()
    assert m["default_method"] == "pssn" and m["pssn"]["finger_counts"] == [2, 3]
    assert m["pssn"]["name"] == "unigrasp-pssn" and m["gripper_encoder"]["name"] == "unigrasp-gripper-encoder"
    assert {e["file"] for e in m["manifest"]["models"]} == set(FILES)


@pytest.mark.parametrize("hand", ["proc-2f", "proc-3f"])
def test_registration_embeds_and_pssn_answers(pssn_client: UniGraspClient, uploads: dict[str, Upload],
                                              objects: dict[str, Obj], hand: str) -> None:
    up, o = uploads[hand], objects["box"]
    h = pssn_client.register_hand(up.data, filename=up.filename, options=up.options)
    assert h["embedding"] is not None and h["embedding"]["dim"] == 768
    res = pssn_client.grasps(h["id"], o.points, o.normals, top_k=3, timeout_ms=5000, support_plane=TABLE)
    assert res["model"]["name"] == "unigrasp-pssn"  # the default once a model is present
    k = 2 if hand == "proc-2f" else 3
    # the network's unmasked sets at K = 64 (random weights may keep none: the masks test the cloud's own
    # normals; the shipped models' answers are tested in test_shipped_models.py), then the baseline's while
    # grasps are missing: the network's come first
    sources = [g["source"] for g in res["grasps"]]
    assert set(sources) <= {"pssn", "baseline"} and sources == sorted(sources, key=lambda s: s != "pssn")
    assert res["stats"]["candidates"] > 64 or len(res["grasps"]) == 3
    for g in res["grasps"]:
        idx = [c["index"] for c in g["contacts"]]
        assert len(idx) == k and max(idx) < len(o.points)
    base = pssn_client.grasps(h["id"], o.points, o.normals, top_k=1, method="baseline", timeout_ms=5000,
                              support_plane=TABLE)
    assert base["model"]["name"] == "unigrasp-baseline"


HIDE_TORCH = hide_imports("torch") + textwrap.dedent("""
    import json
    from pathlib import Path

    import unigrasp.inference.network_io, unigrasp.inference.pssn, unigrasp.inference.sessions
    import service.app, service.models
    service.app.create_app()
    out = {"torch_loaded": [m for m in sys.modules if m == "torch" or m.startswith("torch.")]}
    if len(sys.argv) > 1:
        import numpy as np
        import trimesh
        from unigrasp.clouds.render import render_cloud
        from unigrasp.grasp.oracle import Cloud
        from unigrasp.hands.model.loader import load_hand
        from unigrasp.hands.sources.procedural import generate_gripper
        from unigrasp.inference.hands import prepare_hand

        models = service.models.load_models(Path(sys.argv[1]))
        name, urdf = generate_gripper(6)  # 2 fingers
        prepared = prepare_hand(load_hand(urdf.encode(), filename=name + ".urdf"), models.embedder)
        box = trimesh.creation.box(extents=(0.05, 0.04, 0.08))
        box.apply_translation([0.3, -0.1, 0.04])  # on the table (z = 0), placed as the service tests' box
        c = render_cloud(box, 2048, seed=0)
        r = models.ranker("pssn").rank(prepared, Cloud(c.points, c.normals), seed=0)
        out.update(problems=models.problems, methods=sorted(models.rankers), sets=list(r.sets.shape),
                   embedding=list(prepared.embedding.shape))
        out["torch_loaded"] += [m for m in sys.modules if m == "torch" or m.startswith("torch.")]
    print(json.dumps(out))
""")


def _hidden(*args: str) -> dict[str, object]:
    p = subprocess.run([sys.executable, "-c", HIDE_TORCH, *args], cwd=ROOT, capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    return dict(json.loads(p.stdout.strip().splitlines()[-1]))


def test_serving_modules_import_with_torch_hidden() -> None:
    assert _hidden()["torch_loaded"] == []


def test_models_load_and_rank_with_torch_hidden(models_dir: Path) -> None:
    out = _hidden(str(models_dir))
    assert out["torch_loaded"] == [] and out["problems"] == [] and out["methods"] == ["baseline", "pssn"]
    assert out["embedding"] == [768] and out["sets"][1] == 2 and 0 < out["sets"][0] <= 64  # type: ignore[index]
