"""The worker's progress writes against an archive that fails: the solver waits for each
write, so failed ones must back off (worker/jobs.py, ProgressReporter)."""

from __future__ import annotations

import contextlib

import pytest
from sqlalchemy.exc import OperationalError

from worker import jobs


class _Archive:
    """sessions() of an archive that is down until `up` is set; counts the attempts."""

    def __init__(self):
        self.up = False
        self.attempts = 0
        self.stored: list[dict] = []

    def __call__(self):
        self.attempts += 1
        if not self.up:
            raise OperationalError("connect", {}, Exception("connection timeout expired"))
        return contextlib.nullcontext()       # the session crud.update_progress gets


@pytest.fixture
def clock(monkeypatch):
    now = [1000.0]
    monkeypatch.setattr(jobs.time, "monotonic", lambda: now[0])
    return now


def test_failed_archive_progress_writes_back_off_and_resume(monkeypatch, clock):
    archive = _Archive()
    monkeypatch.setattr(jobs.crud, "update_progress",
                        lambda session, run_id, progress: archive.stored.append(progress))
    reporter = jobs.ProgressReporter(None, archive, "run", interval_s=0.5)
    for second in range(600):                     # ten minutes of progress, one a second
        reporter({"fraction": second / 1000, "strain": 1e-6 * second})
        clock[0] += 1.0
    # every call was due a write; the archive was tried at 0, 1, 2, 4, 8, 16, 32 s and
    # then once a minute, not 600 times
    assert reporter.writes == 600
    assert archive.attempts <= 7 + 600 / jobs.ARCHIVE_RETRY_MAX_S + 1
    archive.up = True
    clock[0] += jobs.ARCHIVE_RETRY_MAX_S          # the next try comes at the latest now
    for second in range(5):
        reporter({"fraction": 0.7 + second / 100})
        clock[0] += 1.0
    assert len(archive.stored) == 5              # back to a write per interval
    assert reporter.archive_failures == 0
