"""Limits the service enforces itself: request bodies while they stream in, and CPU work at once.

uvicorn puts no cap on a body. :class:`BodyLimit` (pure ASGI) refuses a declared ``Content-Length``
over the route's cap before reading anything, and counts the bytes of a body without one (chunked)
as they arrive, answering 413 the moment the cap is passed; a body that fits is handed on whole.
:class:`WorkLimiter` runs CPU work in threads, at most ``workers`` at once (sized from the CPUs this
process may use), with a bounded queue: when the queue is full the request is answered 503 with
``Retry-After`` instead of waiting without end.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any, TypeVar

import anyio
import anyio.to_thread

from service.errors import PROBLEM, TITLES, ServiceError

Scope = dict[str, Any]
Message = dict[str, Any]
Receive = Callable[[], Any]
Send = Callable[[Message], Any]
T = TypeVar("T")

#: After a body passes its cap, up to this many more bytes are read and dropped so that the client,
#: still sending, can read the 413; past it the connection is closed on it.
DRAIN_BYTES = 8 * 1024 * 1024
#: Bodies of routes without a cap of their own (nothing else takes a body).
DEFAULT_BODY = 64 * 1024


class BodyLimit:
    """ASGI middleware: ``cap(scope)`` gives the most bytes a request body may have."""

    def __init__(self, app: Any, cap: Callable[[Scope], int]) -> None:
        self.app, self.cap = app, cap

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["method"] in ("GET", "HEAD", "OPTIONS", "DELETE"):
            await self.app(scope, receive, send)
            return
        cap = self.cap(scope)
        declared = None
        for k, v in scope.get("headers", ()):
            if k == b"content-length":
                try:
                    declared = int(v)
                except ValueError:
                    await _reply(send, 400, "Content-Length is not a number")
                    return
        if declared is not None and declared > cap:
            if declared <= cap + DRAIN_BYTES:
                await _drain(receive, DRAIN_BYTES + cap)
            await _reply(send, 413, _too_big(declared, cap, "declares"))
            return
        chunks: list[bytes] = []
        size = 0
        while True:
            msg = await receive()
            if msg["type"] == "http.disconnect":
                return
            body = msg.get("body", b"")
            size += len(body)
            if size > cap:
                if msg.get("more_body", False):
                    await _drain(receive, DRAIN_BYTES)
                await _reply(send, 413, _too_big(size, cap, "has at least"))
                return
            chunks.append(body)
            if not msg.get("more_body", False):
                break
        whole = b"".join(chunks)
        sent = False

        async def replay() -> Message:
            nonlocal sent
            if not sent:
                sent = True
                return {"type": "http.request", "body": whole, "more_body": False}
            return dict(await receive())

        await self.app(scope, replay, send)


def _too_big(size: int, cap: int, verb: str) -> str:
    return (f"the request body {verb} {size} bytes, more than this route's limit of {cap} bytes "
            "(UNIGRASP_MAX_UPLOAD_MB for hands, UNIGRASP_MAX_POINTS for clouds): send a smaller file or fewer points")


async def _drain(receive: Receive, limit: int) -> None:
    seen = 0
    while seen <= limit:
        msg = await receive()
        if msg["type"] != "http.request":
            return
        seen += len(msg.get("body", b""))
        if not msg.get("more_body", False):
            return


async def _reply(send: Send, status: int, detail: str) -> None:
    body = json.dumps({"type": "urn:unigrasp:problem:limit-exceeded" if status == 413
                       else "urn:unigrasp:problem:bad-request",
                       "title": TITLES[status], "status": status, "detail": detail}).encode()
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", PROBLEM.encode()), (b"content-length", str(len(body)).encode()),
                            (b"connection", b"close")]})
    await send({"type": "http.response.body", "body": body})


class WorkLimiter:
    """At most ``workers`` CPU jobs at once in threads; at most ``queue`` more waiting, else 503."""

    def __init__(self, workers: int, queue: int, retry_after_s: int = 1) -> None:
        self.workers, self.queue, self.retry_after_s = workers, queue, retry_after_s
        self._limiter = anyio.CapacityLimiter(workers)
        self.waiting = 0
        self.rejected = 0

    @property
    def running(self) -> int:
        return int(self._limiter.borrowed_tokens)

    def alone(self) -> bool:
        """No other request is doing CPU work (asked from the one that is): its network may use every CPU."""
        return self.running <= 1

    async def run(self, fn: Callable[..., T], *args: Any) -> T:
        if self.running >= self.workers and self.waiting >= self.queue:
            self.rejected += 1
            raise ServiceError(503, f"over capacity: {self.running} requests running and {self.waiting} waiting; "
                                    f"retry in {self.retry_after_s} s", "over-capacity",
                               {"Retry-After": str(self.retry_after_s)})
        self.waiting += 1
        try:
            await self._limiter.acquire()
        finally:
            self.waiting -= 1
        try:
            return await anyio.to_thread.run_sync(fn, *args)
        finally:
            self._limiter.release()
