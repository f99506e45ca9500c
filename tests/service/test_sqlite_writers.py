"""The SQLite archive's writers: many threads writing at once all succeed, and a writer's
lock is released at commit and at rollback (also when a failed write is rolled back)."""

from __future__ import annotations

import threading

import pytest
from sqlalchemy import Column, Integer, MetaData, String, Table, func, insert, select
from sqlalchemy.exc import IntegrityError

from backend.core.db import create_archive_engine, sqlite_write_lock

metadata = MetaData()
rows = Table("rows", metadata, Column("id", Integer, primary_key=True),
             Column("who", String(32), nullable=False))


@pytest.fixture
def engine(tmp_path):
    engine = create_archive_engine(f"sqlite:///{tmp_path}/archive.db")
    metadata.create_all(engine)
    yield engine
    engine.dispose()


def test_concurrent_writers_all_commit(engine):
    errors: list[BaseException] = []

    def write(who: int) -> None:
        try:
            for k in range(25):
                with engine.begin() as connection:
                    connection.execute(insert(rows).values(who=f"{who}-{k}"))
        except BaseException as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    threads = [threading.Thread(target=write, args=(i,)) for i in range(16)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    with engine.connect() as connection:
        assert connection.scalar(select(func.count()).select_from(rows)) == 16 * 25
    assert not sqlite_write_lock(engine).locked()


def test_lock_is_held_only_inside_a_write_transaction(engine):
    lock = sqlite_write_lock(engine)
    with engine.connect() as connection:
        connection.execute(select(rows))
        assert not lock.locked()                      # reads never take it
        connection.execute(insert(rows).values(id=1, who="a"))
        assert lock.locked()
        connection.commit()
        assert not lock.locked()
        connection.execute(insert(rows).values(id=2, who="b"))
        connection.rollback()
        assert not lock.locked()
        with pytest.raises(IntegrityError):
            connection.execute(insert(rows).values(id=1, who="duplicate"))
        connection.rollback()
        assert not lock.locked()
    with engine.connect() as connection:              # closed without commit: rolled back
        connection.execute(insert(rows).values(id=3, who="c"))
    assert not lock.locked()


def test_postgresql_engines_have_no_process_lock():
    engine = create_archive_engine("postgresql+psycopg://postgres@127.0.0.1:5432/test")
    assert sqlite_write_lock(engine) is None
    engine.dispose()


def _try_flock(path: str) -> bool:
    """In a fresh process: can the writers' file be locked right now?"""
    import subprocess
    import sys

    code = ("import fcntl, sys\nf = open(sys.argv[1], 'a')\n"
            "try:\n    fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)\nexcept BlockingIOError:\n"
            "    sys.exit(1)\n")
    return subprocess.run([sys.executable, "-c", code, path]).returncode == 0


def test_writers_in_other_processes_wait_for_the_lock(engine, tmp_path):
    path = f"{tmp_path}/archive.db.writers"
    with engine.connect() as connection:
        connection.execute(insert(rows).values(id=1, who="a"))
        assert not _try_flock(path)                   # held across processes while writing
        connection.commit()
    assert _try_flock(path)                           # and released at commit


def test_a_forked_child_does_not_share_its_parents_lock(engine, tmp_path):
    import os

    lock = sqlite_write_lock(engine)
    assert lock.acquire()
    pid = os.fork()
    if pid == 0:                                      # child: the parent holds the lock
        import fcntl

        try:
            fcntl.flock(lock._file(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            os._exit(0)                               # wrongly got it
        except BlockingIOError:
            os._exit(3)
    _, status = os.waitpid(pid, 0)
    lock.release()
    assert os.waitstatus_to_exitcode(status) == 3
