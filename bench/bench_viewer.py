"""Viewer draw times, read from the viewer's own measurement hook: the mesh canvas
stores the duration of its last draw in `#mesh-canvas[data-draw-ms]`
(frontend/js/mesh_canvas.js). Starts a real backend (uvicorn, SQLite in a temp dir) and
one worker on Redis database 12 of 127.0.0.1:6379 (flushed before and after), runs a C2
specimen to the peak (and, unless quick, the ~20 000-cell C1 at 1 mm cells, elastic
stage) and steps headless Chromium through every frame; median and max of the draws.

Needs Redis and /usr/bin/chromium; otherwise every row says 'not measured' and why.

    .venv/bin/python -m bench.bench_viewer [--quick]
"""

from __future__ import annotations

import argparse
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

from bench.table import Row, text

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = "/usr/bin/chromium"
REDIS_URL = os.environ.get("BENCH_REDIS_URL", "redis://127.0.0.1:6379/12")
SPECS = {
    "C2 (50 × 100 mm, 2 mm cells), peak": {
        "name": "bench viewer C2", "geometry": {"width_mm": 50, "height_mm": 100, "cell_size_mm": 2.0},
        "loading": {"deliver": "peak", "n_frames": 12}},
    "C1 at 1 mm cells (~20 000 cells), modulus": {
        "name": "bench viewer large", "geometry": {"width_mm": 100, "height_mm": 200, "cell_size_mm": 1.0},
        "loading": {"deliver": "modulus", "n_frames": 3}},
}


def _not_measured(reason: str) -> list[Row]:
    return [Row("viewer", f"draw {label}", None, "ms", None, reason) for label in SPECS]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _draw_times(page, base: str, run_id: str) -> list[float]:
    page.goto(f"{base}/#/run/{run_id}")
    page.wait_for_selector("#mesh-canvas[data-frame]", timeout=120_000)
    n = int(page.locator("#frame-slider").get_attribute("max")) + 1
    times = [float(page.locator("#mesh-canvas").get_attribute("data-draw-ms"))]
    slider = page.locator("#frame-slider")
    slider.focus()
    page.keyboard.press("Home")
    for k in range(n):
        if k:
            page.keyboard.press("ArrowRight")
        page.wait_for_function(
            "(k) => document.querySelector('#mesh-canvas').dataset.frame === String(k)", arg=k)
        times.append(float(page.locator("#mesh-canvas").get_attribute("data-draw-ms")))
    return times


def rows(quick: bool = False) -> list[Row]:
    if not os.path.exists(CHROMIUM):
        return _not_measured(f"{CHROMIUM} missing (scripts/ensure-chromium.sh)")
    try:
        import httpx
        from playwright.sync_api import sync_playwright
        from redis import Redis
        redis = Redis.from_url(REDIS_URL)
        redis.ping()
    except Exception as error:  # noqa: BLE001 — any reason to skip is reported as such
        return _not_measured(f"needs Redis at {REDIS_URL} and playwright: {error}")
    specs = dict(list(SPECS.items())[:1]) if quick else SPECS
    redis.flushdb()
    folder = Path(tempfile.mkdtemp(prefix="mesocrete-bench-viewer-"))
    port = _free_port()
    env = {**os.environ, "DATABASE_URL": f"sqlite:///{folder / 'archive.db'}",
           "REDIS_URL": REDIS_URL, "QUEUE_NAME": f"bench-viewer-{uuid.uuid4().hex[:8]}",
           "MAX_ACTIVE_RUNS_PER_CLIENT": "0", "WRITE_TOKENS": "", "PYTHONUNBUFFERED": "1"}
    subprocess.run([sys.executable, "-m", "backend.migrate"], check=True, cwd=ROOT, env=env,
                   capture_output=True)
    processes = []
    for args in (["-m", "uvicorn", "backend.main:app", "--host", "127.0.0.1", "--port",
                  str(port), "--log-level", "warning"],
                 ["-m", "worker", "--name", f"bench-viewer-{os.getpid()}"]):
        log = open(folder / f"{args[1]}.log", "w")
        processes.append((subprocess.Popen([sys.executable, *args], cwd=ROOT, env=env,
                                           stdout=log, stderr=subprocess.STDOUT), log))
    base = f"http://127.0.0.1:{port}"
    out = []
    try:
        with httpx.Client(base_url=base, timeout=30) as http:
            deadline = time.monotonic() + 120
            while True:
                try:
                    if http.get("/api/health").json().get("workers", 0) >= 1:
                        break
                except httpx.HTTPError:
                    pass
                if time.monotonic() > deadline:
                    return _not_measured(f"backend or worker did not start (logs in {folder})")
                time.sleep(0.3)
            ids = {}
            for label, spec in specs.items():
                response = http.post("/api/simulations", json={"spec": spec})
                response.raise_for_status()
                ids[label] = response.json()["id"]
            for label, run_id in ids.items():
                deadline = time.monotonic() + 600
                while http.get(f"/api/simulations/{run_id}").json()["status"] not in (
                        "finished", "failed", "canceled"):
                    if time.monotonic() > deadline:
                        raise RuntimeError(f"run {run_id} did not finish in 600 s")
                    time.sleep(1)
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(
                executable_path=CHROMIUM, headless=True,
                args=["--headless", "--no-sandbox", "--disable-gpu"])
            page = browser.new_context(viewport={"width": 1440, "height": 1000}).new_page()
            page.set_default_timeout(60_000)
            for label, run_id in ids.items():
                times = _draw_times(page, base, run_id)
                cracks = page.locator("#mesh-canvas").get_attribute("data-cracks")
                out.append(Row("viewer", f"draw {label}", statistics.median(times), "ms", None,
                               f"median of {len(times)} draws (first + every frame), max "
                               f"{max(times):.1f} ms, {cracks} cracks in the last frame; "
                               "headless Chromium, software rendering"))
            browser.close()
    finally:
        for process, _ in processes:
            process.terminate()
        for process, log in processes:
            try:
                process.wait(timeout=15)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
            log.close()
        redis.flushdb()
    if quick:
        out.append(Row("viewer", "draw C1 at 1 mm cells (~20 000 cells)", None, "ms", None,
                       "skipped by --quick"))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    arguments = parser.parse_args(argv)
    print(text(rows(arguments.quick)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
