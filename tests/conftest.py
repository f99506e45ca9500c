"""Fixtures every test folder shares: the real Redis of this machine.

`make test` starts Redis and PostgreSQL and installs Chromium first
(scripts/ensure-services.sh, scripts/ensure-chromium.sh); a test that still finds one
missing fails and says what to run, it never skips.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from mesocrete.mechanics import threading_layers

from .network import reachable

# Tests also call the kernels directly (relax, spring_forces), not only through simulate():
# the layers an entry point chooses, before any parallel kernel runs in this process.
threading_layers.configure()

#: The one Redis database the tests use (flushed before and after the session); every
#: test and subprocess that needs Redis takes this URL.
REDIS_URL = os.environ.get("TEST_REDIS_URL", "redis://127.0.0.1:6379/13")


def require_service(host: str, port: int, what: str) -> None:
    """Fail (never skip) when a service the test needs does not answer."""
    if not reachable(host, port):
        pytest.fail(f"{what} is not reachable on {host}:{port}: run `make test` (it starts "
                    "it through scripts/ensure-services.sh) or start it yourself",
                    pytrace=False)


@pytest.fixture(scope="session")
def redis_url() -> str:
    from redis import Redis

    require_service("127.0.0.1", 6379, "Redis")
    connection = Redis.from_url(REDIS_URL)
    connection.flushdb()
    yield REDIS_URL
    connection.flushdb()
    connection.close()


#: Test folders (and top-level modules) that share this machine's Redis database, the
#: PostgreSQL database `test`, the frontend build or the browser: they run one after the
#: other in one process.
SHARED_SERVICE_TESTS = ("service", "browser", "test_core_without_service.py")


def pytest_collection_modifyitems(config, items):
    """With pytest-xdist (`make test` runs `-n 2 --dist loadgroup`): the service and
    browser tests form one group, run in order in one process; every other module is a
    group of its own, so its module fixtures (the paper table's full runs, the seed
    studies) are computed once. Without xdist the marks do nothing."""
    root = Path(__file__).parent
    for item in items:
        relative = Path(str(item.fspath)).relative_to(root)
        group = ("services" if relative.parts[0] in SHARED_SERVICE_TESTS
                 else relative.as_posix())
        item.add_marker(pytest.mark.xdist_group(group))
