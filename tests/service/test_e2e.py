"""End to end over HTTP against a real uvicorn process: register hands, grasp rendered objects, and check
every returned grasp with code that shares nothing with the service (tests/service/checks.py)."""

from __future__ import annotations

import signal
from pathlib import Path

import numpy as np
import pytest
from checks import Posed, check_grasp
from conftest import TABLE, Obj, Upload, unpack_to
from servers import Server

from unigrasp.client import APIError, UniGraspClient
from unigrasp.clouds.io import write_cloud

#: (hand, object, timeout_ms, at least this many grasps)
CASES = [("proc-2f", "box", 5000, 1), ("panda-hand", "box", 5000, 3), ("panda-hand", "cylinder", 5000, 1),
         ("allegro-3f", "box", 20000, 1), ("proc-3f", "box", 3000, 0)]


@pytest.mark.parametrize(("hand", "obj", "timeout_ms", "at_least"), CASES)
def test_grasps_check_out_independently(client: UniGraspClient, uploads: dict[str, Upload], objects: dict[str, Obj],
                                        tmp_path: Path, hand: str, obj: str, timeout_ms: int, at_least: int) -> None:
    up, o = uploads[hand], objects[obj]
    h = client.register_hand(up.data, filename=up.filename, options=up.options)
    res = client.grasps(h["id"], o.points, o.normals, top_k=3, timeout_ms=timeout_ms, support_plane=TABLE)
    st = res["stats"]
    assert res["hand_id"] == h["id"] and res["model"]["name"] == "unigrasp-baseline"
    assert len(res["grasps"]) >= at_least, st
    assert st["candidates"] >= st["force_closure"] >= st["ik_solved"] >= st["collision_free"] >= len(res["grasps"])
    assert res["candidates_evaluated"] >= len(res["grasps"])
    assert set(res["timing_ms"]) == {"preprocess", "network", "ik", "total"}
    posed = Posed(unpack_to(up, tmp_path / "bundle"))
    for rank, g in enumerate(res["grasps"], start=1):
        assert g["rank"] == rank
        check_grasp(posed, h, g, o.points, o.normals, TABLE)
    scores = [g["score"] for g in res["grasps"]]
    assert scores == sorted(scores, reverse=True)


def test_registration_is_idempotent_and_listed(client: UniGraspClient, uploads: dict[str, Upload]) -> None:
    up = uploads["proc-2f"]
    first, s1 = client.register_hand_status(up.data, filename=up.filename)
    again, s2 = client.register_hand_status(up.data, filename=up.filename)
    assert s2 == 200 and again == first and s1 in (200, 201)  # 200 when an earlier test registered it
    other, s3 = client.register_hand_status(up.data, filename=up.filename, options={"name": "renamed"})
    assert s3 == 201 and other["id"] != first["id"] and other["name"] == "renamed"
    assert {first["id"], other["id"]} <= {h["id"] for h in client.hands()}
    assert client.hand(first["id"]) == first
    assert first["embedding"] is None and first["n_fingers"] == 2
    assert first["id"].startswith("h_") and first["created_at"].endswith("Z")
    client.delete_hand(other["id"])
    with pytest.raises(APIError) as e:
        client.hand(other["id"])
    assert e.value.status == 404


def test_cloud_file_and_json_agree(client: UniGraspClient, uploads: dict[str, Upload], objects: dict[str, Obj],
                                   tmp_path: Path) -> None:
    up, o = uploads["panda-hand"], objects["box"]
    h = client.register_hand(up.data, filename=up.filename, options=up.options)
    path = tmp_path / "box.ply"
    write_cloud(path, o.points, o.normals)
    a = client.grasps(h["id"], o.points, o.normals, top_k=2, timeout_ms=20000, seed=3)
    b = client.grasps_file(h["id"], path, top_k=2, timeout_ms=20000, seed=3)
    assert [[c["index"] for c in g["contacts"]] for g in a["grasps"]] == \
        [[c["index"] for c in g["contacts"]] for g in b["grasps"]]
    assert len(a["grasps"]) == 2


def test_more_points_than_L_and_no_normals(client: UniGraspClient, uploads: dict[str, Upload],
                                           objects: dict[str, Obj], tmp_path: Path) -> None:
    """5000 points are reduced to 2048 by FPS, normals estimated; indices refer to the points as sent."""
    up = uploads["panda-hand"]
    h = client.register_hand(up.data, filename=up.filename, options=up.options)
    rng = np.random.default_rng(0)
    o = objects["box"]
    pts = np.vstack([o.points, o.points[rng.integers(0, len(o.points), 2952)] + rng.normal(0, 1e-4, (2952, 3))])
    res = client.grasps(h["id"], pts, None, top_k=2, timeout_ms=20000, support_plane=TABLE)
    assert len(res["grasps"]) >= 1
    posed = Posed(unpack_to(up, tmp_path / "bundle"))
    for g in res["grasps"]:
        check_grasp(posed, h, g, pts, None, TABLE)


def test_ranked_sets_without_ik(client: UniGraspClient, uploads: dict[str, Upload], objects: dict[str, Obj]) -> None:
    up, o = uploads["panda-hand"], objects["box"]
    h = client.register_hand(up.data, filename=up.filename, options=up.options)
    res = client.grasps(h["id"], o.points, o.normals, top_k=5, ik=False)
    assert len(res["grasps"]) == 5 and res["candidates_evaluated"] == 0
    assert all(g["hand_pose"] is None and g["joint_positions"] is None for g in res["grasps"])


@pytest.mark.parametrize(("body", "status", "words"), [
    ({"points": [[0.0, 0.0, 0.0]] * 10}, 400, "at least 64"),
    ({"points": [[0.0, 0.0]] * 100}, 400, "shape"),
    ({"points": "nope"}, 422, "points"),
    ({"points": [[1.0, 2.0, 3.0]] * 100, "top_k": 500}, 422, "top_k"),
    ({"points": [[1.0, 2.0, 3.0]] * 100, "mystery": 1}, 422, "mystery"),
    ({"points": [[1.0, 2.0, 3.0]] * 100, "method": "pssn"}, 409, "baseline"),
])
def test_bad_grasp_requests(client: UniGraspClient, uploads: dict[str, Upload], body: dict[str, object], status: int,
                            words: str) -> None:
    up = uploads["proc-2f"]
    h = client.register_hand(up.data, filename=up.filename)
    r = client.http.post(f"/v1/hands/{h['id']}/grasps", json=body)
    assert r.status_code == status, r.text
    assert r.headers["content-type"] == "application/problem+json"
    assert words in r.json()["detail"]


def test_units_check_and_nan(client: UniGraspClient, uploads: dict[str, Upload], objects: dict[str, Obj]) -> None:
    up = uploads["proc-2f"]
    h = client.register_hand(up.data, filename=up.filename)
    with pytest.raises(APIError) as e:
        client.grasps(h["id"], objects["box"].points * 1000)
    assert e.value.status == 422 and "millimetres" in e.value.detail
    pts = objects["box"].points.copy()
    pts[7, 1] = np.nan
    r = client.http.post(f"/v1/hands/{h['id']}/grasps", content=b'{"points": ' +
                         str(pts.tolist()).replace("nan", "NaN").encode() + b"}",
                         headers={"content-type": "application/json"})
    assert r.status_code == 400 and ("finite" in r.text or "NaN" in r.text), r.text
    r = client.http.post("/v1/hands/h_unknown/grasps", json={"points": objects["box"].points.tolist()})
    assert r.status_code == 404 and "GET /v1/hands" in r.json()["detail"]
    r = client.http.post(f"/v1/hands/{h['id']}/grasps", content=b"points", headers={"content-type": "text/plain"})
    assert r.status_code == 415


def test_service_endpoints(client: UniGraspClient) -> None:
    assert client.health() == {"status": "ok"}
    ready = client.ready()
    assert ready["status"] == "ready" and ready["store"] == "sqlite" and ready["methods"] == ["baseline"]
    assert ready["models"] == [] and ready["reasons"] == []
    models = client.models()
    assert models["default_method"] == "baseline" and models["manifest"] is None
    text = client.metrics()
    for name in ("unigrasp_requests_total", "unigrasp_request_seconds_bucket", "unigrasp_requests_in_flight",
                 "unigrasp_hands_registered", "unigrasp_embedding_cache_hits_total",
                 "unigrasp_embedding_cache_misses_total", "unigrasp_ik_candidates_total",
                 "unigrasp_ik_successes_total"):
        assert name in text, name
    assert 'route="/v1/hands/{hand_id}/grasps"' in text


def test_restart_serves_the_same_hands(tmp_path: Path, uploads: dict[str, Upload], objects: dict[str, Obj]) -> None:
    env = {"UNIGRASP_DATA_DIR": str(tmp_path / "data")}
    up, o = uploads["panda-hand"], objects["box"]
    s = Server(env, tmp_path / "a.log")
    try:
        with UniGraspClient(s.url) as c:
            h = c.register_hand(up.data, filename=up.filename, options=up.options)
    finally:
        s.stop(signal.SIGKILL)  # an unclean stop: the registration must already be on disk
    s = Server(env, tmp_path / "b.log")
    try:
        with UniGraspClient(s.url) as c:
            assert [x["id"] for x in c.hands()] == [h["id"]]
            res = c.grasps(h["id"], o.points, o.normals, top_k=1, timeout_ms=20000, support_plane=TABLE)
            assert len(res["grasps"]) == 1
            check_grasp(Posed(unpack_to(up, tmp_path / "bundle")), h, res["grasps"][0], o.points, o.normals, TABLE)
            assert "unigrasp_embedding_cache_misses_total 1.0" in c.metrics()
    finally:
        s.stop()
