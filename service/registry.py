"""Registered hands: content-derived ids, the store, and a bounded in-memory cache of prepared hands.

Registration loads the upload with the service's limits, prepares the hand once (configurations,
surface clouds, IK and collision tables, the hand feature when an encoder exists), then stores the
bundle so that a restarted server, or another replica on the same Redis, rebuilds it on first use
without a re-upload. A process registers one content once even when several requests race (a lock per
id); across processes the store's atomic ``add`` decides who created it.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import threading
import time
import weakref
from collections import OrderedDict
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from service.errors import ServiceError
from service.metrics import Metrics
from service.schemas import HandOptions as HandOptionsIn
from service.store.base import HandRecord, HandStore
from unigrasp.hands.model.hand import Hand
from unigrasp.hands.model.loader import load_hand
from unigrasp.hands.model.options import ContactFrameSpec, HandOptions
from unigrasp.hands.upload.bundle import open_bundle
from unigrasp.hands.upload.limits import BundleLimits
from unigrasp.inference.hands import HandEmbedder, PreparedHand, prepare_hand

ID_PREFIX = "h_"


class _IdLock:
    """A lock per hand id, alive while someone holds it (kept in a WeakValueDictionary: no growth)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()

    def __enter__(self) -> None:
        self._lock.acquire()

    def __exit__(self, *exc: object) -> None:
        self._lock.release()


def hand_id(data: bytes, options: HandOptionsIn) -> str:
    """The id of an upload: a hash of its bytes and its options (canonical JSON)."""
    canon = json.dumps(options.model_dump(mode="json", exclude_defaults=True), sort_keys=True, separators=(",", ":"))
    h = hashlib.sha256(b"unigrasp-hand-v1\0" + canon.encode() + b"\0" + data)
    return ID_PREFIX + h.hexdigest()[:32]


def core_options(options: HandOptionsIn) -> HandOptions:
    return HandOptions(
        name=options.name,
        fingers=tuple(options.fingers) if options.fingers else None,
        root_link=options.root_link,
        contact_frames={k: ContactFrameSpec(v.offset, v.normal)
                        for k, v in options.contact_frames.items()},
    )


def hand_json(hand: Hand, hid: str, created_at: str, prepared: PreparedHand) -> dict[str, Any]:
    """The API's Hand object."""
    emb = None
    if prepared.embedding is not None:
        emb = {"dim": int(prepared.embedding.size), "configurations": len(prepared.configurations),
               "ms": round(float(prepared.embedding_ms or 0.0), 1)}
    warnings = hand.info.get("warnings", [])
    return {
        "id": hid,
        "name": hand.name,
        "format": hand.format,
        "dof": hand.dof,
        "n_fingers": hand.n_fingers,
        "fingers": [{"name": f.name, "tip_link": f.tip_link, "joints": list(f.joints)} for f in hand.fingers],
        "joints": [{"name": j.name, "type": j.type, "lower": j.lower, "upper": j.upper,
                    "mimic": None if j.mimic is None else {"joint": j.mimic[0], "multiplier": j.mimic[1],
                                                           "offset": j.mimic[2]}} for j in hand.joints],
        "embedding": emb,
        "warnings": [str(w) for w in warnings] if isinstance(warnings, list) else [],
        "created_at": created_at,
    }


class HandRegistry:
    """Hands of every tenant: the store plus an LRU of prepared hands keyed by id (ids are content hashes,
    so one prepared hand serves every tenant that registered the same content)."""

    def __init__(self, store: HandStore, limits: BundleLimits, workdir: Path, cache_size: int, metrics: Metrics,
                 embedder: HandEmbedder | None = None) -> None:
        self.store, self.limits, self.workdir, self.metrics = store, limits, Path(workdir), metrics
        self.embedder = embedder
        self.cache_size = cache_size
        self._cache: OrderedDict[str, PreparedHand] = OrderedDict()
        self._lock = threading.Lock()
        self._id_locks: weakref.WeakValueDictionary[str, _IdLock] = weakref.WeakValueDictionary()
        shutil.rmtree(self.workdir, ignore_errors=True)  # uploads left by a killed process
        self.workdir.mkdir(parents=True, exist_ok=True)

    # ------------------------------------------------------------ cache
    def _cached(self, hid: str) -> PreparedHand | None:
        with self._lock:
            p = self._cache.get(hid)
            if p is not None:
                self._cache.move_to_end(hid)
            return p

    def _remember(self, hid: str, prepared: PreparedHand) -> None:
        with self._lock:
            self._cache[hid] = prepared
            self._cache.move_to_end(hid)
            while len(self._cache) > self.cache_size:
                self._cache.popitem(last=False)

    def _id_lock(self, hid: str) -> _IdLock:
        with self._lock:
            lock = self._id_locks.get(hid)
            if lock is None:
                lock = self._id_locks[hid] = _IdLock()
            return lock

    def cached_ids(self) -> list[str]:
        with self._lock:
            return list(self._cache)

    # ------------------------------------------------------------ building
    def _build(self, data: bytes, filename: str, options: HandOptionsIn) -> PreparedHand:
        with open_bundle(data, filename, limits=self.limits, workdir=self.workdir) as bundle:
            hand = load_hand(bundle, core_options(options))
        return prepare_hand(hand, self.embedder)

    def _with_stored_embedding(self, tenant: str, hid: str, prepared: PreparedHand) -> None:
        if self.embedder is None:
            return
        raw = self.store.embedding(tenant, hid)
        if raw is not None and prepared.embedding is None:
            prepared.embedding = np.frombuffer(raw, dtype=np.float32).copy()

    # ------------------------------------------------------------ API
    def register(self, tenant: str, data: bytes, filename: str, options: HandOptionsIn,
                 now: Callable[[], datetime] = lambda: datetime.now(UTC)) -> tuple[dict[str, Any], bool]:
        """Register an upload for a tenant -> (Hand JSON, created). Bad uploads raise the core's errors."""
        hid = hand_id(data, options)
        with self._id_lock(hid):
            known = self.store.get(tenant, hid)
            if known is not None:
                return known.hand, False
            prepared = self._cached(hid)
            if prepared is None:
                prepared = self._build(data, filename, options)
            created_at = now().strftime("%Y-%m-%dT%H:%M:%SZ")
            rec = HandRecord(tenant, hid, filename, options.model_dump(mode="json", exclude_defaults=True),
                             hand_json(prepared.hand, hid, created_at, prepared), created_at)
            created = self.store.add(rec, data)
            if prepared.embedding is not None and created:
                self.store.set_embedding(tenant, hid, prepared.embedding.astype(np.float32).tobytes())
            self._remember(hid, prepared)
        if not created:  # another replica won the race: answer with its record
            other = self.store.get(tenant, hid)
            if other is not None:
                return other.hand, False
        return rec.hand, created

    def record(self, tenant: str, hid: str) -> HandRecord:
        rec = self.store.get(tenant, hid)
        if rec is None:
            raise ServiceError(404, f"no hand {hid!r} is registered for this key; GET /v1/hands lists yours",
                               "unknown-hand")
        return rec

    def prepared(self, tenant: str, hid: str) -> tuple[HandRecord, PreparedHand, bool]:
        """The tenant's hand ready for grasping -> (record, prepared, cache hit). Rebuilt from the store on a
        miss (a restart, another replica's registration, or eviction)."""
        rec = self.record(tenant, hid)
        hit = self._cached(hid)
        if hit is not None:
            self.metrics.cache_hits.inc()
            return rec, hit, True
        self.metrics.cache_misses.inc()
        with self._id_lock(hid):
            again = self._cached(hid)
            if again is not None:
                return rec, again, True
            data = self.store.bundle(tenant, hid)
            if data is None:
                raise ServiceError(404, f"hand {hid!r} was deleted meanwhile", "unknown-hand")
            t0 = time.perf_counter()
            prepared = self._build(data, rec.filename, HandOptionsIn.model_validate(rec.options))
            prepared.timing_ms["rebuild"] = (time.perf_counter() - t0) * 1e3
            self._with_stored_embedding(tenant, hid, prepared)
            self._remember(hid, prepared)
        return rec, prepared, False

    def delete(self, tenant: str, hid: str) -> None:
        if not self.store.delete(tenant, hid):
            raise ServiceError(404, f"no hand {hid!r} is registered for this key", "unknown-hand")
        # The prepared hand may serve another tenant with the same content; it ages out of the LRU.
