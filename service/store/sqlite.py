"""The default hand store: one SQLite file (WAL) under ``UNIGRASP_DATA_DIR``.

WAL keeps readers and the writer out of each other's way and survives an unclean stop: a committed
registration is on disk before the client hears 201. Connections are per thread (sqlite3's rule);
``INSERT OR IGNORE`` on the (tenant, id) key makes concurrent registration of one hand atomic.
"""

from __future__ import annotations

import contextlib
import sqlite3
import threading
from pathlib import Path

from service.store.base import HandRecord, HandStore, StoreError

SCHEMA = """
CREATE TABLE IF NOT EXISTS hands (
    tenant     TEXT NOT NULL,
    id         TEXT NOT NULL,
    record     TEXT NOT NULL,
    bundle     BLOB NOT NULL,
    embedding  BLOB,
    created_at TEXT NOT NULL,
    PRIMARY KEY (tenant, id)
);
CREATE INDEX IF NOT EXISTS hands_by_tenant ON hands (tenant, created_at);
"""


class SQLiteStore(HandStore):
    kind = "sqlite"

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._local = threading.local()
        self._all: list[sqlite3.Connection] = []
        self._lock = threading.Lock()
        with self._conn() as c:
            c.execute("PRAGMA journal_mode=WAL")
            c.executescript(SCHEMA)

    def _conn(self) -> sqlite3.Connection:
        conn = getattr(self._local, "conn", None)
        if conn is None:
            try:
                conn = sqlite3.connect(self.path, timeout=30.0, check_same_thread=False)
                conn.execute("PRAGMA synchronous=NORMAL")
                conn.execute("PRAGMA busy_timeout=30000")
            except sqlite3.Error as e:
                raise StoreError(f"cannot open the hand store {self.path}: {e}") from e
            self._local.conn = conn
            with self._lock:
                self._all.append(conn)
        return conn

    def add(self, record: HandRecord, bundle: bytes) -> bool:
        try:
            with self._conn() as c:
                cur = c.execute(
                    "INSERT OR IGNORE INTO hands (tenant, id, record, bundle, created_at) VALUES (?, ?, ?, ?, ?)",
                    (record.tenant, record.id, record.to_json(), sqlite3.Binary(bundle), record.created_at))
                return cur.rowcount == 1
        except sqlite3.Error as e:
            raise StoreError(f"hand store write failed: {e}") from e

    def _one(self, sql: str, args: tuple[str, ...]) -> tuple[object, ...] | None:
        try:
            row: tuple[object, ...] | None = self._conn().execute(sql, args).fetchone()
            return row
        except sqlite3.Error as e:
            raise StoreError(f"hand store read failed: {e}") from e

    def get(self, tenant: str, hand_id: str) -> HandRecord | None:
        row = self._one("SELECT record FROM hands WHERE tenant = ? AND id = ?", (tenant, hand_id))
        return None if row is None else HandRecord.from_json(str(row[0]))

    def bundle(self, tenant: str, hand_id: str) -> bytes | None:
        row = self._one("SELECT bundle FROM hands WHERE tenant = ? AND id = ?", (tenant, hand_id))
        return None if row is None else bytes(row[0])  # type: ignore[call-overload]

    def list(self, tenant: str) -> list[HandRecord]:
        try:
            rows = self._conn().execute(
                "SELECT record FROM hands WHERE tenant = ? ORDER BY created_at, id", (tenant,)).fetchall()
        except sqlite3.Error as e:
            raise StoreError(f"hand store read failed: {e}") from e
        return [HandRecord.from_json(r[0]) for r in rows]

    def delete(self, tenant: str, hand_id: str) -> bool:
        try:
            with self._conn() as c:
                return c.execute("DELETE FROM hands WHERE tenant = ? AND id = ?", (tenant, hand_id)).rowcount == 1
        except sqlite3.Error as e:
            raise StoreError(f"hand store write failed: {e}") from e

    def set_embedding(self, tenant: str, hand_id: str, embedding: bytes) -> None:
        try:
            with self._conn() as c:
                c.execute("UPDATE hands SET embedding = ? WHERE tenant = ? AND id = ?",
                          (sqlite3.Binary(embedding), tenant, hand_id))
        except sqlite3.Error as e:
            raise StoreError(f"hand store write failed: {e}") from e

    def embedding(self, tenant: str, hand_id: str) -> bytes | None:
        row = self._one("SELECT embedding FROM hands WHERE tenant = ? AND id = ?", (tenant, hand_id))
        return None if row is None or row[0] is None else bytes(row[0])  # type: ignore[call-overload]

    def count(self) -> int:
        row = self._one("SELECT COUNT(*) FROM hands", ())
        return int(row[0]) if row else 0  # type: ignore[call-overload]

    def ping(self) -> None:
        self._one("SELECT 1", ())

    def close(self) -> None:
        with self._lock:
            for c in self._all:
                with contextlib.suppress(sqlite3.Error):
                    c.close()
            self._all.clear()
        self._local = threading.local()
