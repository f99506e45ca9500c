"""backend.api.submissions.archive_and_enqueue, on a batch as the API process groups
concurrent POSTs: each submission gets its own answer, in order (archived identical run,
new queued run, 429 over the client's limit, 503 when Redis is down), the new runs are in
the archive and on the queue, and nothing is queued twice."""

from __future__ import annotations

import uuid

import pytest
from redis import Redis
from rq import Queue
from rq.serializers import JSONSerializer
from sqlalchemy import select

from backend import crud
from backend.api.submissions import QueueUnavailable, Submission, archive_and_enqueue
from backend.core.config import Settings
from backend.core.db import session_factory
from backend.models import Run
from backend.schemas import RunSubmitted
from mesocrete.spec import SpecimenSpec

from .conftest import SMALL_SPEC, spec_variant


@pytest.fixture
def sessions(archive):
    return session_factory(archive)


@pytest.fixture
def queue(redis_url, queue_name):
    queue = Queue(queue_name, connection=Redis.from_url(redis_url), serializer=JSONSerializer)
    yield queue
    queue.empty()


def _submission(client: str, spec: dict | None = None) -> Submission:
    spec = SpecimenSpec.model_validate(spec or spec_variant(SMALL_SPEC))
    return Submission(spec=spec, name=None, tags=["batch"], client=client)


def test_a_batch_answers_each_submission_in_order(sessions, queue):
    settings = Settings(max_active_runs_per_client=3)
    finished_spec = spec_variant(SMALL_SPEC)
    with sessions() as session:                      # an archived finished run of one spec
        [first] = [o.answer for o in archive_and_enqueue(
            session, queue=queue, settings=settings,
            submissions=[_submission("ip:other", finished_spec)])]
        assert crud.mark_running(session, run_id=first.id, worker_name="w")
        assert crud.save_result(session, run_id=first.id, mesh_json_gz=b"", mesh_npz=b"",
                                curve_npz=b"", frames=[], summary={"peak_stress_mpa": 1.0},
                                wall_time_s=0.1)
    queue.empty()
    me, other = f"ip:{uuid.uuid4().hex}", f"ip:{uuid.uuid4().hex}"
    batch = [_submission(me), _submission(me, finished_spec), _submission(me),
             _submission(me), _submission(me), _submission(other)]
    with sessions() as session:
        outcomes = archive_and_enqueue(session, queue=queue, settings=settings, submissions=batch)
    answers = [o.answer for o in outcomes]
    # The row of each new run comes back with it (the API process keeps it, runviews).
    assert [o.run.id if o.run else None for o in outcomes] == [
        a.id if isinstance(a, RunSubmitted) and not a.cached else None for a in answers]
    kinds = ["cached" if isinstance(a, RunSubmitted) and a.cached else
             "queued" if isinstance(a, RunSubmitted) else type(a).__name__ for a in answers]
    assert kinds == ["queued", "cached", "queued", "queued", "ActiveRunLimit", "queued"]
    assert answers[1].id == first.id and answers[1].summary == {"peak_stress_mpa": 1.0}
    queued = [a.id for a in answers if isinstance(a, RunSubmitted) and not a.cached]
    assert sorted(queue.job_ids) == sorted(queued)   # each new run on the queue, once
    with sessions() as session:
        runs = crud.get_runs(session, run_ids=queued)
        assert sorted(runs) == sorted(queued)
        assert all(r.status == "queued" and r.tag_names == ["batch"] for r in runs.values())
        for answer in answers:
            if isinstance(answer, RunSubmitted) and not answer.cached:
                assert runs[answer.id].spec_hash == answer.spec_hash


def test_redis_down_fails_the_new_runs_with_503(sessions, queue):
    down = Queue(queue.name, connection=Redis(port=1, socket_connect_timeout=0.2),
                 serializer=JSONSerializer)
    client = f"ip:{uuid.uuid4().hex}"
    with sessions() as session:
        outcomes = archive_and_enqueue(session, queue=down, settings=Settings(),
                                       submissions=[_submission(client), _submission(client)])
    answers = [o.answer for o in outcomes]
    assert all(o.run is None for o in outcomes)
    assert all(isinstance(a, QueueUnavailable) for a in answers)
    with sessions() as session:
        rows = session.execute(select(Run.status, Run.error).where(Run.client == client)).all()
    assert len(rows) == 2
    assert all(status == "failed" and error.startswith("could not enqueue") for status, error in rows)
