from __future__ import annotations

from fastapi import APIRouter, Response
from redis.exceptions import RedisError
from sqlalchemy import text
from sqlalchemy.exc import SQLAlchemyError

import mesocrete
from backend.api.deps import QueueDep, SessionDep
from backend.jobqueue import worker_count
from backend.schemas import Health

router = APIRouter(prefix="/health", tags=["health"])


@router.get("", response_model=Health, responses={503: {"model": Health}})
def health(session: SessionDep, queue: QueueDep, response: Response) -> Health:
    """Database and Redis reachable; RQ workers on the queue; jobs waiting."""
    try:
        session.execute(text("SELECT 1"))
        database = True
    except SQLAlchemyError:
        database = False
    workers, queued = 0, None
    try:
        queue.connection.ping()
        redis = True
        workers = worker_count(queue)
        queued = queue.count
    except RedisError:
        redis = False
    ok = database and redis
    if not ok:
        response.status_code = 503
    return Health(status="ok" if ok else "degraded", database=database, redis=redis,
                  workers=workers, queue=queue.name, queued_jobs=queued,
                  version=mesocrete.__version__)
