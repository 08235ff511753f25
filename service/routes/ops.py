"""Liveness, readiness, metrics and the model manifest."""

from __future__ import annotations

import anyio.to_thread
from fastapi import APIRouter
from fastapi.responses import JSONResponse, Response
from prometheus_client import CONTENT_TYPE_LATEST, generate_latest

from service.deps import StateDep, TenantDep
from service.schemas import Health, Ready
from service.store.base import StoreError

router = APIRouter(tags=["service"])


@router.get("/healthz", response_model=Health, summary="Liveness: the process serves (no model work)")
async def healthz() -> dict[str, str]:
    return {"status": "ok"}


@router.get("/readyz", response_model=Ready, responses={503: {"model": Ready}},
            summary="Readiness: the hand store answers and the shipped models are loaded")
async def readyz(state: StateDep) -> JSONResponse:
    reasons = list(state.models.problems) if state.models.manifest is not None else []
    try:
        await anyio.to_thread.run_sync(state.store.ping)
    except StoreError as e:
        reasons.append(f"hand store ({state.store.kind}) not answering: {e}")
    body = {"status": "not ready" if reasons else "ready", "store": state.store.kind,
            "models": state.models.loaded, "methods": sorted(state.models.rankers), "reasons": reasons}
    return JSONResponse(body, status_code=503 if reasons else 200, headers={"Retry-After": "5"} if reasons else None)


@router.get("/metrics", summary="Prometheus metrics", response_class=Response,
            responses={200: {"content": {"text/plain": {}}}})
async def metrics(state: StateDep) -> Response:
    data = await anyio.to_thread.run_sync(generate_latest, state.metrics.registry)
    return Response(data, media_type=CONTENT_TYPE_LATEST)


@router.get("/v1/models", summary="The model manifest and the methods this deployment serves")
async def models(state: StateDep, _tenant: TenantDep) -> dict[str, object]:
    return state.models.describe()
