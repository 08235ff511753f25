"""The hand store: what survives a restart and what replicas share.

A record per (tenant, hand id): the Hand as the API returns it, the options it was registered with,
the uploaded bundle's bytes (so a restarted or other server rebuilds the hand without a re-upload)
and the hand feature once a gripper encoder exists. Two implementations with one interface:
:class:`~service.store.sqlite.SQLiteStore` (the default, one file) and
:class:`~service.store.redis.RedisStore` (several replicas). Every method is blocking: the app calls
them from worker threads.
"""

from __future__ import annotations

import json
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class HandRecord:
    """One registered hand. ``hand`` is the API's Hand object (``id`` and ``created_at`` included);
    ``options`` the registration options; ``filename`` the upload's name (it tells its type)."""

    tenant: str
    id: str
    filename: str
    options: dict[str, Any]
    hand: dict[str, Any]
    created_at: str

    def to_json(self) -> str:
        return json.dumps({"tenant": self.tenant, "id": self.id, "filename": self.filename, "options": self.options,
                           "hand": self.hand, "created_at": self.created_at}, sort_keys=True)

    @classmethod
    def from_json(cls, text: str | bytes) -> HandRecord:
        d = json.loads(text)
        return cls(d["tenant"], d["id"], d["filename"], d["options"], d["hand"], d["created_at"])


class StoreError(RuntimeError):
    """The store cannot be reached or refused an operation (the service answers 503)."""


class HandStore(ABC):
    """Hands by (tenant, id). ``add`` is atomic: of concurrent adds of one (tenant, id), exactly one wins."""

    kind: str = ""

    @abstractmethod
    def add(self, record: HandRecord, bundle: bytes) -> bool:
        """Store a new hand; False (and nothing changed) when (tenant, id) is already there."""

    @abstractmethod
    def get(self, tenant: str, hand_id: str) -> HandRecord | None: ...

    @abstractmethod
    def bundle(self, tenant: str, hand_id: str) -> bytes | None:
        """The uploaded bytes of a hand, or None."""

    @abstractmethod
    def list(self, tenant: str) -> list[HandRecord]:
        """The tenant's hands, oldest first."""

    @abstractmethod
    def delete(self, tenant: str, hand_id: str) -> bool:
        """Remove a hand; False when there was none."""

    @abstractmethod
    def set_embedding(self, tenant: str, hand_id: str, embedding: bytes) -> None: ...

    @abstractmethod
    def embedding(self, tenant: str, hand_id: str) -> bytes | None: ...

    @abstractmethod
    def count(self) -> int:
        """Hands stored, all tenants."""

    @abstractmethod
    def ping(self) -> None:
        """Raise StoreError unless the store answers."""

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release connections."""
