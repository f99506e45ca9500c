"""GET /api/simulations/{id} answers from the row an API process kept
(backend/api/runviews.py), and still shows every change the moment the archive and the
job show it: the worker starting, its progress, a cancel by another API process, a failed
job run again. The worker's side is played here by the same crud calls and RQ status
writes the worker makes."""

from __future__ import annotations

import pytest
from rq.job import Job, JobStatus
from rq.serializers import JSONSerializer

from backend import crud
from backend.models import utc_now

from .conftest import SMALL_SPEC, spec_variant, submit


@pytest.fixture
def run(service) -> dict:
    run = submit(service.client, spec_variant(SMALL_SPEC))
    assert service.client.get(run["url"]).json()["status"] == "queued"   # now kept
    return run


def _job(service, run_id: str) -> Job:
    return Job.fetch(run_id, connection=service.queue.connection, serializer=JSONSerializer)


def _start(service, run_id: str) -> Job:
    """What the worker does when it takes the job: RQ marks it started, the job marks the run."""
    job = _job(service, run_id)
    job.set_status(JobStatus.STARTED)
    with service.app.state.sessionmaker() as session:
        assert crud.mark_running(session, run_id=run_id, worker_name="worker-a")
    return job


def _progress(job: Job, fraction: float) -> dict:
    progress = {"fraction": fraction, "strain": 0.002 * fraction, "stress_mpa": 30.0 * fraction,
                "updated_at": utc_now().isoformat()}
    job.meta["progress"] = progress
    job.save_meta()
    return progress


def test_a_polled_run_shows_the_start_and_the_jobs_progress(service, run):
    job = _start(service, run["id"])
    started = service.client.get(run["url"]).json()
    assert started["status"] == "running" and started["worker_name"] == "worker-a"
    assert [h["status"] for h in started["status_history"]] == ["queued", "running"]

    for fraction in (0.25, 0.5):                     # progress only in the job, not the row
        progress = _progress(job, fraction)
        body = service.client.get(run["url"]).json()
        assert body["progress"]["fraction"] == fraction
        assert body["progress"]["stress_mpa"] == pytest.approx(progress["stress_mpa"])
        assert body["updated_at"] == body["progress"]["updated_at"]
    with service.app.state.sessionmaker() as session:  # the row was not touched
        assert crud.get_run(session, run_id=run["id"]).progress["fraction"] == 0.0


def test_a_cancel_by_another_api_process_shows_at_once(service, run):
    from fastapi.testclient import TestClient

    from backend.core.config import Settings
    from backend.main import create_app

    with TestClient(create_app(Settings())) as other:  # a second API process
        canceled = other.post(f"{run['url']}/cancel")
        assert canceled.status_code == 200 and canceled.json()["status"] == "canceled"
    assert service.client.get(run["url"]).json()["status"] == "canceled"


def test_a_failed_run_that_is_run_again_shows_running(service, run):
    job = _job(service, run["id"])
    job.set_status(JobStatus.FAILED)
    with service.app.state.sessionmaker() as session:
        assert crud.mark_failed(session, run_id=run["id"], message="worker: boom")
    failed = service.client.get(run["url"]).json()
    assert failed["status"] == "failed" and failed["error"] == "worker: boom"

    _start(service, run["id"])                        # `rq requeue`, and a worker takes it
    again = service.client.get(run["url"]).json()
    assert again["status"] == "running" and again["error"] is None


def test_a_finished_run_is_served_without_redis(service):
    """A final run's answer is kept whole: it no longer needs the job (nor its TTL)."""
    run = submit(service.client, spec_variant(SMALL_SPEC))
    service.burst()
    finished = service.client.get(run["url"]).json()
    assert finished["status"] == "finished" and finished["summary"]["peak_stress_mpa"] > 0
    service.queue.connection.delete(Job.key_for(run["id"]))
    assert service.client.get(run["url"]).json() == finished


def test_the_kept_row_of_a_new_run_is_what_the_archive_holds(service):
    """The process that archived a run answers its first GET from the row it wrote; that
    answer is the one a process reading the archive gives."""
    from fastapi.testclient import TestClient

    from backend.core.config import Settings
    from backend.main import create_app

    run = submit(service.client, spec_variant(SMALL_SPEC), name="kept", tags=["a", "b"])
    assert run["id"] in service.app.state.run_views._kept           # kept at the POST
    mine = service.client.get(run["url"]).json()
    with TestClient(create_app(Settings())) as other:                # reads the archive
        assert other.get(run["url"]).json() == mine
    assert mine["status"] == "queued" and mine["tags"] == ["a", "b"] and mine["name"] == "kept"
