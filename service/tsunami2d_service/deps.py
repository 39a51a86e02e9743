"""FastAPI dependencies, as ``Annotated`` aliases: the running services and the caller."""

from __future__ import annotations

import hmac
from concurrent.futures import Executor
from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from .jobs.scheduler import Scheduler
from .jobs.store import JobStore
from .problems import UNAUTHORIZED, Problem
from .settings import ANONYMOUS, Settings


@dataclass
class Services:
    """What the routes work with; built by the app's lifespan."""

    settings: Settings
    store: JobStore
    scheduler: Scheduler
    executor: Executor


def get_services(request: Request) -> Services:
    services: Services | None = getattr(request.app.state, "services", None)
    if services is None:
        raise Problem(503, "Service unavailable", "the service is starting or stopping")
    return services


ServicesDep = Annotated[Services, Depends(get_services)]

_bearer = HTTPBearer(auto_error=False, description="An API key (when the service has any).")


def get_owner(
    request: Request,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
) -> str:
    """The caller's owner id: ``anonymous`` without API keys; else the id of the Bearer key
    presented (401 if none or an unknown one)."""
    settings: Settings = request.app.state.settings
    if not settings.auth_enabled:
        return ANONYMOUS
    challenge = {"WWW-Authenticate": 'Bearer realm="tsunami2d"'}
    if credentials is None or credentials.scheme.lower() != "bearer":
        raise Problem(
            401,
            "Unauthorized",
            "send Authorization: Bearer <API key>",
            type=UNAUTHORIZED,
            headers=challenge,
        )
    presented = credentials.credentials.encode()
    for key, owner in request.app.state.key_owners.items():
        if hmac.compare_digest(presented, key.encode()):
            return str(owner)
    raise Problem(
        401,
        "Unauthorized",
        "the API key is not valid",
        type=UNAUTHORIZED,
        headers={"WWW-Authenticate": 'Bearer realm="tsunami2d", error="invalid_token"'},
    )


OwnerDep = Annotated[str, Depends(get_owner)]


def may_see_details(
    request: Request,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
) -> bool:
    """True when the caller may see the service's internals (auth off, or a valid key):
    for routes that stay open but show more to a known caller."""
    try:
        get_owner(request, credentials)
    except Problem:
        return False
    return True


DetailsDep = Annotated[bool, Depends(may_see_details)]
