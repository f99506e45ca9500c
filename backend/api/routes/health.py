from __future__ import annotations

import asyncio
import logging
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from typing import Any

from fastapi import APIRouter, Request, Response
from sqlalchemy import text

import mesocrete
from backend.api.deps import QueueDep
from backend.jobqueue import worker_count
from backend.schemas import Health

router = APIRouter(prefix="/health", tags=["health"])
log = logging.getLogger(__name__)

#: Seconds /api/health waits for the archive and Redis (checked at the same time). Under
#: docker-compose.yml's 5 s healthcheck timeout: a hung dependency, which the archive's
#: own deadlines end only after up to a minute, reads as "degraded", not as a probe that
#: timed out with no answer.
HEALTH_WAIT_S = 2.0


class SingleFlightCheck:
    """Runs `check` in a daemon thread of its own, one run at a time.

    A health request that finds a run in flight waits on that run instead of starting
    another, so a hung archive or Redis holds one thread here, however often the
    healthcheck asks (a daemon thread: nor does it hold up the process's exit)."""

    def __init__(self, name: str, check: Callable[[], Any]):
        self.name = name
        self._check = check
        self._lock = threading.Lock()
        self._running: Future | None = None

    def start(self) -> Future:
        with self._lock:
            if self._running is None or self._running.done():
                future: Future = Future()
                threading.Thread(target=self._run, args=(future,), daemon=True,
                                 name="health-check").start()
                self._running = future
            return self._running

    def _run(self, future: Future) -> None:
        try:
            future.set_result(self._check())
        except BaseException as error:     # any failure reads as "not reachable"
            log.warning("health check of the %s failed: %s: %s", self.name,
                        type(error).__name__, error)
            future.set_exception(error)


class HealthChecks:
    """The archive's and the queue's checks for one app."""

    def __init__(self, sessions, queue):
        def database() -> None:
            with sessions() as session:
                session.execute(text("SELECT 1"))

        def redis() -> tuple[int, int]:
            queue.connection.ping()
            return worker_count(queue), queue.count

        self.database = SingleFlightCheck("archive", database)
        self.redis = SingleFlightCheck("queue (Redis)", redis)


#: How often the endpoint looks whether its checks are done.
POLL_S = 0.01


def _passed(future: Future) -> bool:
    """Whether the check is done and did not fail."""
    return future.done() and future.exception() is None


@router.get("", response_model=Health, responses={503: {"model": Health}})
async def health(request: Request, queue: QueueDep, response: Response) -> Health:
    """Database and Redis reachable; RQ workers on the queue; jobs waiting. Answers within
    HEALTH_WAIT_S seconds: a check not done by then counts as unreachable.

    ``async`` and polling, so that it needs no thread of the pool that the other routes
    run in: requests hung on the archive may hold all of them."""
    checks: HealthChecks = request.app.state.health_checks
    runs = checks.database.start(), checks.redis.start()
    deadline = time.monotonic() + HEALTH_WAIT_S
    while not all(run.done() for run in runs) and time.monotonic() < deadline:
        await asyncio.sleep(POLL_S)
    database, redis = (_passed(run) for run in runs)
    workers, queued = runs[1].result() if redis else (0, None)
    ok = database and redis
    if not ok:
        response.status_code = 503
    return Health(status="ok" if ok else "degraded", database=database, redis=redis,
                  workers=workers, queue=queue.name, queued_jobs=queued,
                  version=mesocrete.__version__)
