"""``POST /v1/hands/{id}/grasps``: ranked, IK-verified grasps for one object cloud (JSON or a cloud file)."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse
from pydantic import ValidationError

from service.deps import State, StateDep, TenantDep
from service.errors import ServiceError
from service.routes.hands import ERRORS, read_form
from service.schemas import GraspParams, GraspRequest, GraspResponse
from unigrasp.clouds.io import read_cloud
from unigrasp.grasp.response import response_json
from unigrasp.inference.predictor import BaselineRanker, predict

router = APIRouter(prefix="/v1/hands", tags=["grasps"])

GRASP_BODY = {
    "requestBody": {
        "required": True,
        "content": {
            "application/json": {"schema": {"$ref": "#/components/schemas/GraspRequest"}},
            "multipart/form-data": {"schema": {
                "type": "object", "required": ["cloud"],
                "properties": {
                    "cloud": {"type": "string", "format": "binary", "description": ".ply, .pcd, .npy or .xyz"},
                    "params": {"type": "string", "contentMediaType": "application/json",
                               "contentSchema": {"$ref": "#/components/schemas/GraspParams"},
                               "description": "JSON text: GraspParams (the JSON body without points and normals)"},
                }}},
        },
    }
}


def _schema_error(e: ValidationError, what: str) -> ServiceError:
    parts = [f"{'.'.join(str(p) for p in err['loc']) or what}: {err['msg']}" for err in e.errors()[:5]]
    return ServiceError(422, f"{what}: " + "; ".join(parts), "schema")


Parsed = tuple[GraspParams, Any, Any]


async def _collect(request: Request, max_points: int) -> Callable[[], Parsed]:
    """Read the body (async), and return the parsing (CPU work, for a worker thread): it gives
    (params, points, normals) from a JSON body or a multipart cloud file."""
    ctype = request.headers.get("content-type", "")
    if ctype.startswith("application/json"):
        body = await request.body()

        def parse_json() -> Parsed:
            try:
                req = GraspRequest.model_validate_json(body)
            except ValidationError as e:
                raise _schema_error(e, "body") from None
            return req, req.points, req.normals

        return parse_json
    if ctype.startswith("multipart/form-data"):
        upload, text = await read_form(request, {"cloud", "params"}, "cloud")
        data = await upload.read()
        name = upload.filename or ""
        suffix = name.rsplit(".", 1)[-1].lower() if "." in name else None
        if suffix is not None and suffix not in ("ply", "pcd", "npy", "xyz"):
            raise ServiceError(415, f"cloud files are .ply, .pcd, .npy or .xyz, not .{suffix}",
                               "unsupported-media-type")

        def parse_file() -> Parsed:
            try:
                params = GraspParams.model_validate_json(text) if text else GraspParams()
            except ValidationError as e:
                raise _schema_error(e, "params") from None
            points, normals = read_cloud(data, suffix, max_points=max_points)
            return params, points, normals

        return parse_file
    raise ServiceError(415, f"send application/json or multipart/form-data with a 'cloud' file (got "
                            f"{ctype or 'no Content-Type'})", "unsupported-media-type")


def _grasp(state: State, tenant: str, hand_id: str, parse: Callable[[], Parsed], arrived: float) -> dict[str, Any]:
    params, points, normals = parse()
    state.models.ranker(params.method)  # 409 for a method this deployment lacks, before any hand work
    rec, prepared, _hit = state.registry.prepared(tenant, hand_id)
    # the default falls back to the baseline for finger counts the shipped networks do not cover
    ranker = state.models.ranker(params.method, prepared.hand.n_fingers)
    plane = None
    if params.support_plane is not None:
        n = np.asarray(params.support_plane.normal, dtype=float)
        norm = float(np.linalg.norm(n))
        plane = (n / norm, params.support_plane.offset / norm)
    timeout_ms = params.timeout_ms or (state.settings.baseline_timeout_ms if ranker.name == BaselineRanker.name
                                       else state.settings.default_timeout_ms)
    out = predict(prepared, points, normals, ranker, top_k=params.top_k, ik=params.ik, timeout_s=timeout_ms / 1e3,
                  support_plane=plane, seed=params.seed, started=arrived, max_points=state.settings.max_points)
    m = state.metrics
    m.ik_candidates.inc(out.evaluated)
    m.ik_successes.inc(out.stats.ik_solved)
    m.valid.inc(len(out.grasps) if params.ik else 0)
    pts = np.asarray(points, dtype=float)
    return response_json(prepared.hand, rec.id, pts, out.normals, out.grasps, out.evaluated, out.timing_ms,
                         {"name": ranker.name, "version": ranker.version}, stats=out.stats.as_dict())


@router.post("/{hand_id}/grasps", response_model=GraspResponse, responses={409: ERRORS[400], **ERRORS},
             openapi_extra=GRASP_BODY, summary="Ranked, IK-verified grasps for one object cloud")
async def grasps(hand_id: str, request: Request, state: StateDep, tenant: TenantDep) -> JSONResponse:
    arrived = time.perf_counter()
    parse = await _collect(request, state.settings.max_points)
    body = await state.limiter.run(_grasp, state, tenant, hand_id, parse, arrived)
    return JSONResponse(body)
