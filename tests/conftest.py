"""Fixtures every test folder shares: the real Redis of this machine.

`make test` starts Redis and PostgreSQL and installs Chromium first
(scripts/ensure-services.sh, scripts/ensure-chromium.sh); a test that still finds one
missing fails and says what to run, it never skips.
"""

from __future__ import annotations

import os

import pytest

from .network import reachable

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
