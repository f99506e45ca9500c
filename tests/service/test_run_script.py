"""`make run` (scripts/run.sh), the README's first command: it migrates the archive,
serves the API and UI, starts a worker that runs a submitted specimen to the end, and
Ctrl-C (SIGINT) stops every process it started."""

from __future__ import annotations

import os
import signal
import subprocess
import time
import uuid
from pathlib import Path

import httpx

from ..network import free_port

ROOT = Path(__file__).resolve().parents[2]
TINY = {"geometry": {"width_mm": 16, "height_mm": 32, "cell_size_mm": 2.5},
        "aggregates": {"enabled": False}, "loading": {"deliver": "peak", "n_frames": 3}}


def _children(pid: int) -> list[int]:
    """Every process below `pid` (from /proc)."""
    found, frontier = [], [pid]
    while frontier:
        parent = frontier.pop()
        for status in Path("/proc").glob("[0-9]*/stat"):
            try:
                fields = status.read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == parent:
                child = int(status.parent.name)
                found.append(child)
                frontier.append(child)
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_make_run_serves_runs_a_specimen_and_stops_on_ctrl_c(tmp_path, redis_url):
    port = free_port()
    env = {**os.environ, "PORT": str(port), "WORKERS": "1",
           "DATABASE_URL": f"sqlite:///{tmp_path / 'archive.db'}", "REDIS_URL": redis_url,
           "QUEUE_NAME": f"run-script-{uuid.uuid4().hex[:8]}", "NUMBA_NUM_THREADS": "1"}
    log = open(tmp_path / "run.log", "w")
    script = subprocess.Popen(["bash", "scripts/run.sh"], cwd=ROOT, env=env, stdout=log,
                              stderr=subprocess.STDOUT, start_new_session=True)
    started: list[int] = []
    try:
        with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=10) as http:
            deadline = time.monotonic() + 120
            while True:
                assert script.poll() is None, (tmp_path / "run.log").read_text()
                try:
                    if http.get("/api/health").json().get("workers", 0) >= 1:
                        break
                except httpx.HTTPError:
                    pass
                assert time.monotonic() < deadline, (tmp_path / "run.log").read_text()
                time.sleep(0.3)
            started = _children(script.pid)
            assert len(started) >= 2, started  # uvicorn and the worker (and their children)
            assert http.get("/").status_code == 200  # the UI
            answer = http.post("/api/simulations", json={"spec": TINY, "name": "make run"})
            assert answer.status_code == 202, answer.text
            url = answer.json()["url"]
            deadline = time.monotonic() + 120
            while (run := http.get(url).json())["status"] not in ("finished", "failed"):
                assert time.monotonic() < deadline, run
                time.sleep(0.3)
            assert run["status"] == "finished", run
            assert run["summary"]["peak_stress_mpa"] > 0

        os.kill(script.pid, signal.SIGINT)  # what Ctrl-C sends to the script
        assert script.wait(timeout=30) is not None
        deadline = time.monotonic() + 10
        while any(_alive(pid) for pid in started) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not [pid for pid in started if _alive(pid)], "processes left running"
        assert "stopping" in (tmp_path / "run.log").read_text()
    finally:
        if script.poll() is None:
            os.killpg(script.pid, signal.SIGKILL)
            script.wait()
        log.close()
