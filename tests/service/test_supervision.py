"""worker/supervision.py on its own: a worker that keeps dying is restarted with a
doubling back-off, said on the output, and a stop leaves no process behind. (Killing a
worker under a run, and Ctrl-C under a run: tests/service/test_run_script.py.)"""

from __future__ import annotations

import re
import signal

from ..network import free_port
from .processes import alive, children, start_worker, wait_for


def test_a_worker_that_keeps_dying_is_restarted_with_a_back_off(tmp_path):
    log = tmp_path / "supervisor.log"
    # No Redis on this port: each worker exits at once, as a crashing worker would.
    supervisor = start_worker(database_url=f"sqlite:///{tmp_path / 'archive.db'}",
                              redis_url=f"redis://127.0.0.1:{free_port()}/0",
                              queue_name="nowhere", log_path=log,
                              args=("--workers", "1", "--no-warm-up"))
    try:
        delays = wait_for(lambda: (d := re.findall(r"restarting it in (\d+) s", log.read_text()))
                          and len(d) >= 3 and d, 40, "three restarts")
        assert [int(d) for d in delays[:3]] == [1, 2, 4], log.read_text()[-2000:]
        assert "worker 1 restarted" in log.read_text()
        workers = children(supervisor.pid)
        supervisor.send_signal(signal.SIGTERM)
        assert supervisor.wait(30) == 0
        assert not [pid for pid in workers if alive(pid)]
        assert "all workers stopped" in log.read_text()
    finally:
        if supervisor.poll() is None:
            supervisor.kill()
            supervisor.wait()
