"""Mechanics: the rigid-body-spring network, its spring laws and the explicit solver.

Threading (measured with bench/bench_solver.py on the 2-core machine, see
docs/BENCHMARKS.md): numba's OpenMP layer is the fastest when the cores are free
(80–100 M spring updates/s on 2 threads, 50–60 M/s on one) but its threads spin at every
barrier, so when another process holds a core a 2-thread solve collapses to 4–14 M/s;
on one thread it keeps its speed whatever else runs. The workqueue layer sleeps in the
kernel between parallel loops: robust under load, but on an idle virtual machine each
wake-up costs tens of microseconds (8 M/s on small meshes). So: OpenMP first (workqueue
if libgomp is missing, or the layer the user chose with NUMBA_THREADING_LAYER), and the
solver runs small networks on one thread (solver.PARALLEL_MIN_EDGES). Results do not
depend on the layer or the thread count (fixed-order gathers; tested).
"""

import numba

if numba.config.THREADING_LAYER == "default":
    numba.config.THREADING_LAYER_PRIORITY = ["omp", "workqueue", "tbb"]
