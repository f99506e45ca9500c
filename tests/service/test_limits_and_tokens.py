"""Write tokens and per-client limits."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from .conftest import SMALL_SPEC, service_env, spec_variant


@pytest.fixture
def guarded(archive, redis_url, queue_name, monkeypatch):
    from backend.core.config import Settings, get_settings
    from backend.main import create_app

    service_env(monkeypatch, database_url=archive, redis_url=redis_url, queue_name=queue_name,
                WRITE_TOKENS="alpha-token, beta-token", MAX_ACTIVE_RUNS_PER_CLIENT="2")
    app = create_app(Settings())
    with TestClient(app) as client:
        yield client
    app.state.queue.empty()
    get_settings.cache_clear()


def test_tokens_guard_writes_and_limits_are_per_client(guarded):
    body = {"spec": spec_variant(SMALL_SPEC)}
    assert guarded.post("/api/simulations", json=body).status_code == 401
    wrong = {"Authorization": "Bearer nope"}
    assert guarded.post("/api/simulations", json=body, headers=wrong).status_code == 401
    alpha = {"Authorization": "Bearer alpha-token"}
    beta = {"Authorization": "Bearer beta-token"}
    first = guarded.post("/api/simulations", json=body, headers=alpha)
    assert first.status_code == 202
    assert guarded.post("/api/simulations", json={"spec": spec_variant(SMALL_SPEC)},
                        headers=alpha).status_code == 202
    limited = guarded.post("/api/simulations", json={"spec": spec_variant(SMALL_SPEC)}, headers=alpha)
    assert limited.status_code == 429 and "2 queued or running" in limited.json()["detail"]
    assert guarded.post("/api/simulations", json={"spec": spec_variant(SMALL_SPEC)},
                        headers=beta).status_code == 202                 # another client
    # Reading needs no token; cancelling does; a canceled run frees a slot.
    url = first.json()["url"]
    assert guarded.get(url).status_code == 200
    assert guarded.post(f"{url}/cancel").status_code == 401
    assert guarded.post(f"{url}/cancel", headers=alpha).json()["status"] == "canceled"
    assert guarded.post("/api/simulations", json={"spec": spec_variant(SMALL_SPEC)},
                        headers=alpha).status_code == 202
    # Paging bounds.
    assert guarded.get("/api/simulations", params={"limit": 0}).status_code == 422
    assert guarded.get("/api/simulations", params={"limit": 10_000}).status_code == 422
    page = guarded.get("/api/simulations", params={"limit": 2, "offset": 1}).json()
    assert len(page["data"]) == 2 and page["count"] >= 4 and page["offset"] == 1
