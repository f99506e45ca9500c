"""One Settings object, read from the environment (STYLE principle 11).

Physics belongs to the SpecimenSpec, never here.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Literal

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

#: Repository (or image) root: backend/core/config.py -> ../../
ROOT = Path(__file__).resolve().parents[2]
DATA_DIR = ROOT / "data"


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_file=None, extra="ignore", case_sensitive=False)

    database_url: str = Field(
        f"sqlite:///{DATA_DIR / 'mesocrete.db'}",
        description="SQLAlchemy URL of the archive: SQLite file under data/ by default, "
                    "or postgresql+psycopg://user@host/db.")
    redis_url: str = Field("redis://127.0.0.1:6379/0", description="Redis holding the RQ queue.")
    queue_name: str = Field("mesocrete", description="RQ queue the workers listen on.")

    max_page_size: int = Field(200, ge=1, description="Largest `limit` of a list page (runs, "
                                                     "studies); a larger one is a 422.")
    default_page_size: int = Field(50, ge=1)
    max_active_runs_per_client: int = Field(
        20, ge=0,
        description="Queued + running runs one client (token, else IP) may have; 0 = no limit.")
    max_body_bytes: int = Field(
        256 * 1024, ge=1024,
        description="Largest request body (bytes); a larger one is refused (413) unread.")
    max_estimated_seconds: float = Field(
        2 * 24 * 3600, gt=0,
        description="Largest estimated solver time of one run (s, backend/cost.py); a "
                    "costlier spec is a 422 before anything is queued.")
    anonymous_read: Literal["auto", "yes", "no"] = Field(
        "auto", description="Reading without a token once tokens exist: `auto` allows it "
                            "when the server listens on loopback only (BIND_HOST).")
    bind_host: str = Field(
        "127.0.0.1", description="Address the API listens on (scripts/run.sh sets it from "
                                 "HOST); decides `anonymous_read=auto`.")
    spool_dir: Path = Field(
        DATA_DIR / "spool",
        description="Where a worker keeps a finished result it could not store (archive "
                    "unreachable) until it is recorded.")
    persist_attempts: int = Field(
        4, ge=1, description="Tries to store a finished result before it is spooled.")
    persist_retry_delay_s: float = Field(
        0.5, ge=0, description="Wait before the second try; doubled for each later one.")
    spool_retry_interval_s: float = Field(
        5.0, gt=0, description="How often a worker tries to record its spooled results.")
    max_interruptions: int = Field(
        2, ge=0, description="Times a run may be re-queued after its worker died or was "
                             "stopped under it, before it is failed instead.")

    progress_interval_s: float = Field(
        0.5, gt=0, description="Least time between progress writes of a job (Redis and DB).")
    job_timeout_min_s: int = Field(600, ge=1, description="Floor of the per-job timeout (s).")
    job_timeout_max_s: int = Field(7 * 24 * 3600, ge=1, description="Ceiling of the per-job timeout (s).")
    spring_updates_per_s: float = Field(
        5e6, gt=0,
        description="Throughput assumed by the job cost estimate (spring updates per second, "
                    "deliberately pessimistic: the estimate sets a timeout, not a promise).")
    failure_ttl_s: int = Field(7 * 24 * 3600, description="How long RQ keeps failed jobs.")
    result_ttl_s: int = Field(24 * 3600, description="How long RQ keeps finished jobs (the DB is the record).")
    lost_job_grace_s: float = Field(
        60.0, description="A queued run whose RQ job is missing for longer than this is "
                          "reported failed (Redis flushed or job expired).")

    frontend_dir: Path = Field(ROOT / "frontend", description="Static UI served at / if it exists.")

    @property
    def anonymous_read_allowed(self) -> bool:
        loopback = self.bind_host in ("127.0.0.1", "::1", "localhost")
        return self.anonymous_read == "yes" or (self.anonymous_read == "auto" and loopback)


@lru_cache
def get_settings() -> Settings:
    return Settings()
