"""Keys and tenants: with UNIGRASP_API_KEYS every /v1 call needs a key, and a tenant sees only its hands."""

from __future__ import annotations

from collections.abc import Iterator

import httpx
import pytest
from conftest import Upload
from servers import Server


@pytest.fixture(scope="module")
def keyed(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    d = tmp_path_factory.mktemp("keyed")
    s = Server({"UNIGRASP_DATA_DIR": str(d / "data"), "UNIGRASP_API_KEYS": "alpha-key, beta-key"}, d / "server.log")
    yield s
    s.stop()


def _client(s: Server, key: str | None) -> httpx.Client:
    return httpx.Client(base_url=s.url, headers={"Authorization": f"Bearer {key}"} if key else {}, timeout=60)


def test_keys_are_required_on_v1_but_not_on_health(keyed: Server) -> None:
    with _client(keyed, None) as c:
        for method, path in (("GET", "/v1/hands"), ("GET", "/v1/models"), ("POST", "/v1/hands"),
                             ("GET", "/v1/hands/h_x"), ("DELETE", "/v1/hands/h_x"), ("POST", "/v1/hands/h_x/grasps")):
            r = c.request(method, path)
            assert r.status_code == 401, (method, path, r.text)
            assert "Bearer" in r.json()["detail"] and r.headers["www-authenticate"] == "Bearer"
        assert c.get("/healthz").status_code == 200 and c.get("/readyz").status_code == 200
    with _client(keyed, "gamma-key") as c:
        r = c.get("/v1/hands")
        assert r.status_code == 401 and "not valid" in r.json()["detail"]


def test_a_tenant_sees_only_its_hands(keyed: Server, uploads: dict[str, Upload]) -> None:
    up = uploads["proc-2f"]
    with _client(keyed, "alpha-key") as a, _client(keyed, "beta-key") as b:
        r = a.post("/v1/hands", files={"file": (up.filename, up.data)})
        assert r.status_code == 201
        hid = r.json()["id"]
        assert [h["id"] for h in a.get("/v1/hands").json()["hands"]] == [hid]
        assert b.get("/v1/hands").json()["hands"] == []
        for r in (b.get(f"/v1/hands/{hid}"), b.delete(f"/v1/hands/{hid}"),
                  b.post(f"/v1/hands/{hid}/grasps", json={"points": [[0.0, 0.0, 0.0]] * 64})):
            assert r.status_code == 404, r.text  # not 403: another tenant's hand does not exist for you
        assert a.get(f"/v1/hands/{hid}").status_code == 200  # untouched by b's attempts
        # the same content registered by b is b's own hand (the same content id), and deleting it leaves a's
        r = b.post("/v1/hands", files={"file": (up.filename, up.data)})
        assert r.status_code == 201 and r.json()["id"] == hid
        assert b.delete(f"/v1/hands/{hid}").status_code == 204
        assert a.get(f"/v1/hands/{hid}").status_code == 200
        assert b.get(f"/v1/hands/{hid}").status_code == 404
