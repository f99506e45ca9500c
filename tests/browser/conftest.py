"""Browser tests: Debian's Chromium (Playwright, sync API) against a REAL backend (uvicorn
subprocess on a free loopback port, SQLite in a tmp dir) and REAL RQ workers
(``python -m worker`` subprocesses) on the tests' Redis database (``redis_url`` of
tests/conftest.py, $TEST_REDIS_URL) with a queue of their own.

Chromium: /usr/bin/chromium (``make test`` installs it through
``scripts/ensure-chromium.sh``); the tests fail, saying so, when it is missing. Screenshots of every page go to $SCREENSHOT_DIR (default
build/screenshots, git-ignored, so a test run does not rewrite tracked files); refresh the
committed ones with ``SCREENSHOT_DIR=docs/screenshots pytest -m browser tests/browser``.
"""

from __future__ import annotations

import contextlib
import copy
import os
import random
import subprocess
import sys
import time
import uuid
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from ..network import free_port

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync"]
SCREENSHOT_DIR = Path(os.environ.get("SCREENSHOT_DIR", ROOT / "build" / "screenshots"))
N_WORKERS = 2

#: A specimen the real solver finishes in a few seconds: 20 × 40 mm, ~130 cells, one
#: aggregate size, loaded to the peak.
TINY_SPEC = {
    "name": "tiny",
    "geometry": {"width_mm": 20, "height_mm": 40, "cell_size_mm": 2.5},
    "aggregates": {"enabled": True, "grading": [{"diameter_mm": 8, "percent": 100}], "area_fraction": 0.3},
    "loading": {"deliver": "peak", "n_frames": 12},
}

#: The speed check: about 20 000 cells (C1, 100 × 200 mm, 1 mm cells, full grading),
#: elastic stage only so that the worker finishes it in about half a minute.
LARGE_SPEC = {
    "name": "large-20k",
    "geometry": {"width_mm": 100, "height_mm": 200, "cell_size_mm": 1.0},
    "loading": {"deliver": "modulus", "n_frames": 3},
}


def spec_variant(base: dict, **geometry) -> dict:
    """``base`` with a fresh random seed, so no archived run is reused from a cache."""
    spec = copy.deepcopy(base)
    spec["geometry"] = {**spec["geometry"], "seed": random.randrange(2**32), **geometry}
    return spec


class LiveService:
    def __init__(self, base_url: str, log_dir: Path):
        self.base_url = base_url
        self.log_dir = log_dir
        self.http = httpx.Client(base_url=base_url, timeout=30)

    def submit(self, spec: dict, **fields) -> str:
        response = self.http.post("/api/simulations", json={"spec": spec, **fields})
        assert response.status_code in (200, 202), response.text
        return response.json()["id"]

    def run(self, run_id: str) -> dict:
        return self.http.get(f"/api/simulations/{run_id}").json()

    def wait(self, run_id: str, timeout: float = 120, until=("finished", "failed", "canceled")) -> dict:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            run = self.run(run_id)
            if run["status"] in until:
                return run
            time.sleep(0.3)
        raise AssertionError(f"run {run_id} still {run['status']} after {timeout} s; logs in {self.log_dir}")


@contextlib.contextmanager
def running_service(tmp: Path, redis_url: str, n_workers: int = N_WORKERS,
                    **settings: str) -> Iterator[LiveService]:
    """The real API (uvicorn) and n_workers RQ workers on a fresh SQLite archive of their
    own; `settings` are extra environment variables (backend/core/config.py)."""
    port = free_port()
    env = {**os.environ,
           "DATABASE_URL": f"sqlite:///{tmp / 'archive.db'}",
           "REDIS_URL": redis_url,
           "QUEUE_NAME": f"browser-{uuid.uuid4().hex[:8]}",
           "PROGRESS_INTERVAL_S": "0.2",
           "NUMBA_NUM_THREADS": "1",
           "PYTHONUNBUFFERED": "1", **settings}
    subprocess.run([sys.executable, "-m", "backend.migrate"], check=True, cwd=ROOT, env=env)
    processes = []

    def start(name: str, *args: str):
        log = open(tmp / f"{name}.log", "w")
        processes.append((subprocess.Popen([sys.executable, *args], cwd=ROOT, env=env,
                                           stdout=log, stderr=subprocess.STDOUT), log))

    start("api", "-m", "uvicorn", "backend.main:app", "--timeout-keep-alive", "75", "--host",
          "127.0.0.1", "--port", str(port), "--log-level", "warning")   # as scripts/run.sh
    for i in range(n_workers):
        start(f"worker-{i}", "-m", "worker", "--name", f"browser-test-{os.getpid()}-{tmp.name}-{i}")
    service = LiveService(f"http://127.0.0.1:{port}", tmp)
    service.env = env
    try:
        deadline = time.monotonic() + 120
        while True:
            for process, _ in processes:
                if process.poll() is not None:
                    raise RuntimeError(f"a service process exited ({process.args}); logs in {tmp}")
            try:
                health = service.http.get("/api/health")
                if health.status_code == 200 and health.json().get("workers", 0) >= n_workers:
                    break
            except httpx.HTTPError:
                pass
            if time.monotonic() > deadline:
                raise RuntimeError(f"services not ready after 120 s; logs in {tmp}")
            time.sleep(0.3)
        yield service
    finally:
        service.http.close()
        _stop(processes)


#: How long the service's processes get to stop at the first TERM, seconds.
STOP_WARM_S = 3.0


def _stop(processes: list) -> None:
    """TERM to all; an RQ worker still running after STOP_WARM_S (a warm shutdown waits
    for the job in progress) gets a second TERM, its cold shutdown (the work-horse
    killed), then KILL after 10 s. (A wait of 15 s per process made the end of a browser
    session take 15–30 s.)"""
    for process, _ in processes:
        process.terminate()
    deadline = time.monotonic() + STOP_WARM_S
    for process, log in processes:
        try:
            process.wait(timeout=max(deadline - time.monotonic(), 0.1))
        except subprocess.TimeoutExpired:
            process.terminate()
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        log.close()


@pytest.fixture(scope="session")
def live(tmp_path_factory, redis_url) -> Iterator[LiveService]:
    with running_service(tmp_path_factory.mktemp("browser-service"), redis_url) as service:
        yield service


@pytest.fixture(scope="session")
def large_run(live) -> str:
    """Id of the ~20 000-cell run, submitted early (see ``finished_runs``)."""
    return live.submit(spec_variant(LARGE_SPEC))


@pytest.fixture(scope="session")
def finished_runs(request, live) -> list[str]:
    """Two tiny finished runs (submitted through the API) for the viewer and compare tests.
    Where this session also runs a test of ``large_run`` (the speed test, in the `timing`
    pass of `make test`), the big one is submitted first, so that it runs beside them."""
    if any("large_run" in item.fixturenames for item in request.session.items):
        request.getfixturevalue("large_run")
    ids = [live.submit(spec_variant(TINY_SPEC), name=f"tiny api {i}", tags=["browser-test"])
           for i in range(2)]
    for run_id in ids:
        assert live.wait(run_id)["status"] == "finished"
    return ids


@pytest.fixture(scope="session")
def browser():
    if not os.path.exists(CHROMIUM):
        pytest.fail(f"{CHROMIUM} is missing: run `make test` (it installs Debian's chromium "
                    "through scripts/ensure-chromium.sh) or install it yourself", pytrace=False)
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        yield browser
        browser.close()


@pytest.fixture
def page(browser, live):
    context = browser.new_context(viewport={"width": 1440, "height": 1000}, base_url=live.base_url)
    page = context.new_page()
    page.set_default_timeout(30_000)
    page.set_default_navigation_timeout(60_000)   # the CI box may be busy
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    yield page
    context.close()
    assert not errors, f"JavaScript errors on the page: {errors}"


def screenshot(page, name: str, **options) -> Path:
    SCREENSHOT_DIR.mkdir(parents=True, exist_ok=True)
    path = SCREENSHOT_DIR / f"{name}.png"
    page.screenshot(path=str(path), **options)
    return path


# Canvas helpers (run in the page) ------------------------------------------------------

COUNT_INK_JS = """(selector) => {
  const canvas = document.querySelector(selector);
  const data = canvas.getContext('2d').getImageData(0, 0, canvas.width, canvas.height).data;
  let ink = 0;
  for (let i = 0; i < data.length; i += 4)
    if (data[i] < 250 || data[i + 1] < 250 || data[i + 2] < 250) ink++;
  return {ink, total: data.length / 4};
}"""

SNAPSHOT_JS = """(selector) => {
  const canvas = document.querySelector(selector);
  const data = canvas.getContext('2d').getImageData(0, 0, canvas.width, canvas.height).data;
  window.__snapshots = window.__snapshots || [];
  window.__snapshots.push(data);
  return window.__snapshots.length - 1;
}"""

DIFF_JS = """([a, b]) => {
  const x = window.__snapshots[a], y = window.__snapshots[b];
  let changed = 0;
  for (let i = 0; i < x.length; i += 4)
    if (x[i] !== y[i] || x[i + 1] !== y[i + 1] || x[i + 2] !== y[i + 2]) changed++;
  return changed;
}"""
