"""Real processes for the fault tests: worker subprocesses, a redis-server of our own on a
free port, a TCP proxy in front of PostgreSQL that can be cut and restored, /proc
helpers. Everything listens on 127.0.0.1 only; every wait is bounded."""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

from ..network import free_port, reachable

ROOT = Path(__file__).resolve().parents[2]


def wait_for(condition, timeout: float, what: str, interval: float = 0.1):
    """The first truthy value of `condition()`, polled for at most `timeout` seconds."""
    deadline = time.monotonic() + timeout
    while True:
        value = condition()
        if value:
            return value
        assert time.monotonic() < deadline, f"timed out after {timeout} s: {what}"
        time.sleep(interval)


def children(pid: int) -> list[int]:
    """The direct children of `pid` (from /proc)."""
    found = []
    for status in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = status.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.append(int(status.parent.name))
    return found


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def start_worker(*, database_url: str, redis_url: str, queue_name: str, log_path: Path,
                 args: tuple[str, ...] = (), **env: str) -> subprocess.Popen:
    """`python -m worker` as `make run` starts it, on the given archive and queue."""
    environment = {**os.environ, "DATABASE_URL": database_url, "REDIS_URL": redis_url,
                   "QUEUE_NAME": queue_name, "NUMBA_NUM_THREADS": "1",
                   "PROGRESS_INTERVAL_S": "0.1", "PYTHONUNBUFFERED": "1", **env}
    log = open(log_path, "a")
    try:
        return subprocess.Popen([sys.executable, "-m", "worker", *args], cwd=ROOT,
                                env=environment, stdout=log, stderr=subprocess.STDOUT)
    finally:
        log.close()


def stop(process: subprocess.Popen, timeout: float = 15) -> None:
    if process.poll() is None:
        process.terminate()
        try:
            process.wait(timeout)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


class RedisServer:
    """A redis-server of this test on a free loopback port, its data in `directory`."""

    def __init__(self, directory: Path, *, appendonly: bool):
        self.directory, self.appendonly = directory, appendonly
        self.port = free_port()
        self.process: subprocess.Popen | None = None

    @property
    def url(self) -> str:
        return f"redis://127.0.0.1:{self.port}/0"

    def start(self) -> None:
        binary = shutil.which("redis-server")
        assert binary, "redis-server is not installed (apt-get install redis-server)"
        self.directory.mkdir(parents=True, exist_ok=True)
        self.process = subprocess.Popen(
            [binary, "--bind", "127.0.0.1", "--port", str(self.port), "--dir",
             str(self.directory), "--appendonly", "yes" if self.appendonly else "no",
             "--save", "", "--maxmemory-policy", "noeviction", "--daemonize", "no",
             "--logfile", str(self.directory / "redis.log")])
        wait_for(lambda: reachable("127.0.0.1", self.port), 10, "redis-server to listen")

    def stop(self) -> None:
        """A clean stop (SIGTERM: Redis flushes its append-only file and exits)."""
        if self.process is not None:
            self.process.terminate()
            self.process.wait(15)
            self.process = None

    def restart(self) -> None:
        self.stop()
        self.start()


class TcpProxy:
    """A loopback TCP proxy to `target_port` that can be cut (listener closed, every
    connection dropped: clients get refused or reset) and restored on the same port, or
    started silent: it accepts connections and never answers (a server whose process
    hangs while its kernel still completes the handshake), or frozen: the open
    connections stay open and nothing more passes either way until thaw(), and new ones
    are held unanswered (a server process stopped in the middle of its sessions)."""

    def __init__(self, target_port: int):
        self.target_port = target_port
        self.port = free_port()
        self._listener: socket.socket | None = None
        self._sockets: set[socket.socket] = set()
        self._lock = threading.Lock()
        self._flowing = threading.Event()
        self._flowing.set()

    def start(self, *, silent: bool = False) -> None:
        if self._listener is not None:
            self.cut()
        listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        listener.bind(("127.0.0.1", self.port))
        listener.listen(64)
        self._listener = listener
        threading.Thread(target=self._accept, args=(listener, silent),
                         daemon=True).start()

    def freeze(self) -> None:
        self._flowing.clear()

    def thaw(self) -> None:
        self._flowing.set()

    def cut(self) -> None:
        self._flowing.set()          # a frozen pump then fails on its closed socket
        listener, self._listener = self._listener, None
        if listener is not None:
            try:      # wakes the accepting thread (close alone leaves the port listening)
                listener.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            listener.close()
        with self._lock:
            for sock in list(self._sockets):
                try:
                    sock.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass
                sock.close()
            self._sockets.clear()

    def _accept(self, listener: socket.socket, silent: bool) -> None:
        while True:
            try:
                client, _ = listener.accept()
            except OSError:
                return                                   # cut
            if silent or not self._flowing.is_set():
                with self._lock:                         # held open, never answered
                    if self._listener is not listener:
                        client.close()
                        return
                    self._sockets.add(client)
                continue
            try:
                server = socket.create_connection(("127.0.0.1", self.target_port), timeout=5)
            except OSError:
                client.close()
                continue
            server.settimeout(None)
            with self._lock:
                if self._listener is not listener:
                    # cut while this connection was being made: it must not outlive the cut
                    client.close()
                    server.close()
                    return
                self._sockets.update((client, server))
            for source, target in ((client, server), (server, client)):
                threading.Thread(target=self._pump, args=(source, target), daemon=True).start()

    def _pump(self, source: socket.socket, target: socket.socket) -> None:
        try:
            while data := source.recv(65536):
                self._flowing.wait()     # frozen: held here (the kernel still acknowledges)
                target.sendall(data)
        except OSError:
            pass
        finally:
            # shutdown before close: the other direction's pump may be blocked in recv on
            # one of these sockets, and a bare close() from here neither wakes it nor sends
            # the peer a FIN (the blocked call keeps the connection open). A client of the
            # proxy then waited for ever on a cut connection, at random (a work-horse in
            # its progress commit after cut(): test_faults, 1 run in ~10 under load).
            for sock in (source, target):
                try:
                    sock.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass
                try:
                    sock.close()
                except OSError:
                    pass
