"""Solver throughput: spring updates per second of the relaxation kernel on meshes of
about 3 000, 12 000 and 48 000 cells (100 × 200 mm), on 1 and 2 threads; also 300 cells
(the size of C3 at 2 mm), where the per-step cost of starting parallel loops shows.

Two timings per mesh, each the median of repeated calls of mechanics.solver.relax on a
built network with the top plate moving in the elastic range (tolerance 0, so it never
stops early):
  kernel  check_every = the step count: the two kernels per step and nothing else;
  step    check_every = the spec's default (20): the whole step, with the convergence,
          NaN and energy checks the solver makes.
Each thread count runs in its own subprocess (NUMBA_NUM_THREADS is read at start-up);
the ratio column is against 1 thread on the same mesh, measured in the same run.

    .venv/bin/python -m bench.bench_solver [--quick] [--repeats N]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

from bench.table import Row, text

SIZES = (300, 3_000, 12_000, 48_000)
QUICK_SIZES = (300, 3_000, 12_000)
#: Spring updates per timed call (steps = this / n_springs): about a second at 20 M/s.
UPDATES_PER_CALL = 2.0e7

_MEASURE = r"""
import json, statistics, sys, time
import numba
from mesocrete import preset
from mesocrete.geometry import build_mesh
from mesocrete.mechanics.network import build_network
from mesocrete.mechanics.explicit import relax
from mesocrete.mechanics.state import SolverState
from mesocrete.mechanics.stiffness import stable_time_step

sizes, repeats, updates = json.loads(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
out = {"threads": numba.get_num_threads(), "sizes": []}
for n_cells in sizes:
    spec = preset("C1", n_cells=n_cells) if n_cells >= 1000 else preset("C3", n_cells=n_cells)
    mesh = build_mesh(spec)
    network = build_network(mesh, spec)
    timestep = stable_time_step(network, spec)
    steps = max(20, int(updates / network.n_springs))
    # elastic range: the whole timing moves the plate by a tenth of the cracking strain
    plate_step = 0.1 * 3.48 / 21876.0 * mesh.height / (steps * (2 * repeats + 2))
    state = SolverState.zeros(network)
    row = {"n_cells": mesh.n_cells, "n_springs": network.n_springs, "steps": steps}
    for label, check_every in (("kernel", steps), ("step", spec.solver.check_every)):
        def call():
            return relax(network, state, timestep, max_steps=steps, ramp_steps=steps,
                         plate_step=plate_step, tolerance=0.0, check_every=check_every,
                         damping=spec.solver.damping)
        call()  # warm (compiled or loaded from the cache)
        times = []
        for _ in range(repeats):
            t = time.perf_counter()
            done, status, _ = call()
            times.append(time.perf_counter() - t)
            assert done == steps and status in (0, 1), (done, status)
        row[label] = {"median_s": statistics.median(times), "min_s": min(times),
                      "updates_per_s": steps * network.n_springs / statistics.median(times)}
    out["sizes"].append(row)
print(json.dumps(out))
"""


def measure(threads: int, sizes, repeats: int) -> dict:
    # MESOCRETE_PARALLEL_MIN_EDGES=0: the given thread count on every mesh (a run itself
    # uses one thread below explicit.PARALLEL_MIN_EDGES edges; the full-run rows show that).
    environment = {**os.environ, "NUMBA_NUM_THREADS": str(threads),
                   "MESOCRETE_PARALLEL_MIN_EDGES": "0"}
    output = subprocess.run(
        [sys.executable, "-c", _MEASURE, json.dumps(list(sizes)), str(repeats),
         str(UPDATES_PER_CALL)], env=environment, capture_output=True, text=True, check=True)
    return json.loads(output.stdout.strip().splitlines()[-1])


def rows(quick: bool = False, repeats: int = 5) -> list[Row]:
    sizes = QUICK_SIZES if quick else SIZES
    thread_counts = [t for t in (1, 2) if t <= (os.cpu_count() or 1)]
    results = {t: measure(t, sizes, repeats) for t in thread_counts}
    out = []
    for index, _ in enumerate(sizes):
        base = results[1]["sizes"][index]
        for threads in thread_counts:
            size = results[threads]["sizes"][index]
            for label in ("kernel", "step"):
                rate = size[label]["updates_per_s"]
                out.append(Row(
                    "solver", f"{size['n_cells']} cells, {threads} thread{'s' * (threads > 1)}, "
                    f"{label}", rate / 1e6, "M spring updates/s",
                    rate / base[label]["updates_per_s"] if threads > 1 else None,
                    f"{size['n_springs']} springs, {size['steps']} steps × {repeats}, median"
                    + ("; ratio vs 1 thread" if threads > 1 else "")))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="skip the 48 000-cell mesh")
    parser.add_argument("--repeats", type=int, default=5)
    arguments = parser.parse_args(argv)
    print(text(rows(arguments.quick, arguments.repeats)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
