"""Admin operations (an `admin` token): access tokens and the archive's event log."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, HTTPException, Path, Query

from backend import crud
from backend.access import hash_secret, new_secret
from backend.api.deps import MAX_PAGE_SIZE, AdminDep, SessionDep, SettingsDep, page_limit
from backend.schemas import (EventPublic, EventsPublic, Message, TokenCreate, TokenCreated,
                             TokenPublic, TokensPublic)

router = APIRouter(tags=["admin"])

ADMIN = {401: {"model": Message}, 403: {"model": Message}}


@router.get("/tokens", response_model=TokensPublic, responses=ADMIN)
def list_tokens(session: SessionDep, _caller: AdminDep) -> TokensPublic:
    """Every token, revoked ones included (never the secrets: they are not stored)."""
    tokens = [TokenPublic.model_validate(t, from_attributes=True)
              for t in crud.list_tokens(session)]
    return TokensPublic(data=tokens, count=len(tokens))


@router.post("/tokens", status_code=201, response_model=TokenCreated, responses=ADMIN)
def create_token(body: TokenCreate, session: SessionDep, caller: AdminDep) -> TokenCreated:
    """A new token for a person; the answer holds its secret, shown only this once."""
    token_id, secret = new_secret()
    token = crud.create_token(session, token_id=token_id, name=body.name, scope=body.scope,
                              token_hash=hash_secret(secret), actor=caller.client)
    return TokenCreated(**TokenPublic.model_validate(token, from_attributes=True).model_dump(),
                        token=secret)


@router.delete("/tokens/{token_id}", response_model=TokenPublic,
               responses={**ADMIN, 404: {"model": Message}})
def revoke_token(token_id: Annotated[str, Path(max_length=16)], session: SessionDep,
                 caller: AdminDep) -> TokenPublic:
    """Revoke a token at once (it stays listed, with `revoked_at`)."""
    token = crud.revoke_token(session, token_id=token_id, actor=caller.client)
    if token is None:
        raise HTTPException(404, "Token not found")
    return TokenPublic.model_validate(token, from_attributes=True)


@router.get("/events", response_model=EventsPublic, responses={**ADMIN})
def list_events(session: SessionDep, settings: SettingsDep, _caller: AdminDep,
                limit: Annotated[int | None, Query(ge=1, le=MAX_PAGE_SIZE)] = None,
                offset: Annotated[int, Query(ge=0, le=2**31 - 1)] = 0) -> EventsPublic:
    """Deletions and token changes, newest first: what, who, when."""
    limit = page_limit(limit, settings)
    events, count = crud.list_events(session, limit=limit, offset=offset)
    return EventsPublic(data=[EventPublic.model_validate(e, from_attributes=True) for e in events],
                        count=count, limit=limit, offset=offset)
