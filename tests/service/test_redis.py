"""Two server processes sharing one real Redis: a hand registered on one is served by the other."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from checks import Posed, check_grasp
from conftest import TABLE, Obj, Upload, unpack_to
from servers import Redis, Server


@pytest.fixture(scope="module")
def pair(tmp_path_factory: pytest.TempPathFactory, redis_server: Redis) -> Iterator[tuple[Server, Server]]:
    d = tmp_path_factory.mktemp("pair")
    a = Server({"UNIGRASP_DATA_DIR": str(d / "a"), "UNIGRASP_REDIS_URL": redis_server.url}, d / "a.log")
    b = Server({"UNIGRASP_DATA_DIR": str(d / "b"), "UNIGRASP_REDIS_URL": redis_server.url}, d / "b.log")
    yield a, b
    a.stop()
    b.stop()


def test_replicas_share_hands(pair: tuple[Server, Server], uploads: dict[str, Upload], objects: dict[str, Obj],
                              tmp_path: Path) -> None:
    a, b = pair
    up, o = uploads["panda-hand"], objects["box"]
    with httpx.Client(base_url=a.url, timeout=60) as ca, httpx.Client(base_url=b.url, timeout=60) as cb:
        assert ca.get("/readyz").json()["store"] == "redis"
        r = ca.post("/v1/hands", files={"file": (up.filename, up.data)}, data={"options": __import__("json").dumps(
            up.options)})
        assert r.status_code == 201, r.text
        hand = r.json()
        assert cb.get(f"/v1/hands/{hand['id']}").json() == hand
        assert hand["id"] in [h["id"] for h in cb.get("/v1/hands").json()["hands"]]
        r = cb.post(f"/v1/hands/{hand['id']}/grasps", json={
            "points": o.points.tolist(), "normals": o.normals.tolist(), "top_k": 2, "timeout_ms": 20000,
            "support_plane": {"normal": [0, 0, 1], "offset": 0}})
        assert r.status_code == 200, r.text
        grasps = r.json()["grasps"]
        assert len(grasps) >= 1
        posed = Posed(unpack_to(up, tmp_path / "bundle"))
        for g in grasps:
            check_grasp(posed, hand, g, o.points, o.normals, TABLE)
        assert "unigrasp_embedding_cache_misses_total 1.0" in cb.get("/metrics").text  # b built it from Redis
        assert cb.delete(f"/v1/hands/{hand['id']}").status_code == 204
        assert ca.get(f"/v1/hands/{hand['id']}").status_code == 404
        r = ca.post(f"/v1/hands/{hand['id']}/grasps", json={"points": o.points.tolist()})
        assert r.status_code == 404  # a's cached copy does not outlive the deletion


def test_concurrent_registration_makes_one_hand(pair: tuple[Server, Server], uploads: dict[str, Upload]) -> None:
    a, b = pair
    up = uploads["proc-3f"]
    statuses: list[int] = []
    ids: list[str] = []
    lock = threading.Lock()

    def register(url: str) -> None:
        r = httpx.post(url + "/v1/hands", files={"file": (up.filename, up.data)}, timeout=60)
        with lock:
            statuses.append(r.status_code)
            ids.append(r.json()["id"])

    threads = [threading.Thread(target=register, args=(s.url,)) for s in (a, b, a, b, a, b)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(statuses) == [200] * 5 + [201], statuses
    assert len(set(ids)) == 1
    listed = httpx.get(b.url + "/v1/hands").json()["hands"]
    assert [h["id"] for h in listed].count(ids[0]) == 1
