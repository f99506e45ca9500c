"""Alembic migrations on SQLite and PostgreSQL: upgrade from empty matches the models
exactly, downgrade to base and upgrade again work, SQLite runs in WAL mode."""

from __future__ import annotations

import pytest
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from sqlalchemy import create_engine, inspect, text

from backend.migrate import downgrade, upgrade
from backend.models import Base

from .conftest import fresh_database_url


@pytest.fixture(params=["sqlite", "postgresql"])
def empty_database(request, tmp_path_factory):
    url = fresh_database_url(request.param, request, tmp_path_factory)
    if request.param == "postgresql":
        # The session's PostgreSQL database is shared with other tests: use a schema of its own.
        import uuid

        schema = f"migrations_{uuid.uuid4().hex[:8]}"
        admin = create_engine(url)
        with admin.begin() as connection:
            connection.execute(text(f'CREATE SCHEMA "{schema}"'))
        url = f"{url}?options=-csearch_path%3D{schema}"
        yield url
        with admin.begin() as connection:
            connection.execute(text(f'DROP SCHEMA "{schema}" CASCADE'))
        admin.dispose()
    else:
        yield url


def test_upgrade_matches_models_and_round_trips(empty_database):
    upgrade(empty_database)
    engine = create_engine(empty_database)
    try:
        with engine.connect() as connection:
            context = MigrationContext.configure(connection, opts={"compare_type": True})
            assert compare_metadata(context, Base.metadata) == []
            tables = set(inspect(connection).get_table_names())
            assert {"runs", "run_tags", "run_results", "run_frames", "alembic_version"} <= tables
            uniques = inspect(connection).get_unique_constraints("run_results")
            indexes = inspect(connection).get_indexes("run_results")
            assert any(u["column_names"] == ["run_id"] for u in uniques) or \
                any(i["column_names"] == ["run_id"] and i["unique"] for i in indexes)
        downgrade(empty_database, "base")
        with engine.connect() as connection:
            assert "runs" not in inspect(connection).get_table_names()
        upgrade(empty_database)
        with engine.connect() as connection:
            assert "runs" in inspect(connection).get_table_names()
    finally:
        engine.dispose()


def test_sqlite_archive_uses_wal_and_a_busy_timeout(tmp_path):
    from backend.core.db import create_archive_engine

    engine = create_archive_engine(f"sqlite:///{tmp_path / 'sub' / 'archive.db'}")
    with engine.connect() as connection:
        assert connection.execute(text("PRAGMA journal_mode")).scalar() == "wal"
        assert connection.execute(text("PRAGMA busy_timeout")).scalar() >= 5000
    engine.dispose()
