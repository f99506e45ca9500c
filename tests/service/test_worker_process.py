"""A real worker subprocess (``python -m worker``, RQ's forking Worker): status seen from
the API, stopping a running job, and no numba recompilation in the forked work-horse."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest
from redis import Redis
from rq import Queue, Worker
from rq.job import Job, JobStatus
from rq.serializers import JSONSerializer

from .conftest import LONG_SPEC, SMALL_SPEC, spec_variant, submit

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def queue_name(archive) -> str:           # overrides conftest: the worker's queue
    return f"test-worker-{uuid.uuid4().hex[:8]}"


@pytest.fixture(scope="module")
def worker_process(archive, redis_url, queue_name, tmp_path_factory):
    env = {**os.environ, "DATABASE_URL": archive, "REDIS_URL": redis_url,
           "QUEUE_NAME": queue_name, "PROGRESS_INTERVAL_S": "0.1"}
    log = tmp_path_factory.mktemp("worker") / "worker.log"
    with open(log, "wb") as output:
        process = subprocess.Popen([sys.executable, "-m", "worker"], cwd=ROOT, env=env,
                                   stdout=output, stderr=subprocess.STDOUT)
    connection = Redis.from_url(redis_url)
    queue = Queue(queue_name, connection=connection, serializer=JSONSerializer)
    deadline = time.monotonic() + 240                 # warm_up compiles on a cold cache
    while Worker.count(queue=queue) == 0:
        if process.poll() is not None or time.monotonic() > deadline:
            process.kill()
            pytest.fail(f"worker did not start:\n{log.read_text()[-3000:]}")
        time.sleep(0.2)
    yield process, log
    for _ in range(2):                                # warm, then cold shutdown
        if process.poll() is None:
            process.send_signal(signal.SIGTERM)
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                pass
    if process.poll() is None:
        process.kill()
        process.wait()
    connection.close()


def _tbb_installed() -> bool:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return bool(version("tbb"))
    except PackageNotFoundError:
        return False


def wait_for(client, url: str, predicate, timeout: float, log: Path):
    deadline = time.monotonic() + timeout
    seen = []
    while time.monotonic() < deadline:
        body = client.get(url).json()
        seen.append((body["status"], (body.get("progress") or {}).get("fraction")))
        if predicate(body):
            return body, seen
        time.sleep(0.05)
    pytest.fail(f"timed out; seen {seen[-5:]}\nworker log:\n{log.read_text()[-3000:]}")


def test_stop_a_running_job_then_run_one_without_recompiling(service, worker_process):
    process, log = worker_process
    client = service.client

    # A long run: wait until it is running with progress, then cancel (stop) it.
    long_run = submit(client, spec_variant(LONG_SPEC))
    running, _ = wait_for(client, long_run["url"],
                          lambda b: b["status"] == "running" and (b["progress"] or {}).get("fraction", 0) > 0,
                          120, log)
    assert running["progress"]["strain"] is not None and running["worker_name"]
    canceled = client.post(f"{long_run['url']}/cancel")
    assert canceled.status_code == 200 and canceled.json()["status"] == "canceled"
    job = Job.fetch(long_run["id"], connection=service.queue.connection, serializer=JSONSerializer)
    deadline = time.monotonic() + 30
    while job.get_status() != JobStatus.STOPPED and time.monotonic() < deadline:
        time.sleep(0.1)
    assert job.get_status() == JobStatus.STOPPED
    body = client.get(long_run["url"]).json()
    assert body["status"] == "canceled" and body["summary"] is None
    assert [h["status"] for h in body["status_history"]] == ["queued", "running", "canceled"]
    assert process.poll() is None                     # the worker itself goes on

    # The same worker takes the next job: queued -> running -> finished, seen by the API.
    small = submit(client, spec_variant(SMALL_SPEC))
    assert client.get(small["url"]).json()["status"] in ("queued", "running")
    finished, seen = wait_for(client, small["url"], lambda b: b["status"] in ("finished", "failed"),
                              120, log)
    assert finished["status"] == "finished", finished["error"]
    assert [h["status"] for h in finished["status_history"]] == ["queued", "running", "finished"]
    meta = Job.fetch(small["id"], connection=service.queue.connection,
                     serializer=JSONSerializer).get_meta(refresh=True)
    assert meta["progress_writes"] > 0 and meta["progress"]["fraction"] == 1.0
    # warm_up() ran before the worker forked this job's work-horse: nothing compiled again.
    assert meta["numba_compilations"] == 0, f"{meta['numba_compilations']} compilations in the job"
    # The fork-safe TBB layer (mesocrete/mechanics/threading_layers.py), not OpenMP (numba would
    # have terminated the job) nor the slow workqueue, when the tbb wheel is installed.
    assert meta["threading_layer"] == ("tbb" if _tbb_installed() else "workqueue")
    assert client.get(f"{small['url']}/frames").json()["count"] > 0
    assert client.get("/api/health").json()["workers"] >= 1
