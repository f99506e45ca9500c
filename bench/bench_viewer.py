"""The viewer in headless Chromium against a real backend (uvicorn, SQLite in a temp dir)
and one worker on Redis database 12 of 127.0.0.1:6379 (flushed before and after):

- first load of a finished C1 run (preset C1, 100 × 200 mm, ~5 000 cells, to the peak):
  milliseconds from navigation to the first drawn frame (the viewer's own
  `#mesh-canvas[data-first-draw-at]`, `performance.now()`), and the bytes it downloaded
  by then (bodies as sent, gzip included, with and without plotly.js, which a browser
  keeps in its cache after the first visit); and the runs page until every row shows its
  size. Each in a fresh browser context (empty cache), REPEATS times, median;
- the same pages served by the code of BEFORE_REV (a temporary git worktree of this
  repository, its backend started on the same archive, so both draw the same run),
  alternating with the current code; the ratios are now / before from this one run;
- draw times: stepping through every frame (the mesh canvas' `data-draw-ms` hook), on the
  C1 run and (unless quick) a ~20 000-cell C1 at 1 mm cells, elastic stage.

Needs Redis and /usr/bin/chromium; otherwise every row says 'not measured' and why.

    .venv/bin/python -m bench.bench_viewer [--quick] [--before REV]
"""

from __future__ import annotations

import argparse
import contextlib
import os
import shutil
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
#: The last commit before issue 17's data paths (JSON frames, plotly on every page).
BEFORE_REV = "faa16e3"
REPEATS = 3
C1 = "C1 (100 × 200 mm, 2 mm cells), peak"
LARGE = "C1 at 1 mm cells (~20 000 cells), modulus"
SPECS = {
    C1: {"name": "bench viewer C1", "geometry": {"width_mm": 100, "height_mm": 200},
         "loading": {"deliver": "peak", "n_frames": 12}},
    LARGE: {"name": "bench viewer large",
            "geometry": {"width_mm": 100, "height_mm": 200, "cell_size_mm": 1.0},
            "loading": {"deliver": "modulus", "n_frames": 3}},
}
VIEWPORT = {"width": 1440, "height": 1000}
#: Ready when every row of the runs table shows its size.
RUNS_READY_JS = """() => {
  const cells = [...document.querySelectorAll('#runs-table tbody td.size')];
  return cells.length > 0 && cells.every((td) => td.textContent !== '…');
}"""


def _not_measured(reason: str) -> list[Row]:
    return [Row("viewer", "first draw and bytes, " + C1, None, "ms", None, reason)]


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Services:
    """Backends (one per source tree) and one worker, all on one archive and queue."""

    def __init__(self, folder: Path):
        self.folder = folder
        self.env = {**os.environ, "DATABASE_URL": f"sqlite:///{folder / 'archive.db'}",
                    "REDIS_URL": REDIS_URL, "QUEUE_NAME": f"bench-viewer-{uuid.uuid4().hex[:8]}",
                    "MAX_ACTIVE_RUNS_PER_CLIENT": "0", "WRITE_TOKENS": "",
                    "PYTHONUNBUFFERED": "1"}
        self.processes: list[tuple[subprocess.Popen, object]] = []

    def start(self, name: str, root: Path, *args: str) -> None:
        log = open(self.folder / f"{name}.log", "w")
        # cwd first on sys.path: `backend` and `mesocrete` come from `root`.
        self.processes.append((subprocess.Popen([sys.executable, *args], cwd=root, env=self.env,
                                                stdout=log, stderr=subprocess.STDOUT), log))

    def backend(self, name: str, root: Path) -> str:
        port = _free_port()
        self.start(name, root, "-m", "uvicorn", "backend.main:app", "--host", "127.0.0.1",
                   "--port", str(port), "--log-level", "warning")
        return f"http://127.0.0.1:{port}"

    def stop(self) -> None:
        for process, _ in self.processes:
            process.terminate()
        for process, log in self.processes:
            try:
                process.wait(timeout=15)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
            log.close()


def _wait_healthy(http, base: str, workers: int, folder: Path) -> None:
    import httpx

    deadline = time.monotonic() + 120
    while True:
        try:
            if http.get(f"{base}/api/health").json().get("workers", 0) >= workers:
                return
        except httpx.HTTPError:
            pass
        if time.monotonic() > deadline:
            raise RuntimeError(f"{base} did not start (logs in {folder})")
        time.sleep(0.3)


def _first_load(browser, url: str, ready) -> dict:
    """Time (ms from navigation) until the page is ready (`ready(page)` returns it) in a
    fresh context, and the bytes of the responses that had ended by then, with and
    without /vendor/ (plotly.js)."""
    context = browser.new_context(viewport=VIEWPORT)
    page = context.new_page()
    page.set_default_timeout(120_000)
    finished = []
    page.on("requestfinished", finished.append)
    page.goto(url)
    ready_ms = ready(page)
    origin = page.evaluate("performance.timeOrigin")
    total = without_vendor = requests = 0
    for request in finished:
        timing = request.timing
        if timing["startTime"] + timing["responseEnd"] > origin + ready_ms + 1:
            continue                                 # ended after the page was ready
        size = request.sizes()["responseBodySize"]
        total += size
        requests += 1
        if "/vendor/" not in request.url:
            without_vendor += size
    context.close()
    return {"ms": ready_ms, "bytes": total, "bytes_without_plotly": without_vendor,
            "requests": requests}


def _viewer_ready(page) -> float:
    """The viewer's own mark: performance.now() when its first frame was drawn."""
    return float(page.wait_for_selector("#mesh-canvas[data-first-draw-at]")
                 .get_attribute("data-first-draw-at"))


def _runs_ready(page) -> float:
    page.wait_for_function(RUNS_READY_JS, polling=10)
    return page.evaluate("performance.now()")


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


@contextlib.contextmanager
def _worktree(rev: str):
    """A detached worktree of `rev` in a temp folder (None if git cannot make one)."""
    folder = Path(tempfile.mkdtemp(prefix="mesocrete-bench-before-"))
    made = subprocess.run(["git", "worktree", "add", "--detach", str(folder / "tree"), rev],
                          cwd=ROOT, capture_output=True, text=True)
    try:
        yield (folder / "tree") if made.returncode == 0 else None
    finally:
        if made.returncode == 0:
            subprocess.run(["git", "worktree", "remove", "--force", str(folder / "tree")],
                           cwd=ROOT, capture_output=True)
        shutil.rmtree(folder, ignore_errors=True)


def _median(loads: list[dict], key: str) -> float:
    return statistics.median(load[key] for load in loads)


def _load_rows(page_name: str, now: list[dict], before: list[dict] | None, rev: str) -> list[Row]:
    out = []
    for key, unit, scale, what in (("ms", "ms", 1, "time to ready"),
                                   ("bytes", "kB", 1e-3, "downloaded"),
                                   ("bytes_without_plotly", "kB", 1e-3, "downloaded, plotly.js cached")):
        value = _median(now, key) * scale
        ratio = value / (_median(before, key) * scale) if before else None
        requests = _median(now, "requests")
        out.append(Row("viewer", f"{page_name}: {what}", value, unit, ratio,
                       f"median of {len(now)} fresh loads, {requests:.0f} responses; ratio: now / "
                       f"{rev} in the same run" if before else f"median of {len(now)} fresh loads"))
        if before:
            out.append(Row("viewer", f"{page_name}: {what}, before ({rev})",
                           _median(before, key) * scale, unit, None,
                           f"median of {len(before)} fresh loads, "
                           f"{_median(before, 'requests'):.0f} responses"))
    return out


def _frame_payload_rows(http, base: str, run_id: str) -> list[Row]:
    """Bytes on the wire of one frame (the peak's) in the JSON form the viewer read before
    and as the float32 arrays it reads now."""
    frames = http.get(f"{base}/api/simulations/{run_id}/frames").json()["data"]
    index = next((f["index"] for f in frames if f["is_peak"]), frames[-1]["index"])
    url = f"{base}/api/simulations/{run_id}/frames/{index}"
    sizes = {}
    for name, path in (("JSON (crack width and displacement)", ""),
                       ("crack_width, float32", "/crack_width"),
                       ("displacement, float32", "/displacement")):
        response = http.get(url + path, headers={"Accept-Encoding": "gzip"})
        response.raise_for_status()
        sizes[name] = (response.num_bytes_downloaded, len(response.content))
    json_size = sizes["JSON (crack width and displacement)"][0]
    return [Row("viewer", f"one frame of {C1}: {name}", wire / 1e3, "kB", wire / json_size,
                f"frame {index}, {raw / 1e3:.1f} kB before gzip; ratio vs the JSON frame")
            for name, (wire, raw) in sizes.items()]


def rows(quick: bool = False, before_rev: str | None = BEFORE_REV) -> list[Row]:
    if not os.path.exists(CHROMIUM):
        return _not_measured(f"{CHROMIUM} missing (scripts/ensure-chromium.sh)")
    try:
        import httpx
        from playwright.sync_api import sync_playwright
        from redis import Redis
        redis = Redis.from_url(REDIS_URL)
        redis.ping()
    except Exception as error:  # noqa: BLE001 — any reason not to measure is reported as such
        return _not_measured(f"needs Redis at {REDIS_URL} and playwright: {error}")
    specs = {C1: SPECS[C1]} if quick else SPECS
    repeats = 2 if quick else REPEATS
    redis.flushdb()
    folder = Path(tempfile.mkdtemp(prefix="mesocrete-bench-viewer-"))
    services = Services(folder)
    subprocess.run([sys.executable, "-m", "backend.migrate"], check=True, cwd=ROOT,
                   env=services.env, capture_output=True)
    out: list[Row] = []
    try:
        before_tree = _worktree(before_rev) if before_rev else contextlib.nullcontext()
        with httpx.Client(timeout=30) as http, before_tree as old_root:
            base = services.backend("api", ROOT)
            services.start("worker", ROOT, "-m", "worker", "--name", f"bench-viewer-{os.getpid()}")
            _wait_healthy(http, base, 1, folder)
            old_base = services.backend("api-before", old_root) if old_root else None
            if old_base:
                _wait_healthy(http, old_base, 1, folder)
            ids = {}
            for label, spec in specs.items():
                response = http.post(f"{base}/api/simulations", json={"spec": spec})
                response.raise_for_status()
                ids[label] = response.json()["id"]
            for label, run_id in ids.items():
                deadline = time.monotonic() + 900
                while http.get(f"{base}/api/simulations/{run_id}").json()["status"] not in (
                        "finished", "failed", "canceled"):
                    if time.monotonic() > deadline:
                        raise RuntimeError(f"run {run_id} did not finish in 900 s")
                    time.sleep(1)
            out += _frame_payload_rows(http, base, ids[C1])
            with sync_playwright() as playwright:
                browser = playwright.chromium.launch(
                    executable_path=CHROMIUM, headless=True,
                    args=["--headless", "--no-sandbox", "--disable-gpu"])
                pages = {"viewer, first draw of " + C1: (f"/#/run/{ids[C1]}", _viewer_ready),
                         "runs page": ("/#/runs", _runs_ready)}
                for name, (path, ready) in pages.items():
                    now, before = [], []
                    for _ in range(repeats):     # alternating, so a load change hits both
                        if old_base:
                            before.append(_first_load(browser, old_base + path, ready))
                        now.append(_first_load(browser, base + path, ready))
                    out += _load_rows(name, now, before or None, before_rev)
                if not old_base:
                    out.append(Row("viewer", f"before ({before_rev})", None, "", None,
                                   f"git could not check out {before_rev}"))
                page = browser.new_context(viewport=VIEWPORT).new_page()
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
        services.stop()
        redis.flushdb()
    if quick:
        out.append(Row("viewer", f"draw {LARGE}", None, "ms", None, "skipped by --quick"))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--before", default=BEFORE_REV,
                        help=f"the commit to compare with (default {BEFORE_REV}; '' for none)")
    arguments = parser.parse_args(argv)
    print(text(rows(arguments.quick, arguments.before or None)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
