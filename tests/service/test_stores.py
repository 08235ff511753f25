"""The hand store interface, on a real SQLite file and a real Redis server."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from pathlib import Path

import pytest
from servers import Redis

from service.store.base import HandRecord, HandStore, StoreError
from service.store.redis import RedisStore
from service.store.sqlite import SQLiteStore


def _rec(tenant: str, i: int, t: str = "2026-12-15T00:00:00Z") -> HandRecord:
    return HandRecord(tenant, f"h_{i:04d}", f"hand{i}.urdf", {"name": f"n{i}"}, {"id": f"h_{i:04d}", "n": i}, t)


@pytest.fixture(params=["sqlite", "redis"])
def store(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[HandStore]:
    if request.param == "sqlite":
        s: HandStore = SQLiteStore(tmp_path / "hands.sqlite3")
    else:
        r = Redis(tmp_path)
        request.addfinalizer(r.stop)
        s = RedisStore(r.url)
    yield s
    s.close()


def test_add_get_list_delete(store: HandStore) -> None:
    store.ping()
    assert store.count() == 0 and store.list("t1") == []
    assert store.add(_rec("t1", 1, "2026-12-15T00:00:01Z"), b"bundle-1")
    assert store.add(_rec("t1", 2, "2026-12-15T00:00:02Z"), b"\x00\xffbinary")
    assert not store.add(_rec("t1", 1), b"other bytes")  # known: nothing changes
    assert store.bundle("t1", "h_0001") == b"bundle-1"
    assert store.bundle("t1", "h_0002") == b"\x00\xffbinary"
    assert store.add(_rec("t2", 1), b"t2's")
    assert store.get("t1", "h_0001") == _rec("t1", 1, "2026-12-15T00:00:01Z")
    assert [r.id for r in store.list("t1")] == ["h_0001", "h_0002"]
    assert [r.id for r in store.list("t2")] == ["h_0001"]
    assert store.count() == 3
    assert store.embedding("t1", "h_0001") is None
    store.set_embedding("t1", "h_0001", b"\x01\x02")
    assert store.embedding("t1", "h_0001") == b"\x01\x02"
    assert store.delete("t1", "h_0001") and not store.delete("t1", "h_0001")
    assert store.get("t1", "h_0001") is None and store.bundle("t1", "h_0001") is None
    assert store.get("t2", "h_0001") is not None  # other tenant untouched
    assert store.count() == 2


def test_concurrent_adds_of_one_hand_make_one(store: HandStore) -> None:
    wins: list[bool] = []
    lock = threading.Lock()

    def add() -> None:
        ok = store.add(_rec("t", 7), b"x")
        with lock:
            wins.append(ok)

    threads = [threading.Thread(target=add) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(wins) == [False] * 7 + [True]
    assert store.count() == 1


def test_sqlite_survives_reopen(tmp_path: Path) -> None:
    s = SQLiteStore(tmp_path / "h.sqlite3")
    s.add(_rec("t", 1), b"b")
    s.close()
    s = SQLiteStore(tmp_path / "h.sqlite3")
    assert s.bundle("t", "h_0001") == b"b"
    assert s.path.with_name("h.sqlite3-wal").exists() or (tmp_path / "h.sqlite3").stat().st_size > 0
    s.close()


def test_unreachable_redis_is_a_store_error() -> None:
    s = RedisStore("redis://127.0.0.1:1/0")
    with pytest.raises(StoreError):
        s.ping()
