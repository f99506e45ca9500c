"""Every limit is checked before anything is queued, with a clear 422, 413 or 429:
cells, estimated cost, body size, page size (one rule for every listing), active runs per
client (tests/service/test_access.py, per token), study size."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from .conftest import SMALL_SPEC, service_env, spec_variant


@pytest.fixture
def limited(archive, redis_url, queue_name, monkeypatch):
    from backend.core.config import Settings, get_settings
    from backend.main import create_app

    service_env(monkeypatch, database_url=archive, redis_url=redis_url, queue_name=queue_name,
                MAX_ESTIMATED_SECONDS="60", MAX_PAGE_SIZE="5", MAX_BODY_BYTES="4096")
    app = create_app(Settings())
    with TestClient(app) as client:
        yield client, app.state.queue
    app.state.queue.empty()
    get_settings.cache_clear()


def _refused(answer, status: int, words: str, field: str | None = "spec") -> None:
    assert answer.status_code == status, answer.text
    detail = answer.json()["detail"]
    text = detail if isinstance(detail, str) else " ".join(e["msg"] for e in detail)
    assert words in text, text
    if field and status == 422:
        assert any(field in e["loc"] for e in detail), detail


def test_limits_refuse_before_anything_is_queued(limited):
    client, queue = limited
    before = client.get("/api/simulations", params={"limit": 1}).json()["count"]
    studies_before = client.get("/api/studies", params={"limit": 1}).json()["count"]
    too_many_cells = spec_variant(SMALL_SPEC, width_mm=2000, height_mm=4000, cell_size_mm=1)
    _refused(client.post("/api/simulations", json={"spec": too_many_cells}), 422, "the limit is")
    costly = spec_variant(SMALL_SPEC, width_mm=100, height_mm=200, cell_size_mm=2)
    refusal = client.post("/api/simulations", json={"spec": costly})
    _refused(refusal, 422, "estimated at")
    # the preview says the same before anything is submitted; a small spec is not refused
    preview = client.post("/api/simulations/preview", json={"spec": costly})
    assert preview.status_code == 200, preview.text
    assert preview.json()["refused"] == " ".join(e["msg"] for e in refusal.json()["detail"])
    assert preview.json()["estimated_seconds"] > 60
    modulus = {**spec_variant(SMALL_SPEC), "loading": {"deliver": "modulus"}}
    small = client.post("/api/simulations/preview", json={"spec": modulus})
    assert small.json()["refused"] is None and small.json()["estimated_seconds"] <= 60
    _refused(client.post("/api/simulations", json={"spec": SMALL_SPEC, "name": "x" * 5000}),
             413, "larger than the limit of 4096 bytes", None)
    for listing in ("/api/simulations", "/api/studies"):
        _refused(client.get(listing, params={"limit": 6}), 422, "less than or equal to 5", "limit")
        assert client.get(listing, params={"limit": 5}).status_code == 200
        assert client.get(listing).json()["limit"] == 5        # the default, within the limit
    study = {"kind": "seeds", "spec": spec_variant(SMALL_SPEC), "seeds": list(range(41))}
    _refused(client.post("/api/studies", json=study), 422, "at most 40", "seeds")
    sweep = {"kind": "sweep", "spec": costly, "parameter": "geometry.seed", "values": [1, 2]}
    _refused(client.post("/api/studies", json=sweep), 422, "estimated at")
    assert queue.count == 0
    assert client.get("/api/simulations", params={"limit": 1}).json()["count"] == before
    assert client.get("/api/studies", params={"limit": 1}).json()["count"] == studies_before
