"""Engines and sessions for the archive (SQLite with WAL + busy timeout, or PostgreSQL)."""

from __future__ import annotations

import fcntl
import os
import threading
import weakref
from functools import lru_cache
from pathlib import Path

from sqlalchemy import Engine, create_engine, event
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session, sessionmaker

SQLITE_BUSY_TIMEOUT_MS = 30_000
#: libpq options for a PostgreSQL archive (a query parameter of DATABASE_URL overrides
#: each). psycopg has no read timeout of its own, so without them a worker or an API
#: process waits for ever on an archive that accepts connections but never answers (a
#: hung server: its kernel still completes the handshake) or that vanished from the
#: network without closing (sent data never acknowledged, an idle connection never
#: probed). With them: a connection not made within connect_timeout seconds fails,
#: data unacknowledged for tcp_user_timeout ms ends the connection, and an idle one is
#: probed after keepalives_idle seconds. The failure is then the archive error the
#: callers already handle (a worker keeps its result on disk: worker/spool.py).
POSTGRES_CONNECT_ARGS = {"connect_timeout": 10, "tcp_user_timeout": 30_000, "keepalives": 1,
                         "keepalives_idle": 30, "keepalives_interval": 10,
                         "keepalives_count": 3}


def _sqlite_pragmas(dbapi_connection, _record) -> None:
    cursor = dbapi_connection.cursor()
    cursor.execute("PRAGMA journal_mode=WAL")
    cursor.execute(f"PRAGMA busy_timeout={SQLITE_BUSY_TIMEOUT_MS}")
    cursor.execute("PRAGMA synchronous=NORMAL")
    cursor.execute("PRAGMA foreign_keys=ON")
    cursor.close()


_WRITE_PREFIXES = ("INSERT", "UPDATE", "DELETE", "REPLACE")


class SqliteWriterLock:
    """One writer at a time on a SQLite archive, queued on locks instead of SQLite's
    sleeping busy handler.

    SQLite allows one writer; the others get SQLITE_BUSY and sleep in its busy handler
    (1, 2, 5, ... 100 ms steps), so under 50 concurrent POSTs a few requests lost every
    race and waited seconds (bench/bench_api.py: p99 1.9 s, p50 0.09 s). A writer here
    first takes a thread lock (the threads of this process), then an exclusive flock on
    ``<database>.writers`` (the other processes on this machine: API processes, workers),
    and releases both at commit or rollback; a waiter wakes the moment the lock is free.
    The kernel drops a dead process's flock. A process that forks (RQ's work-horses)
    reopens the file, since a shared open file description would share the flock too.
    The thread-lock wait is bounded, so a mistake (two write transactions in one thread)
    ends in SQLite's own busy error rather than a hang.
    """

    def __init__(self, lock_path: str | None):
        self.thread_lock = threading.Lock()
        self._path = lock_path
        self._fd: int | None = None
        self._fd_pid = 0

    def acquire(self) -> bool:
        if not self.thread_lock.acquire(timeout=SQLITE_BUSY_TIMEOUT_MS / 1000):
            return False
        if self._path is not None:
            try:
                fcntl.flock(self._file(), fcntl.LOCK_EX)
            except BaseException:
                self.thread_lock.release()
                raise
        return True

    def release(self) -> None:
        if self._path is not None and self._fd is not None and self._fd_pid == os.getpid():
            fcntl.flock(self._fd, fcntl.LOCK_UN)
        self.thread_lock.release()

    def locked(self) -> bool:
        return self.thread_lock.locked()

    def _file(self) -> int:
        if self._fd is None or self._fd_pid != os.getpid():
            self._fd = os.open(self._path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
            self._fd_pid = os.getpid()
        return self._fd


_write_locks: "weakref.WeakKeyDictionary[Engine, SqliteWriterLock]" = weakref.WeakKeyDictionary()


def sqlite_write_lock(engine: Engine) -> SqliteWriterLock | None:
    """The writer lock of a SQLite archive engine (None for other databases)."""
    return _write_locks.get(engine)


def _serialize_sqlite_writes(engine: Engine, lock_path: str | None) -> None:
    """Take the SqliteWriterLock at a connection's first write statement, release it at
    its commit or rollback."""
    lock = _write_locks[engine] = SqliteWriterLock(lock_path)

    @event.listens_for(engine, "before_cursor_execute")
    def _take(connection, _cursor, statement, _parameters, _context, _many) -> None:
        writes = statement.lstrip()[:7].upper().startswith(_WRITE_PREFIXES)
        if writes and not connection.info.get("writing"):
            connection.info["writing"] = lock.acquire()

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
        on_disk = url.database and url.database != ":memory:"
        _serialize_sqlite_writes(engine, f"{url.database}.writers" if on_disk else None)
        return engine
    defaults = {key: value for key, value in POSTGRES_CONNECT_ARGS.items()
                if key not in url.query}
    return create_engine(url, pool_pre_ping=True, pool_size=10, max_overflow=40,
                         connect_args=defaults)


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
