"""Workers that leave nothing behind, and the supervisor of `make run`.

- A work-horse dies with its worker (Linux's parent-death signal): a worker killed
  outright no longer leaves its horse computing for a service that is gone.
- A worker stopped cold (a second Ctrl-C or TERM) kills its horse, then puts the run
  back on the queue; so does the supervisor for a worker that died under a run.
  `return_to_queue` is that one rule: the run row goes from running back to queued and
  the job to the front of the queue, at most `Settings.max_interruptions` times; after
  that the run is failed with a message saying why.
- `Supervisor` (``python -m worker --workers N``) starts N workers, restarts one that
  dies after a back-off (1 s, doubling to 30 s; back to 1 s once a worker has run a
  minute), saying so on its output, and on SIGINT/SIGTERM stops them all: a warm stop,
  then a cold one after `stop_grace_s`, then SIGKILL.
"""

from __future__ import annotations

import ctypes
import logging
import os
import signal
import socket
import subprocess
import sys
import time
import uuid
from dataclasses import dataclass, field

from redis import Redis
from redis.exceptions import RedisError
from rq import Queue, Worker
from rq.job import JobStatus
from rq.registry import FailedJobRegistry, StartedJobRegistry
from rq.serializers import JSONSerializer
from sqlalchemy.exc import SQLAlchemyError

from backend import crud
from backend.core.config import Settings
from backend.core.db import session_factory
from backend.jobqueue import fetch_job

log = logging.getLogger("worker")

_PR_SET_PDEATHSIG = 1


def _find_prctl():
    # Looked up once, at import, in the parent: dlopen in a child forked from a threaded
    # process (the worker has RQ's and TBB's threads) can deadlock on the loader's lock.
    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        return None
    prctl.argtypes = [ctypes.c_int, ctypes.c_ulong, ctypes.c_ulong, ctypes.c_ulong,
                      ctypes.c_ulong]
    prctl.restype = ctypes.c_int
    return prctl


_PRCTL = _find_prctl()


def die_with_parent(sig: int = signal.SIGKILL) -> None:
    """Ask the kernel to send `sig` to this process when its parent dies (Linux)."""
    parent = os.getppid()
    if _PRCTL is None:  # pragma: no cover - not Linux
        return
    _PRCTL(_PR_SET_PDEATHSIG, int(sig), 0, 0, 0)
    if os.getppid() != parent:          # the parent died before the request took effect
        os.kill(os.getpid(), sig)


def return_to_queue(queue: Queue, *, job_id: str, reason: str, settings: Settings) -> str:
    """Give an interrupted run back to the queue, or fail it once it was interrupted
    more than `settings.max_interruptions` times. Returns 'requeued', 'failed' or
    'left' (the job had already ended or is gone)."""
    job = fetch_job(queue, job_id)
    if job is None or job.get_status() != JobStatus.STARTED:
        return "left"
    StartedJobRegistry(queue.name, connection=queue.connection,
                       serializer=JSONSerializer).remove_executions(job)
    interruptions = int(job.meta.get("interruptions", 0)) + 1
    give_up = interruptions > settings.max_interruptions
    message = (f"{reason}; interrupted {interruptions} times, so not re-queued again: "
               "submit it again" if give_up else f"{reason}: re-queued")
    requeued = True
    try:
        with session_factory(settings.database_url)() as session:
            if give_up:
                crud.mark_failed(session, run_id=job_id, message=message)
            else:
                requeued = crud.mark_requeued(session, run_id=job_id, detail=message)
    except SQLAlchemyError as exc:
        # The job is still put back: the next attempt marks the row running again.
        log.warning("run %s: the archive did not take the change (%s)", job_id, exc)
    if give_up:
        job.set_status(JobStatus.FAILED)
        FailedJobRegistry(queue.name, connection=queue.connection,
                          serializer=JSONSerializer).add(job, exc_string=message)
        log.warning("run %s failed: %s", job_id, message)
        return "failed"
    if not requeued:                      # finished or canceled meanwhile
        return "left"
    job.meta["interruptions"] = interruptions
    job.save_meta()
    queue.enqueue_job(job, at_front=True)
    log.warning("run %s: %s", job_id, message)
    return "requeued"


class ServiceWorker(Worker):
    """RQ's forking Worker whose horse dies with it and whose cold stop re-queues."""

    settings: Settings | None = None

    def fork_work_horse(self, job, queue):
        from worker.spool import FORK_GUARD

        with FORK_GUARD:
            super().fork_work_horse(job, queue)

    def main_work_horse(self, job, queue):
        die_with_parent(signal.SIGKILL)
        super().main_work_horse(job, queue)

    def request_force_stop(self, signum, frame):
        job_id = self.get_current_job_id()
        try:
            super().request_force_stop(signum, frame)
        except SystemExit:
            # The horse is dead (RQ killed and reaped it); its run must not stay running.
            if job_id and self.settings is not None:
                for queue in self.queues:
                    try:
                        return_to_queue(queue, job_id=job_id, settings=self.settings,
                                        reason=f"the worker running it ({self.name}) was stopped")
                    except RedisError as exc:
                        log.warning("run %s: could not re-queue (%s)", job_id, exc)
            raise


def release_dead_worker(connection: Redis, *, name: str, queue: Queue, settings: Settings,
                        status: int | None) -> str | None:
    """After worker `name` died: its run back to the queue (or failed), its registration
    removed. Returns what became of its run (None: it had none)."""
    worker = Worker.find_by_key(Worker.redis_worker_namespace_prefix + name,
                                connection=connection, serializer=JSONSerializer)
    if worker is None:
        return None
    job_id = worker.get_current_job_id()
    outcome = None
    if job_id:
        outcome = return_to_queue(queue, job_id=job_id, settings=settings,
                                  reason=f"the worker running it ({name}) died (status {status})")
    worker.register_death()
    return outcome


@dataclass
class _Slot:
    index: int
    process: subprocess.Popen | None = None
    name: str = ""
    started: float = 0.0
    delay_s: float = 0.0
    restart_at: float | None = None
    restarts: int = 0
    history: list[int | None] = field(default_factory=list)


class Supervisor:
    """N `python -m worker` processes, restarted when they die, stopped together."""

    BACKOFF_FIRST_S = 1.0
    BACKOFF_MAX_S = 30.0
    HEALTHY_AFTER_S = 60.0

    def __init__(self, *, n_workers: int, worker_args: list[str], settings: Settings,
                 connection: Redis, queue: Queue, stop_grace_s: float = 2.0):
        self.slots = [_Slot(index=i + 1) for i in range(n_workers)]
        self.worker_args, self.settings = worker_args, settings
        self.connection, self.queue = connection, queue
        self.stop_grace_s = stop_grace_s
        self.stopping = False

    def _say(self, text: str) -> None:
        print(f"supervisor: {text}", flush=True)

    def _start(self, slot: _Slot) -> None:
        slot.name = f"{socket.gethostname()}.{os.getpid()}.w{slot.index}.{uuid.uuid4().hex[:6]}"
        slot.process = subprocess.Popen(
            [sys.executable, "-m", "worker", "--name", slot.name, *self.worker_args],
            preexec_fn=lambda: die_with_parent(signal.SIGTERM))
        slot.started, slot.restart_at = time.monotonic(), None

    def _on_exit(self, slot: _Slot, status: int) -> None:
        ran = time.monotonic() - slot.started
        try:
            outcome = release_dead_worker(self.connection, name=slot.name, queue=self.queue,
                                          settings=self.settings, status=status)
        except RedisError as exc:
            outcome = f"not released ({exc})"
        if ran >= self.HEALTHY_AFTER_S or slot.delay_s == 0:
            slot.delay_s = self.BACKOFF_FIRST_S
        else:
            slot.delay_s = min(2 * slot.delay_s, self.BACKOFF_MAX_S)
        slot.restarts += 1
        slot.history.append(status)
        job = f"; its run was {outcome}" if outcome else ""
        self._say(f"worker {slot.index} (pid {slot.process.pid}) exited with status {status} "
                  f"after {ran:.0f} s{job}; restarting it in {slot.delay_s:g} s")
        slot.process, slot.restart_at = None, time.monotonic() + slot.delay_s

    def _request_stop(self, signum, _frame) -> None:
        if self.stopping:   # a second signal: no more waiting
            self.stop_grace_s = 0.0
        self.stopping = True

    def run(self) -> int:
        signal.signal(signal.SIGINT, self._request_stop)
        signal.signal(signal.SIGTERM, self._request_stop)
        for slot in self.slots:
            self._start(slot)
        self._say(f"{len(self.slots)} worker(s) started")
        while not self.stopping:
            now = time.monotonic()
            for slot in self.slots:
                if slot.process is not None and (status := slot.process.poll()) is not None:
                    self._on_exit(slot, status)
                elif slot.process is None and slot.restart_at is not None and now >= slot.restart_at:
                    self._start(slot)
                    self._say(f"worker {slot.index} restarted (pid {slot.process.pid})")
            time.sleep(0.2)
        self.stop()
        return 0

    def stop(self) -> None:
        alive = [s for s in self.slots if s.process is not None and s.process.poll() is None]
        self._say(f"stopping {len(alive)} worker(s)")
        # RQ: the first TERM is a warm stop (an idle worker exits at once), a second one
        # more than a second later is cold (kill the horse; ServiceWorker re-queues).
        for slot in alive:
            slot.process.send_signal(signal.SIGTERM)
        self._wait(alive, max(self.stop_grace_s, 1.2))
        for slot in alive:
            if slot.process.poll() is None:
                slot.process.send_signal(signal.SIGTERM)
        self._wait(alive, 10.0)
        for slot in alive:
            if slot.process.poll() is None:
                slot.process.kill()
                slot.process.wait()
                try:
                    release_dead_worker(self.connection, name=slot.name, queue=self.queue,
                                        settings=self.settings, status=-9)
                except RedisError:
                    pass
        self._say("all workers stopped")

    @staticmethod
    def _wait(slots: list[_Slot], seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline and any(s.process.poll() is None for s in slots):
            time.sleep(0.05)
