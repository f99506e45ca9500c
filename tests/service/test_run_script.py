"""`make run` (scripts/run.sh), the README's first command: it migrates the archive,
serves the API and UI, starts a worker that runs a submitted specimen to the end; a
worker killed outright takes its work-horse with it, is restarted (and says so), and its
run is re-queued and runs again; Ctrl-C (SIGINT) stops every process it started, the
work-horse of a running run included, and that run goes back to the queue."""

from __future__ import annotations

import os
import signal
import subprocess
import time
import uuid
from http.client import HTTPConnection
from pathlib import Path

import httpx

from ..network import free_port

ROOT = Path(__file__).resolve().parents[2]
TINY = {"geometry": {"width_mm": 16, "height_mm": 32, "cell_size_mm": 2.5},
        "aggregates": {"enabled": False}, "loading": {"deliver": "peak", "n_frames": 3}}
#: Runs for minutes (the explicit method settling each increment tightly; the rate method
#: would finish it in seconds): still running when its worker is killed, and at Ctrl-C.
LONG = {"geometry": {"width_mm": 60, "height_mm": 120, "cell_size_mm": 2},
        "aggregates": {"enabled": False}, "loading": {"deliver": "full"},
        "solver": {"method": "explicit", "tolerance": 1e-6}}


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


def _command_line(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def _direct_children(pid: int) -> list[int]:
    return [c for c in _children(pid) if _parent(c) == pid]


def _parent(pid: int) -> int | None:
    try:
        return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
    except OSError:
        return None


def _wait_for(condition, timeout: float, what: str, log_path: Path):
    deadline = time.monotonic() + timeout
    while True:
        value = condition()
        if value:
            return value
        assert time.monotonic() < deadline, f"{what}\n{log_path.read_text()[-3000:]}"
        time.sleep(0.2)


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


#: httpx's (and requests') default keep-alive expiry of an idle connection, seconds.
CLIENT_KEEP_ALIVE_S = 5.0


def _an_idle_connection_is_kept_past_a_clients_expiry(port: int) -> None:
    """A client reuses an idle connection for up to its keep-alive expiry; a server that
    closes it at the same moment (uvicorn's default is 5 s too) makes the next request
    fail with "Server disconnected without sending a response". The API keeps it longer:
    a second request on the same socket after the clients' expiry is answered
    (http.client does not reconnect a socket the server closed, it raises)."""
    connection = HTTPConnection("127.0.0.1", port, timeout=10)
    try:
        for pause in (0.0, CLIENT_KEEP_ALIVE_S + 1.0):
            time.sleep(pause)
            connection.request("GET", "/api/health")
            response = connection.getresponse()
            response.read()
            assert response.status == 200
    finally:
        connection.close()


def test_make_run_serves_runs_a_specimen_and_stops_on_ctrl_c(tmp_path, redis_url):
    from redis import Redis

    redis = Redis.from_url(redis_url)
    port = free_port()
    queue_name = f"run-script-{uuid.uuid4().hex[:8]}"
    env = {**os.environ, "PORT": str(port), "WORKERS": "1",
           "DATABASE_URL": f"sqlite:///{tmp_path / 'archive.db'}", "REDIS_URL": redis_url,
           "QUEUE_NAME": queue_name, "NUMBA_NUM_THREADS": "1"}
    log_path = tmp_path / "run.log"
    log = open(tmp_path / "run.log", "w")
    script = subprocess.Popen(["bash", "scripts/run.sh"], cwd=ROOT, env=env, stdout=log,
                              stderr=subprocess.STDOUT, start_new_session=True)
    started: list[int] = []
    try:
        with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=10) as http:
            # The worker registers after warm_up(): seconds from the cache `make test` fills,
            # minutes where it compiles (plain pytest on a clean clone, a busy machine).
            deadline = time.monotonic() + 360
            while True:
                assert script.poll() is None, (tmp_path / "run.log").read_text()
                try:
                    if http.get("/api/health").json().get("workers", 0) >= 1:
                        break
                except httpx.HTTPError:
                    pass
                assert time.monotonic() < deadline, (tmp_path / "run.log").read_text()[-3000:]
                time.sleep(0.3)
            health = subprocess.run([str(ROOT / ".venv/bin/python"), "-m", "worker", "--healthcheck"],
                                    env=env, cwd=ROOT, timeout=30)
            assert health.returncode == 0          # docker-compose.yml's worker check
            started = _children(script.pid)
            assert len(started) >= 2, started  # uvicorn and the worker (and their children)
            assert http.get("/").status_code == 200  # the UI
            _an_idle_connection_is_kept_past_a_clients_expiry(port)
            answer = http.post("/api/simulations", json={"spec": TINY, "name": "make run"})
            assert answer.status_code == 202, answer.text
            url = answer.json()["url"]
            deadline = time.monotonic() + 120
            while (run := http.get(url).json())["status"] not in ("finished", "failed"):
                assert time.monotonic() < deadline, run
                time.sleep(0.3)
            assert run["status"] == "finished", run
            assert run["summary"]["peak_stress_mpa"] > 0

            # A worker killed outright under a run.
            long_url = http.post("/api/simulations", json={"spec": LONG}).json()["url"]
            first = _wait_for(lambda: (r := http.get(long_url).json())["status"] == "running"
                              and r, 60, "the long run did not start", log_path)
            supervisor = next(p for p in _direct_children(script.pid)
                              if "--workers" in _command_line(p))
            worker = _direct_children(supervisor)[0]
            horse = _wait_for(lambda: _direct_children(worker), 10, "no work-horse", log_path)[0]
            os.kill(worker, signal.SIGKILL)
            _wait_for(lambda: not _alive(horse), 3, "the work-horse outlived its worker", log_path)
            _wait_for(lambda: "restarting it in 1 s" in log_path.read_text(), 10,
                      "no restart message", log_path)
            again = _wait_for(lambda: (r := http.get(long_url).json())["status"] == "running"
                              and r["worker_name"] != first["worker_name"] and r, 90,
                              "the run was not re-queued and run again", log_path)
            assert any(c["status"] == "queued" and "died" in (c.get("detail") or "")
                       for c in again["status_history"]), again["status_history"]
            assert http.get("/api/health").json()["workers"] == 1   # the dead one unregistered
            started = _children(script.pid)
            assert any(_parent(p) in started for p in started if _parent(p) != script.pid)

        os.kill(script.pid, signal.SIGINT)  # what Ctrl-C sends to the script
        assert script.wait(timeout=30) is not None
        deadline = time.monotonic() + 10
        while any(_alive(pid) for pid in started) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not [pid for pid in started if _alive(pid)], "processes left running"
        assert "stopping" in log_path.read_text()
        # The run that was running went back to the queue (the archive says so).
        import sqlite3

        with sqlite3.connect(tmp_path / "archive.db") as archive:
            status, history = archive.execute(
                "SELECT status, status_history FROM runs WHERE id = ?",
                (long_url.rsplit("/", 1)[1],)).fetchone()
        assert status == "queued" and "was stopped" in history, (status, history)
        from rq import Queue

        assert long_url.rsplit("/", 1)[1] in Queue(queue_name, connection=redis).job_ids
    finally:
        if script.poll() is None:
            os.killpg(script.pid, signal.SIGKILL)
            script.wait()
        log.close()
        from rq import Queue

        Queue(queue_name, connection=redis).empty()
        redis.close()
