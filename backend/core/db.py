"""Engines and sessions for the archive (SQLite with WAL + busy timeout, or PostgreSQL)."""

from __future__ import annotations

import os
import threading
import weakref
from functools import lru_cache
from pathlib import Path

from sqlalchemy import Engine, create_engine, event
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session, sessionmaker

SQLITE_BUSY_TIMEOUT_MS = 30_000


def _sqlite_pragmas(dbapi_connection, _record) -> None:
    cursor = dbapi_connection.cursor()
    cursor.execute("PRAGMA journal_mode=WAL")
    cursor.execute(f"PRAGMA busy_timeout={SQLITE_BUSY_TIMEOUT_MS}")
    cursor.execute("PRAGMA synchronous=NORMAL")
    cursor.execute("PRAGMA foreign_keys=ON")
    cursor.close()


_WRITE_PREFIXES = ("INSERT", "UPDATE", "DELETE", "REPLACE")
_write_locks: "weakref.WeakKeyDictionary[Engine, threading.Lock]" = weakref.WeakKeyDictionary()


def sqlite_write_lock(engine: Engine) -> threading.Lock | None:
    """The in-process writer lock of a SQLite archive engine (None for other databases)."""
    return _write_locks.get(engine)


def _serialize_sqlite_writes(engine: Engine) -> None:
    """One writer at a time per process, queued on a Python lock.

    SQLite allows one writer; the others get SQLITE_BUSY and sleep in SQLite's busy
    handler (1, 2, 5, ... 100 ms steps), so under 50 concurrent POSTs a few requests lost
    every race and waited seconds (bench/bench_api.py: p99 1.9 s, p50 0.09 s). The lock is
    taken at a connection's first write statement and released at its commit or rollback;
    writers in other processes still meet SQLite's own locking. The wait is bounded so a
    mistake (two write transactions in one thread) ends in SQLite's busy error, not a hang.
    """
    lock = _write_locks[engine] = threading.Lock()

    @event.listens_for(engine, "before_cursor_execute")
    def _take(connection, _cursor, statement, _parameters, _context, _many) -> None:
        writes = statement.lstrip()[:7].upper().startswith(_WRITE_PREFIXES)
        if writes and not connection.info.get("writing"):
            connection.info["writing"] = lock.acquire(timeout=SQLITE_BUSY_TIMEOUT_MS / 1000)

    def _release(connection) -> None:
        if connection.info.pop("writing", False):
            lock.release()

    event.listen(engine, "commit", _release)
    event.listen(engine, "rollback", _release)


def create_archive_engine(database_url: str) -> Engine:
    url = make_url(database_url)
    if url.get_backend_name() == "sqlite":
        if url.database and url.database != ":memory:":
            Path(url.database).parent.mkdir(parents=True, exist_ok=True)
        engine = create_engine(
            url, connect_args={"check_same_thread": False, "timeout": SQLITE_BUSY_TIMEOUT_MS / 1000},
            pool_size=20, max_overflow=40)
        event.listen(engine, "connect", _sqlite_pragmas)
        _serialize_sqlite_writes(engine)
        return engine
    return create_engine(url, pool_pre_ping=True, pool_size=10, max_overflow=40)


@lru_cache
def _engine_and_pid(database_url: str) -> tuple[Engine, list[int]]:
    return create_archive_engine(database_url), [os.getpid()]


def engine_for(database_url: str) -> Engine:
    """One engine per URL and process. A forked RQ work-horse inherits its parent's pool;
    the first use after the fork drops those connections (without closing the parent's)."""
    engine, owner = _engine_and_pid(database_url)
    if owner[0] != os.getpid():
        engine.dispose(close=False)
        owner[0] = os.getpid()
    return engine


def session_factory(database_url: str) -> sessionmaker[Session]:
    return sessionmaker(engine_for(database_url), expire_on_commit=False)
