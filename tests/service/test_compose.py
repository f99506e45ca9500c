"""docker-compose.yml (no Docker engine here): parse it and check that its commands and
environment are those of `make run` (scripts/run.sh) and the Settings."""

from __future__ import annotations

import re
from pathlib import Path

import yaml

from backend.core.config import Settings

ROOT = Path(__file__).resolve().parents[2]


def _compose() -> dict:
    return yaml.safe_load((ROOT / "docker-compose.yml").read_text())


def _run_sh() -> str:
    return (ROOT / "scripts" / "run.sh").read_text()


def _command(service: dict) -> str:
    command = service["command"]
    return " ".join(command) if isinstance(command, list) else command


def _run_sh_command(name: str) -> str:
    match = re.search(rf'^{name}="([^"]+)"', _run_sh(), re.MULTILINE)
    assert match, f"{name} not defined in scripts/run.sh"
    return match.group(1)


def test_services_and_their_settings():
    services = _compose()["services"]
    assert {"redis", "postgres", "backend", "worker"} <= set(services)
    redis = _command(services["redis"])
    assert "--maxmemory-policy noeviction" in redis and "--appendonly yes" in redis
    assert "pg_isready" in " ".join(services["postgres"]["healthcheck"]["test"])
    assert services["backend"]["depends_on"]["postgres"]["condition"] == "service_healthy"
    worker = services["worker"]
    assert "container_name" not in worker and "ports" not in worker   # --scale worker=N
    # Every service comes back by itself and says whether it is healthy.
    for name, service in services.items():
        assert service.get("restart") in ("always", "unless-stopped"), name
        assert service["healthcheck"]["test"], name
    assert "--healthcheck" in _command({"command": services["worker"]["healthcheck"]["test"]})


def test_commands_match_make_run():
    services = _compose()["services"]
    backend, worker = _command(services["backend"]), _command(services["worker"])
    migrate, api, work = (_run_sh_command(n) for n in ("MIGRATE_CMD", "API_CMD", "WORKER_CMD"))
    # The backend applies the migrations first, then serves.
    assert migrate in backend and api in backend
    assert backend.index(migrate) < backend.index(api)
    assert "--port 8000" in backend
    assert work in worker
    run_sh = _run_sh()
    for name in ("MIGRATE_CMD", "API_CMD", "WORKER_CMD"):
        assert f"${name}" in run_sh.split("set -euo pipefail", 1)[1]


def test_environment_matches_settings_and_run_sh():
    services = _compose()["services"]
    fields = {name.upper() for name in Settings.model_fields}
    run_sh = _run_sh()
    for name in ("backend", "worker"):
        environment = services[name]["environment"]
        assert {"DATABASE_URL", "REDIS_URL", "NUMBA_CACHE_DIR"} <= set(environment)
        assert environment["DATABASE_URL"].startswith("postgresql+psycopg://")
        assert environment["REDIS_URL"].startswith("redis://redis:6379")
        for key in environment:
            assert key in fields or key.startswith("NUMBA_"), f"{key} is not a Settings field"
        volumes = " ".join(services[name]["volumes"])
        assert environment["NUMBA_CACHE_DIR"] in volumes and "/app/data" in volumes
    assert services["backend"]["environment"] == services["worker"]["environment"]
    for key in ("DATABASE_URL", "REDIS_URL", "NUMBA_CACHE_DIR"):
        assert f"export {key}=" in run_sh
    volumes = _compose()["volumes"]
    assert {"data", "numba-cache"} <= set(volumes)


def test_make_runs_private_redis_keeps_its_data():
    """The private redis-server of `make run` writes an append-only file under data/redis,
    so queued runs survive its restart (tests/service/test_faults.py restarts one started
    with the same options)."""
    run_sh = _run_sh()
    line = run_sh[run_sh.index("redis-server --bind"):].split("&\n", 1)[0]
    assert "--appendonly yes" in line and '--dir "$ROOT/data/redis"' in line
    assert "--maxmemory-policy noeviction" in line
