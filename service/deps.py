"""What routes need, as FastAPI dependencies: the app's state and the caller's tenant."""

from __future__ import annotations

import hashlib
import hmac
from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, Request

from service.config import Settings
from service.errors import ServiceError
from service.limits import WorkLimiter
from service.metrics import Metrics
from service.models import Models
from service.registry import HandRegistry
from service.store.base import HandStore

#: The tenant of an open deployment (no UNIGRASP_API_KEYS).
OPEN_TENANT = "public"


@dataclass
class State:
    """Everything the lifespan opens, in one place (``app.state.unigrasp``)."""

    settings: Settings
    store: HandStore
    registry: HandRegistry
    limiter: WorkLimiter
    metrics: Metrics
    models: Models


def get_state(request: Request) -> State:
    state: State = request.app.state.unigrasp
    return state


StateDep = Annotated[State, Depends(get_state)]


def tenant_of(keys: frozenset[str], authorization: str | None) -> str:
    """The tenant a request acts for: a hash of its key, or the open tenant when there are no keys."""
    if not keys:
        return OPEN_TENANT
    if not authorization or not authorization.startswith("Bearer "):
        raise ServiceError(401, "this deployment needs an API key: send 'Authorization: Bearer <key>'",
                           "unauthorized", {"WWW-Authenticate": "Bearer"})
    given = authorization[len("Bearer "):].strip()
    if not any(hmac.compare_digest(given.encode(), k.encode()) for k in keys):
        raise ServiceError(401, "the API key is not valid for this deployment", "unauthorized",
                           {"WWW-Authenticate": "Bearer"})
    return "t_" + hashlib.sha256(given.encode()).hexdigest()[:16]


def get_tenant(request: Request) -> str:
    state: State = request.app.state.unigrasp
    return tenant_of(state.settings.keys, request.headers.get("authorization"))


TenantDep = Annotated[str, Depends(get_tenant)]
