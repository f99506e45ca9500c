"""Fixtures for the service tests, against the real services of this machine:
Redis on 127.0.0.1:6379 (``redis_url`` of tests/conftest.py) and PostgreSQL on
127.0.0.1:5432 (a database of our own, created and dropped here). Every test module that
uses ``archive`` runs once on SQLite and once on PostgreSQL."""

from __future__ import annotations

import os
import uuid
from dataclasses import dataclass

import pytest

from ..conftest import require_service

PG_ADMIN_URL = os.environ.get("TEST_PG_ADMIN_URL", "postgresql://postgres@127.0.0.1:5432/test")

#: A specimen the real solver finishes in about a second (50 cells, mortar only, to the peak).
SMALL_SPEC = {
    "name": "tiny",
    "geometry": {"width_mm": 20, "height_mm": 40, "cell_size_mm": 4},
    "aggregates": {"enabled": False},
    "loading": {"deliver": "peak"},
}

#: One that runs for minutes (the full softening branch, the explicit method settling each
#: small increment tightly; the rate method would finish it in a second): for canceling a
#: running job.
LONG_SPEC = {
    "name": "long",
    "geometry": {"width_mm": 40, "height_mm": 80, "cell_size_mm": 2.5},
    "aggregates": {"enabled": False},
    "loading": {"deliver": "full", "strain_increment": 2e-6, "min_strain_increment": 2e-7},
    "solver": {"method": "explicit", "tolerance": 1e-6},
}


def spec_variant(base: dict, **geometry) -> dict:
    """``base`` with a fresh random seed (so no earlier test's archived run is a cache hit)."""
    import copy
    import random

    spec = copy.deepcopy(base)
    spec["geometry"] = {**spec["geometry"], "seed": random.randrange(2**32), **geometry}
    return spec


@pytest.fixture(scope="session")
def postgres_url() -> str:
    require_service("127.0.0.1", 5432, "PostgreSQL")
    import psycopg

    name = f"mesocrete_test_{os.getpid()}_{uuid.uuid4().hex[:6]}"
    with psycopg.connect(PG_ADMIN_URL, autocommit=True) as admin:
        admin.execute(f'CREATE DATABASE "{name}"')
    yield f"postgresql+psycopg://postgres@127.0.0.1:5432/{name}"
    with psycopg.connect(PG_ADMIN_URL, autocommit=True) as admin:
        admin.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


def fresh_database_url(kind: str, request, tmp_path_factory) -> str:
    if kind == "sqlite":
        return f"sqlite:///{tmp_path_factory.mktemp('archive') / 'mesocrete.db'}"
    return request.getfixturevalue("postgres_url")


@pytest.fixture
def private_postgres_url(postgres_url):
    """A PostgreSQL database of this test alone (created here, dropped after)."""
    import psycopg

    name = f"mesocrete_private_{uuid.uuid4().hex[:10]}"
    with psycopg.connect(PG_ADMIN_URL, autocommit=True) as admin:
        admin.execute(f'CREATE DATABASE "{name}"')
    yield postgres_url.rsplit("/", 1)[0] + f"/{name}"
    with psycopg.connect(PG_ADMIN_URL, autocommit=True) as admin:
        admin.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


@pytest.fixture(params=["sqlite", "postgresql"])
def private_archive(request, tmp_path, redis_url) -> str:
    """A migrated archive of this test alone: for tests that create access tokens (which
    close the archive to anonymous writers) or need the archive's full contents."""
    from backend.migrate import upgrade

    if request.param == "sqlite":
        url = f"sqlite:///{tmp_path / 'private.db'}"
    else:
        url = request.getfixturevalue("private_postgres_url")
    upgrade(url)
    return url


def make_token(database_url: str, scope: str, name: str = "tester") -> str:
    """A new access token in the archive (as `python -m backend token create` makes it): its secret."""
    from backend import crud
    from backend.access import hash_secret, new_secret
    from backend.core.db import session_factory

    token_id, secret = new_secret()
    with session_factory(database_url)() as session:
        crud.create_token(session, token_id=token_id, name=name, scope=scope,
                          token_hash=hash_secret(secret), actor="test")
    return secret


def bearer(secret: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {secret}"}


@pytest.fixture(scope="session", params=["sqlite", "postgresql"])
def archive(request, tmp_path_factory, redis_url) -> str:
    """A migrated archive (one per backend and session); tests make their own runs."""
    from backend.migrate import upgrade

    url = fresh_database_url(request.param, request, tmp_path_factory)
    upgrade(url)
    return url


def _burst_worker_class():
    from rq import SimpleWorker

    class BurstWorker(SimpleWorker):
        """SimpleWorker without the pubsub command thread: in-process tests send no stop
        commands, and rq's unsubscribe can wait up to 60 s for that thread's read."""

        def subscribe(self):
            self.pubsub_thread = None

        def unsubscribe(self):
            pass

    return BurstWorker


BurstWorker = _burst_worker_class()


@dataclass
class Service:
    database_url: str
    redis_url: str
    queue_name: str
    client: object            # fastapi TestClient
    app: object
    queue: object

    def burst(self) -> None:
        """Run every queued job in this process with a real RQ SimpleWorker."""
        from rq.serializers import JSONSerializer

        BurstWorker([self.queue], connection=self.queue.connection,
                    serializer=JSONSerializer).work(burst=True)


def service_env(monkeypatch, *, database_url: str, redis_url: str, queue_name: str,
                **extra: str) -> None:
    from backend.core.config import get_settings

    monkeypatch.setenv("DATABASE_URL", database_url)
    monkeypatch.setenv("REDIS_URL", redis_url)
    monkeypatch.setenv("QUEUE_NAME", queue_name)
    monkeypatch.setenv("PROGRESS_INTERVAL_S", "0.05")
    for key, value in extra.items():
        monkeypatch.setenv(key, value)
    get_settings.cache_clear()


@pytest.fixture
def queue_name() -> str:
    return f"test-{uuid.uuid4().hex[:8]}"


def _service_on(database_url, redis_url, queue_name, monkeypatch):
    """The app on ``database_url`` with a queue of its own (emptied afterwards)."""
    from fastapi.testclient import TestClient

    from backend.core.config import Settings, get_settings
    from backend.main import create_app

    service_env(monkeypatch, database_url=database_url, redis_url=redis_url,
                queue_name=queue_name)
    app = create_app(Settings())
    with TestClient(app) as client:
        yield Service(database_url, redis_url, queue_name, client, app, app.state.queue)
    app.state.queue.empty()
    get_settings.cache_clear()


@pytest.fixture
def service(archive, redis_url, queue_name, monkeypatch):
    """The app on the session's shared ``archive``."""
    yield from _service_on(archive, redis_url, queue_name, monkeypatch)


@pytest.fixture
def private_service(private_archive, redis_url, queue_name, monkeypatch):
    """The app on an archive of this test alone (for tests that read the whole archive)."""
    yield from _service_on(private_archive, redis_url, queue_name, monkeypatch)


def submit(client, spec: dict, **fields) -> dict:
    response = client.post("/api/simulations", json={"spec": spec, **fields})
    assert response.status_code in (200, 202), response.text
    return response.json()


def retire_runs(database_url: str, run_ids) -> None:
    """Cancel runs a test left queued (no worker runs them) on a shared archive, so they
    do not count against the next tests' active-run limit."""
    from backend import crud
    from backend.core.db import session_factory

    with session_factory(database_url)() as session:
        for run_id in run_ids:
            crud.mark_canceled(session, run_id=run_id, detail="left queued by a test")
