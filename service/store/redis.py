"""The shared hand store: Redis, so that several replicas serve the same hands.

Keys (prefix ``unigrasp:``): ``hand:{tenant}:{id}`` the record (JSON), ``bundle:{tenant}:{id}`` the
upload, ``emb:{tenant}:{id}`` the hand feature, ``hands:{tenant}`` a sorted set of ids by creation
time. The bundle is written before the record, and the record with ``SET NX``: a reader that sees a
record always finds its bundle, and of concurrent registrations of one hand exactly one creates it.
"""

from __future__ import annotations

import contextlib
import time
from typing import Any

from service.store.base import HandRecord, HandStore, StoreError

PREFIX = "unigrasp:"


def _redis() -> Any:
    try:
        import redis
    except ImportError as e:  # pragma: no cover - depends on the install
        raise StoreError("UNIGRASP_REDIS_URL is set but the redis client is not installed: "
                         "pip install 'unigrasp[redis]'") from e
    return redis


class RedisStore(HandStore):
    kind = "redis"

    def __init__(self, url: str) -> None:
        redis = _redis()
        self._errors: tuple[type[BaseException], ...] = (redis.RedisError, OSError)
        try:
            self.r = redis.Redis.from_url(url, socket_timeout=10, socket_connect_timeout=5, health_check_interval=30)
        except (ValueError, *self._errors) as e:
            raise StoreError(f"bad UNIGRASP_REDIS_URL: {e}") from e

    def _call(self, fn: Any, *args: Any) -> Any:
        try:
            return fn(*args)
        except self._errors as e:
            raise StoreError(f"Redis hand store: {e}") from e

    @staticmethod
    def _k(kind: str, tenant: str, hand_id: str = "") -> str:
        return f"{PREFIX}{kind}:{tenant}:{hand_id}" if hand_id else f"{PREFIX}{kind}:{tenant}"

    def add(self, record: HandRecord, bundle: bytes) -> bool:
        t, i = record.tenant, record.id
        if self._call(self.r.exists, self._k("hand", t, i)):
            return False
        self._call(self.r.set, self._k("bundle", t, i), bundle)
        created = bool(self._call(lambda: self.r.set(self._k("hand", t, i), record.to_json(), nx=True)))
        if created:
            self._call(self.r.zadd, self._k("hands", t), {i: time.time()})
        return created

    def get(self, tenant: str, hand_id: str) -> HandRecord | None:
        raw = self._call(self.r.get, self._k("hand", tenant, hand_id))
        return None if raw is None else HandRecord.from_json(raw)

    def bundle(self, tenant: str, hand_id: str) -> bytes | None:
        raw = self._call(self.r.get, self._k("bundle", tenant, hand_id))
        return None if raw is None else bytes(raw)

    def list(self, tenant: str) -> list[HandRecord]:
        ids = self._call(self.r.zrange, self._k("hands", tenant), 0, -1)
        if not ids:
            return []
        raws = self._call(self.r.mget, [self._k("hand", tenant, i.decode()) for i in ids])
        return [HandRecord.from_json(r) for r in raws if r is not None]

    def delete(self, tenant: str, hand_id: str) -> bool:
        n = self._call(self.r.delete, self._k("hand", tenant, hand_id))
        self._call(self.r.delete, self._k("bundle", tenant, hand_id), self._k("emb", tenant, hand_id))
        self._call(self.r.zrem, self._k("hands", tenant), hand_id)
        return bool(n)

    def set_embedding(self, tenant: str, hand_id: str, embedding: bytes) -> None:
        self._call(self.r.set, self._k("emb", tenant, hand_id), embedding)

    def embedding(self, tenant: str, hand_id: str) -> bytes | None:
        raw = self._call(self.r.get, self._k("emb", tenant, hand_id))
        return None if raw is None else bytes(raw)

    def count(self) -> int:
        def total() -> int:
            return sum(int(self.r.zcard(key)) for key in self.r.scan_iter(f"{PREFIX}hands:*"))

        return int(self._call(total))

    def ping(self) -> None:
        self._call(self.r.ping)

    def close(self) -> None:
        with contextlib.suppress(*self._errors):
            self.r.close()
