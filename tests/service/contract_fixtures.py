"""A real API server for the contract tests: `uvicorn backend.main:app` as `make run`
starts it, on a free loopback port, an archive and a queue of the test's own."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from contextlib import contextmanager
from pathlib import Path

import httpx

from ..network import free_port
from .processes import ROOT, stop, wait_for


@contextmanager
def api_server(*, database_url: str, redis_url: str, queue_name: str, log_path: Path,
               access_log: bool = False, **env: str):
    """Yield the base URL of a uvicorn serving the app (migrations already applied);
    with `access_log`, uvicorn writes a line per request to `log_path`."""
    port = free_port()
    environment = {**os.environ, "DATABASE_URL": database_url, "REDIS_URL": redis_url,
                   "QUEUE_NAME": queue_name, "BIND_HOST": "127.0.0.1",
                   "PYTHONUNBUFFERED": "1", **env}
    with open(log_path, "a") as log:
        process = subprocess.Popen(
            [sys.executable, "-m", "uvicorn", "backend.main:app", "--timeout-keep-alive", "75",
             "--host", "127.0.0.1", "--port", str(port),
             *(["--log-level", "info"] if access_log else ["--log-level", "warning",
                                                          "--no-access-log"])],
            cwd=ROOT, env=environment, stdout=log, stderr=subprocess.STDOUT)
    base = f"http://127.0.0.1:{port}"

    def healthy() -> bool:
        assert process.poll() is None, f"uvicorn exited: {log_path.read_text()[-2000:]}"
        try:
            return httpx.get(f"{base}/api/health", timeout=2).status_code in (200, 503)
        except httpx.HTTPError:
            return False

    try:
        wait_for(healthy, 60, "uvicorn to answer /api/health", interval=0.2)
        yield base
    finally:
        stop(process)


_ACCESS_LINE = re.compile(r'"([A-Z]+) (/[^ ?"]*)\S* HTTP/1\.1" (\d{3})')


def operations_reached_with(log_path: Path, ids: set[str],
                            templates: list[tuple[str, str]]) -> dict[str, set[int]]:
    """From an access log: the operations ("METHOD /template") that were asked for with a
    path naming one of `ids`, and the statuses they answered. `templates`: (method, path
    template) of the document's operations."""
    patterns = [(method.upper(), template,
                 re.compile(re.sub(r"\\\{\w+\\\}", "([^/]+)", re.escape(template)) + "$"))
                for method, template in templates if "{" in template]
    reached: dict[str, set[int]] = {}
    for method, path, status in _ACCESS_LINE.findall(log_path.read_text(errors="replace")):
        for op_method, template, pattern in patterns:
            match = pattern.match(path)
            if op_method == method and match and any(value in ids for value in match.groups()):
                reached.setdefault(f"{method} {template}", set()).add(int(status))
                break
    return reached
