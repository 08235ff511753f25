"""Hand stores: SQLite by default, Redis when ``UNIGRASP_REDIS_URL`` is set."""

from __future__ import annotations

from service.config import Settings
from service.store.base import HandRecord, HandStore, StoreError

__all__ = ["HandRecord", "HandStore", "StoreError", "open_store"]


def open_store(settings: Settings) -> HandStore:
    """The store this deployment's settings name."""
    if settings.redis_url:
        from service.store.redis import RedisStore

        return RedisStore(settings.redis_url)
    from service.store.sqlite import SQLiteStore

    return SQLiteStore(settings.data_dir / "hands.sqlite3")
