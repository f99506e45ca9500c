"""Small helpers the service and browser fixtures share."""

from __future__ import annotations

import socket


def reachable(host: str, port: int) -> bool:
    """True if something accepts TCP connections on host:port (within a second)."""
    try:
        with socket.create_connection((host, port), timeout=1):
            return True
    except OSError:
        return False


def free_port() -> int:
    """A TCP port on 127.0.0.1 that is free right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]
