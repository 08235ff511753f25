"""Every error as ``application/problem+json``, and the one map from the core's errors to HTTP status codes.

The core raises typed errors (:mod:`unigrasp.errors`) that know nothing of HTTP; routes raise
:class:`ServiceError` for what only the service knows (unknown hand, bad key, full queue). Each
problem's ``detail`` says what the client should change.
"""

from __future__ import annotations

import logging
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import ValidationError
from starlette.exceptions import HTTPException as StarletteHTTPException

from service.store.base import StoreError
from unigrasp.errors import (
    BundleLimitError,
    CloudFormatError,
    HandFormatError,
    ImplausibleCloudError,
    MeshLimitError,
    MethodUnavailableError,
    UniGraspError,
    UnsafeBundleError,
    UnsupportedFormatError,
)

log = logging.getLogger("unigrasp.service")

PROBLEM = "application/problem+json"

#: The core's errors -> (status, problem type). The first matching class (most specific first) wins.
STATUS: tuple[tuple[type[Exception], int, str], ...] = (
    (BundleLimitError, 413, "limit-exceeded"),
    (MeshLimitError, 413, "limit-exceeded"),
    (UnsupportedFormatError, 415, "unsupported-media-type"),
    (ImplausibleCloudError, 422, "implausible-cloud"),
    (MethodUnavailableError, 409, "method-unavailable"),
    (UnsafeBundleError, 400, "unsafe-upload"),
    (HandFormatError, 400, "bad-hand"),
    (CloudFormatError, 400, "bad-cloud"),
    (UniGraspError, 400, "bad-request"),
)

TITLES = {400: "Bad Request", 401: "Unauthorized", 404: "Not Found", 405: "Method Not Allowed", 409: "Conflict",
          411: "Length Required", 413: "Content Too Large", 415: "Unsupported Media Type",
          422: "Unprocessable Content", 500: "Internal Server Error", 503: "Service Unavailable"}


class ServiceError(Exception):
    """An error only the service knows about, with its status and problem type."""

    def __init__(self, status: int, detail: str, type_: str = "", headers: dict[str, str] | None = None) -> None:
        super().__init__(detail)
        self.status, self.detail, self.type, self.headers = status, detail, type_, headers or {}


def classify(exc: Exception) -> tuple[int, str]:
    """(status, type) of a core error."""
    for cls, status, type_ in STATUS:
        if isinstance(exc, cls):
            return status, type_
    return 500, "internal"


def problem(status: int, detail: str, type_: str = "", headers: dict[str, str] | None = None,
            **extra: Any) -> JSONResponse:
    body = {"type": f"urn:unigrasp:problem:{type_ or 'error'}", "title": TITLES.get(status, "Error"),
            "status": status, "detail": detail, **extra}
    return JSONResponse(body, status_code=status, media_type=PROBLEM, headers=headers)


def _validation_detail(errors: list[Any]) -> str:
    parts = []
    for e in errors[:5]:
        loc = ".".join(str(p) for p in e.get("loc", ()) if p not in ("body",)) or "body"
        parts.append(f"{loc}: {e.get('msg', 'invalid')}")
    more = f" (and {len(errors) - 5} more)" if len(errors) > 5 else ""
    return "; ".join(parts) + more


def install(app: FastAPI) -> None:
    """Register the handlers that turn every exception into a problem."""

    @app.exception_handler(ServiceError)
    async def _service(_: Request, exc: ServiceError) -> JSONResponse:
        return problem(exc.status, exc.detail, exc.type, exc.headers)

    @app.exception_handler(UniGraspError)
    async def _core(_: Request, exc: UniGraspError) -> JSONResponse:
        status, type_ = classify(exc)
        return problem(status, str(exc), type_)

    @app.exception_handler(RequestValidationError)
    async def _schema(_: Request, exc: RequestValidationError) -> JSONResponse:
        return problem(422, _validation_detail(list(exc.errors())), "schema")

    @app.exception_handler(ValidationError)
    async def _pydantic(_: Request, exc: ValidationError) -> JSONResponse:
        return problem(422, _validation_detail(list(exc.errors())), "schema")

    @app.exception_handler(StoreError)
    async def _store(_: Request, exc: StoreError) -> JSONResponse:
        log.error("store: %s", exc)
        return problem(503, f"the hand store is not answering: {exc}", "store-unavailable", {"Retry-After": "5"})

    @app.exception_handler(StarletteHTTPException)
    async def _http(_: Request, exc: StarletteHTTPException) -> JSONResponse:
        detail = exc.detail if isinstance(exc.detail, str) else str(exc.detail)
        if exc.status_code == 404 and detail == "Not Found":
            detail = "no such route; the API is under /v1 (see openapi.yaml)"
        elif exc.status_code == 405:
            detail = "this route does not take that method (see openapi.yaml)"
        return problem(exc.status_code, detail, "http", dict(exc.headers or {}))

    @app.exception_handler(Exception)
    async def _bug(_: Request, exc: Exception) -> JSONResponse:
        log.exception("unhandled error")
        return problem(500, "internal error; it has been logged", "internal")
