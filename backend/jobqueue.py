"""The RQ side of the backend: enqueue by dotted name, read job state, cancel, reconcile.

The web process never imports the solver: jobs are enqueued as the string
``"worker.jobs.run_simulation"``; the RQ job id is the run id; JSON serializer only.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import timedelta
from typing import Any

from redis import Redis
from redis.asyncio import Redis as AsyncRedis
from redis.exceptions import RedisError
from rq import Queue, Worker
from rq.command import send_stop_job_command
from rq.exceptions import InvalidJobOperation, NoSuchJobError
from rq.job import Callback, Job, JobStatus
from rq.registry import StartedJobRegistry
from rq.serializers import JSONSerializer
from sqlalchemy.orm import Session

from backend import crud
from backend.core.config import Settings
from backend.models import Run, utc_now

log = logging.getLogger(__name__)

JOB_FUNCTION = "worker.jobs.run_simulation"
FAILURE_CALLBACK = "worker.jobs.on_job_failure"


_REDIS_OPTIONS = dict(socket_connect_timeout=2, socket_timeout=10, health_check_interval=30)


def connect_redis(redis_url: str) -> Redis:
    return Redis.from_url(redis_url, **_REDIS_OPTIONS)


def connect_async_redis(redis_url: str) -> AsyncRedis:
    """The event loop's client (the API's hot reads); RQ itself needs the blocking one."""
    return AsyncRedis.from_url(redis_url, **_REDIS_OPTIONS)


def make_queue(redis: Redis, name: str) -> Queue:
    return Queue(name, connection=redis, serializer=JSONSerializer)


def enqueue_runs(queue: Queue, *, runs: Sequence[crud.NewRun], settings: Settings) -> None:
    """Enqueue the jobs of new runs in one pipeline (one round trip for all of them,
    instead of RQ's two per job)."""
    with queue.connection.pipeline() as pipe:
        for run in runs:
            queue.enqueue(
                JOB_FUNCTION, run.id, job_id=run.id, job_timeout=run.job_timeout_s,
                result_ttl=settings.result_ttl_s, failure_ttl=settings.failure_ttl_s,
                description=f"simulate run {run.id} ({run.estimated_cells} cells)",
                on_failure=Callback(FAILURE_CALLBACK), pipeline=pipe)
        pipe.execute()


def fetch_job(queue: Queue, run_id: str) -> Job | None:
    try:
        return Job.fetch(run_id, connection=queue.connection, serializer=JSONSerializer)
    except NoSuchJobError:
        return None


def worker_count(queue: Queue) -> int:
    return Worker.count(connection=queue.connection, queue=queue)


def _last_line(text: str | None) -> str | None:
    lines = [line for line in (text or "").strip().splitlines() if line.strip()]
    return lines[-1].strip()[:500] if lines else None


@dataclass
class JobSnapshot:
    status: str | None                     # RQ JobStatus value, None: no such job
    meta: dict[str, Any] = field(default_factory=dict)
    worker_name: str | None = None


#: The fields of a job's hash that a snapshot reads (as RQ writes them, Job.to_dict).
SNAPSHOT_FIELDS = ("status", "meta", "worker_name")


def snapshot_from_fields(values: list[bytes | None]) -> JobSnapshot:
    """A JobSnapshot from the SNAPSHOT_FIELDS of a job's hash."""
    status, meta, worker_name = values
    if status is None:
        return JobSnapshot(status=None)
    try:
        meta = JSONSerializer.loads(meta) if meta else {}
    except ValueError:
        meta = {}
    return JobSnapshot(status=status.decode(), meta=meta if isinstance(meta, dict) else {},
                       worker_name=worker_name.decode() if worker_name else None)


def failure_message(queue: Queue, run_id: str) -> str | None:
    """The last line of a failed job's traceback (the whole job is loaded for it)."""
    job = fetch_job(queue, run_id)
    result = job.latest_result() if job is not None else None
    return _last_line(result.exc_string if result else None)


def job_snapshots(queue: Queue, run_ids: Sequence[str]) -> dict[str, JobSnapshot]:
    """The jobs' status, meta and worker, their hashes read in one pipeline. Job.fetch
    on every GET of an active run cost more than the rest of the request."""
    if not run_ids:
        return {}
    with queue.connection.pipeline(transaction=False) as pipe:
        for run_id in run_ids:
            pipe.hmget(Job.key_for(run_id), SNAPSHOT_FIELDS)
        return {run_id: snapshot_from_fields(values)
                for run_id, values in zip(run_ids, pipe.execute())}


#: StartedJobRegistry.cleanup() (which moves jobs of dead workers to the failed registry)
#: costs several Redis round trips; run it at most this often per process and queue, not on
#: every GET of an active run. Workers run the same cleanup in their own maintenance.
REGISTRY_CLEANUP_INTERVAL_S = 5.0
_last_cleanup: dict[str, float] = {}


def claim_registry_cleanup(queue: Queue) -> bool:
    """True (and the next cleanup is then REGISTRY_CLEANUP_INTERVAL_S away) if this
    process's cleanup of the queue's started-job registry is due: the caller runs it."""
    now = time.monotonic()
    last = _last_cleanup.get(queue.name)
    if last is not None and now - last < REGISTRY_CLEANUP_INTERVAL_S:
        return False
    _last_cleanup[queue.name] = now
    return True


def cleanup_started_registry(queue: Queue) -> None:
    """Move the jobs of dead workers to the failed registry (their status becomes failed)."""
    StartedJobRegistry(queue.name, connection=queue.connection,
                       serializer=JSONSerializer).cleanup()


def reconcile(session: Session, *, run: Run, queue: Queue, settings: Settings,
              snapshot: JobSnapshot | None = None) -> dict[str, Any] | None:
    """Bring an active run's row in line with its RQ job and return live progress.

    - the job failed although the run row says queued/running (work-horse killed, job
      abandoned by a dead worker and cleaned up, timeout): the run becomes failed;
    - the job was stopped or canceled: canceled;
    - the job is gone from Redis (flushed, expired) for longer than the grace period:
      failed with a message saying so.
    Returns the job's progress from ``job.meta`` (fresher than the row) if running.
    `snapshot`: the job as the caller just read it (else it is read here).
    """
    if run.status not in ("queued", "running"):
        return None
    try:
        if claim_registry_cleanup(queue):
            cleanup_started_registry(queue)
            snapshot = None                     # the cleanup may have failed the job
        if snapshot is None:
            snapshot = job_snapshots(queue, [run.id])[run.id]
        failed = snapshot.status == JobStatus.FAILED.value
        error = failure_message(queue, run.id) if failed else None
    except RedisError as exc:
        log.warning("reconcile %s: Redis unreachable (%s)", run.id, exc)
        return None
    changed = False
    if snapshot.status is None:
        if utc_now() - run.created_at > timedelta(seconds=settings.lost_job_grace_s):
            changed = crud.mark_failed(
                session, run_id=run.id,
                message="the job is no longer in the queue (Redis was flushed or the job expired)")
    elif failed:
        reason = error or "the job failed"
        if "AbandonedJobError" in reason or "Moved to FailedJobRegistry" in reason:
            reason = "the worker running this job stopped responding (abandoned job)"
        changed = crud.mark_failed(session, run_id=run.id, message=f"worker: {reason}")
    elif snapshot.status in (JobStatus.STOPPED.value, JobStatus.CANCELED.value):
        changed = crud.mark_canceled(session, run_id=run.id, detail=f"job {snapshot.status}")
    if changed:
        session.refresh(run)
        return None
    progress = snapshot.meta.get("progress")
    return progress if run.status == "running" and isinstance(progress, dict) else None


def cancel(queue: Queue, *, run_id: str) -> str:
    """Cancel a queued job or stop a running one. Returns what was done:
    'canceled', 'stopped' or 'gone' (no job left to act on)."""
    job = fetch_job(queue, run_id)
    if job is None:
        return "gone"
    status = job.get_status(refresh=False)
    if status == JobStatus.STARTED:
        try:
            send_stop_job_command(queue.connection, run_id, serializer=JSONSerializer)
            return "stopped"
        except InvalidJobOperation:
            pass  # not executing any more: fall through to cancel
    if status in (JobStatus.FINISHED, JobStatus.FAILED, JobStatus.STOPPED, JobStatus.CANCELED):
        return "gone"
    try:
        job.cancel()
    except InvalidJobOperation:
        return "gone"
    return "canceled"
