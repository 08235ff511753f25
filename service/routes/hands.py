"""``/v1/hands``: register, list, read and delete hands."""

from __future__ import annotations

from typing import Any

import anyio.to_thread
from fastapi import APIRouter, Request, Response
from fastapi.responses import JSONResponse
from pydantic import ValidationError
from starlette.datastructures import UploadFile

from service.deps import StateDep, TenantDep
from service.errors import ServiceError
from service.schemas import Hand, HandList, HandOptions, Problem

router = APIRouter(prefix="/v1/hands", tags=["hands"])

ERRORS: dict[int | str, dict[str, Any]] = {code: {"model": Problem, "content": {"application/problem+json": {}}}
          for code in (400, 401, 404, 413, 415, 422, 503)}

#: Form fields of a registration; anything else is refused.
FIELDS = {"file", "options"}

REGISTER_BODY = {
    "requestBody": {
        "required": True,
        "content": {"multipart/form-data": {"schema": {
            "type": "object", "required": ["file"],
            "properties": {
                "file": {"type": "string", "format": "binary",
                         "description": "a .urdf or MJCF .xml file, or a .zip / .tar.gz with exactly one such file "
                                        "and the meshes it references"},
                "options": {"type": "string", "contentMediaType": "application/json",
                            "contentSchema": {"$ref": "#/components/schemas/HandOptions"},
                            "description": "JSON text: HandOptions"},
            }}}},
    }
}


async def read_form(request: Request, fields: set[str], file_field: str) -> tuple[UploadFile, str | None]:
    """The file and the JSON-text field of a multipart body, refusing everything else."""
    ctype = request.headers.get("content-type", "")
    if not ctype.startswith("multipart/form-data"):
        raise ServiceError(415, f"send multipart/form-data with a {file_field!r} file field (got "
                                f"{ctype or 'no Content-Type'})", "unsupported-media-type")
    try:
        form = await request.form(max_files=1, max_fields=len(fields), max_part_size=1024 * 1024)
    except Exception as e:  # starlette raises MultiPartException / HTTPException on malformed bodies
        raise ServiceError(400, f"the multipart body could not be read: {getattr(e, 'detail', e)}",
                           "bad-request") from None
    extra = set(form.keys()) - fields
    if extra:
        raise ServiceError(400, f"unknown form fields {sorted(extra)}; this route takes {sorted(fields)}",
                           "bad-request")
    upload = form.get(file_field)
    if not isinstance(upload, UploadFile):
        raise ServiceError(400, f"the form has no {file_field!r} file", "bad-request")
    text = None
    for name in fields - {file_field}:
        value = form.get(name)
        if isinstance(value, UploadFile):
            raise ServiceError(400, f"{name!r} must be a text field holding JSON, not a file", "bad-request")
        text = value if value is not None else text
    return upload, text


@router.post("", status_code=201, response_model=Hand, responses={200: {"model": Hand}, **ERRORS},
             openapi_extra=REGISTER_BODY, summary="Register a hand (201 new, 200 already registered)")
async def register_hand(request: Request, state: StateDep, tenant: TenantDep) -> JSONResponse:
    upload, options_text = await read_form(request, FIELDS, "file")
    try:
        options = HandOptions.model_validate_json(options_text) if options_text else HandOptions()
    except ValidationError as e:
        raise ServiceError(422, "options: " + "; ".join(
            f"{'.'.join(str(p) for p in err['loc']) or 'options'}: {err['msg']}" for err in e.errors()[:5]),
            "schema") from None
    data = await upload.read()
    filename = upload.filename or ""
    hand, created = await state.limiter.run(state.registry.register, tenant, data, filename, options)
    return JSONResponse(hand, status_code=201 if created else 200)


@router.get("", response_model=HandList, responses=ERRORS, summary="The hands registered with this key")
async def list_hands(state: StateDep, tenant: TenantDep) -> HandList:
    records = await anyio.to_thread.run_sync(state.store.list, tenant)
    return HandList.model_validate({"hands": [r.hand for r in records]})


@router.get("/{hand_id}", response_model=Hand, responses=ERRORS, summary="One hand")
async def get_hand(hand_id: str, state: StateDep, tenant: TenantDep) -> JSONResponse:
    rec = await anyio.to_thread.run_sync(state.registry.record, tenant, hand_id)
    return JSONResponse(rec.hand)


@router.delete("/{hand_id}", status_code=204, responses=ERRORS, summary="Delete a hand")
async def delete_hand(hand_id: str, state: StateDep, tenant: TenantDep) -> Response:
    await anyio.to_thread.run_sync(state.registry.delete, tenant, hand_id)
    return Response(status_code=204)
