"""The FastAPI app: settings in, stores and models opened in the lifespan, routes, limits, metrics.

    uvicorn --factory service.app:create_app      (or: unigrasp serve)
"""

from __future__ import annotations

import logging
import os
import shutil
import socket
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

import anyio.to_thread
from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi

import unigrasp
from service import schemas
from service.config import Settings
from service.deps import State
from service.errors import install as install_errors
from service.limits import DEFAULT_BODY, BodyLimit, WorkLimiter
from service.metrics import Metrics, MetricsMiddleware
from service.models import load_models
from service.registry import HandRegistry
from service.routes import grasps, hands, ops
from service.store import open_store
from unigrasp.inference.predictor import warm_up

log = logging.getLogger("unigrasp.service")

DESCRIPTION = """Grasps for any robot hand from its URDF or MJCF: register a hand once, send object point
clouds, get contact points, a hand pose and joint values checked by inverse kinematics. Units are metres
and radians; points are in the client's frame and every pose returned is in that frame; quaternions are
[x, y, z, w]. Every error is application/problem+json with a detail that says what to fix."""


def _body_cap(settings: Settings) -> Any:
    def cap(scope: dict[str, Any]) -> int:
        path: str = scope.get("path", "")
        if path.rstrip("/") == "/v1/hands":
            return settings.max_hand_body
        if path.endswith("/grasps"):
            return settings.max_grasp_body
        return DEFAULT_BODY

    return cap


def create_app(settings: Settings | None = None) -> FastAPI:
    """The app for one deployment (settings from the environment by default)."""
    settings = settings or Settings()
    metrics = Metrics()
    if not log.handlers and not logging.getLogger().handlers:  # under uvicorn only its own loggers are set up
        handler = logging.StreamHandler()
        handler.setFormatter(logging.Formatter("%(levelname)s:     %(name)s: %(message)s"))
        log.addHandler(handler)
        log.setLevel(logging.INFO)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        store = open_store(settings)
        limiter = WorkLimiter(settings.max_concurrency, settings.max_queue, settings.retry_after_s)
        models = load_models(settings.models_dir, settings.session_threads, settings.alone_threads, limiter.alone)
        # Each process unpacks uploads in a folder of its own: replicas may share UNIGRASP_DATA_DIR.
        uploads = settings.data_dir / "uploads" / f"{socket.gethostname()}-{os.getpid()}"
        registry = HandRegistry(store, settings.bundle_limits, uploads, settings.hand_cache, metrics, models.embedder)
        metrics.count_hands(store.count)
        if settings.warm_up:  # compiles (or loads from cache) the IK kernels before the first request
            seconds = await anyio.to_thread.run_sync(warm_up)
            log.info("warm-up grasp in %.1f s", seconds)
        app.state.unigrasp = State(settings, store, registry, limiter, metrics, models)
        if not settings.keys:
            log.warning("UNIGRASP_API_KEYS is not set: the service is open to anyone who can reach it (local use)")
        log.info("unigrasp %s: store %s, methods %s, %d workers, queue %d, %d ONNX thread(s) each (%s alone)",
                 unigrasp.__version__, store.kind, sorted(models.rankers), settings.max_concurrency,
                 settings.max_queue, settings.session_threads, settings.alone_threads or settings.session_threads)
        try:
            yield
        finally:
            store.close()
            shutil.rmtree(uploads, ignore_errors=True)

    app = FastAPI(title="UniGrasp", version=unigrasp.__version__, description=DESCRIPTION, lifespan=lifespan)
    install_errors(app)
    app.include_router(hands.router)
    app.include_router(grasps.router)
    app.include_router(ops.router)
    app.add_middleware(BodyLimit, cap=_body_cap(settings))
    app.add_middleware(MetricsMiddleware, metrics=metrics)
    app.openapi = lambda: _openapi(app)  # type: ignore[method-assign]
    return app


#: Bodies the routes read themselves (JSON or multipart): their schemas go into the document by hand.
BODY_MODELS = (schemas.GraspRequest, schemas.GraspParams, schemas.HandOptions)


def _openapi(app: FastAPI) -> dict[str, Any]:
    if app.openapi_schema is None:
        doc = get_openapi(title=app.title, version=app.version, description=app.description, routes=app.routes)
        components = doc.setdefault("components", {}).setdefault("schemas", {})
        for model in BODY_MODELS:
            schema = model.model_json_schema(ref_template="#/components/schemas/{model}")
            components.update(schema.pop("$defs", {}))
            components[model.__name__] = schema
        doc["components"]["schemas"] = dict(sorted(components.items()))
        app.openapi_schema = doc
    return app.openapi_schema
