"""numba's threading layer (mechanics/threading_layers.py): an import of the package leaves
numba's configuration alone; the entry points that run the solver choose TBB (fork-safe
order in the worker), and a layer the user set in the environment wins."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from importlib.metadata import PackageNotFoundError, version

import pytest

# NUMBA_THREADING_LAYER_PRIORITY set to an order mesocrete never uses, so that "unchanged"
# is told apart from "set to mesocrete's order" (numba's own default equals LAYERS).
USER_ORDER = "workqueue omp tbb"

_IMPORTS = """
import json, numba
before = list(numba.config.THREADING_LAYER_PRIORITY)
import mesocrete, mesocrete.mechanics, mesocrete.simulation, mesocrete.cli, mesocrete.studies
try:
    launched = numba.threading_layer()
except ValueError:  # "Threading layer is not initialized"
    launched = None
print(json.dumps({"before": before, "after": list(numba.config.THREADING_LAYER_PRIORITY),
                  "launched": launched}))
"""

_RUN = """
import json, sys, numba
from mesocrete.mechanics import threading_layers
if sys.argv[1] == "worker":
    threading_layers.configure(fork_safe=True)
from mesocrete.simulation import warm_up
warm_up()
print(json.dumps({"priority": list(numba.config.THREADING_LAYER_PRIORITY),
                  "layer": numba.threading_layer()}))
"""


def _python(script: str, *arguments: str, **environment: str) -> dict:
    env = {key: value for key, value in os.environ.items()
           if key not in ("NUMBA_THREADING_LAYER", "NUMBA_THREADING_LAYER_PRIORITY")}
    # every kernel on the parallel path, so that a layer really starts
    env.update({"MESOCRETE_PARALLEL_MIN_EDGES": "0", **environment})
    done = subprocess.run([sys.executable, "-c", script, *arguments], env=env,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def _tbb_installed() -> bool:
    try:
        return bool(version("tbb"))
    except PackageNotFoundError:  # no wheel for this platform (pyproject's marker)
        return False


def test_importing_mesocrete_leaves_numbas_configuration_alone():
    seen = _python(_IMPORTS, NUMBA_THREADING_LAYER_PRIORITY=USER_ORDER)
    assert seen["before"] == USER_ORDER.split()
    assert seen["after"] == seen["before"]
    assert seen["launched"] is None


def test_importing_mesocrete_leaves_numbas_default_order():
    seen = _python(_IMPORTS)
    assert seen["after"] == seen["before"] and seen["launched"] is None


@pytest.mark.parametrize(("entry", "order"), [("simulate", ["tbb", "omp", "workqueue"]),
                                              ("worker", ["tbb", "workqueue", "omp"])])
def test_a_run_configures_the_layers_and_runs_on_tbb(entry, order):
    # simulate's own configure() after the worker's fork-safe one keeps the fork-safe order
    ran = _python(_RUN, entry)
    assert ran["priority"] == order
    assert ran["layer"] == ("tbb" if _tbb_installed() else order[1])


def test_a_layer_order_set_in_the_environment_wins():
    ran = _python(_RUN, "simulate", NUMBA_THREADING_LAYER_PRIORITY=USER_ORDER)
    assert ran["priority"] == USER_ORDER.split() and ran["layer"] == "workqueue"
