"""Mechanics: the rigid-body-spring network, its spring laws and the explicit solver.

Threading (bench/bench_solver.py on the 2-core machine, see docs/BENCHMARKS.md,
"Threading"): numba's TBB layer is first. On one thread it is as fast as OpenMP (48–60 M
spring updates/s), on two free cores about as fast (80–95 M/s on 3 000–12 000 cells);
when another process holds a core its work-stealing threads keep 45–58 M/s where
OpenMP's spinning barriers collapse to 2–29 M/s; and it is fork-safe, so RQ's forked
work-horses run at the same speed as the command line (GNU OpenMP is not fork-safe:
numba terminates a forked child). OpenMP comes next, then workqueue (its threads sleep
between parallel loops: each wake-up costs tens of microseconds, 2.5–8× slower on these
small kernels). Small networks run on one thread whatever the layer
(explicit.PARALLEL_MIN_EDGES). Results do not depend on the layer or the thread count
(fixed-order gathers; tested). NUMBA_THREADING_LAYER, if set, wins.

The TBB runtime comes from the `tbb` wheel, which puts libtbb.so.12 in the environment's
lib/ directory, off the loader's path: it is loaded here by full path so that numba's
TBB layer finds it.

The kernels are imported here, inside `jitcache.kernel_cache()`: numba caches them under a
digest of kernels.py and laws.py, so an edit of the spring laws recompiles them.
"""

import ctypes
import sys
from pathlib import Path

import numba

#: Layers in order of preference (numba wants all three). FORK_SAFE_LAYERS, for
#: processes that fork workers: workqueue is always there, so OpenMP is never reached.
LAYERS = ["tbb", "omp", "workqueue"]
FORK_SAFE_LAYERS = ["tbb", "workqueue", "omp"]


def _load_tbb_runtime() -> None:
    for prefix in dict.fromkeys((sys.prefix, sys.base_prefix)):
        library = Path(prefix) / "lib" / "libtbb.so.12"
        if library.exists():
            try:
                ctypes.CDLL(str(library), mode=ctypes.RTLD_GLOBAL)
            except OSError:
                continue
            return


def use_fork_safe_threading() -> None:
    """Leave OpenMP out of the layers: for a process that forks children which run the
    solver (call before the first parallel kernel runs)."""
    if numba.config.THREADING_LAYER == "default":
        numba.config.THREADING_LAYER_PRIORITY = list(FORK_SAFE_LAYERS)


_load_tbb_runtime()
if numba.config.THREADING_LAYER == "default":
    numba.config.THREADING_LAYER_PRIORITY = list(LAYERS)

from .jitcache import kernel_cache  # noqa: E402

with kernel_cache():
    from . import implicit_kernels, kernels  # noqa: E402,F401
