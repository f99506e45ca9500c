"""Benchmark of build_mesh: C2 and C1 at the default 2 mm cells, and 100 × 200 mm with
about 50 000 cells (target: under 3 s). Numba compile time is measured apart, in fresh
processes with an empty and then a filled cache directory.

    .venv/bin/python -m bench.bench_mesh [--runs N]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

from mesocrete import preset
from mesocrete.geometry import build_mesh

CASES = [
    ("C2 (50×100, 2 mm)", lambda: preset("C2")),
    ("C1 (100×200, 2 mm)", lambda: preset("C1")),
    ("100×200, 50 000 cells", lambda: preset("C1", n_cells=50_000)),
]

# First build in a fresh interpreter: numba compiles (empty cache) or loads (filled cache).
_FIRST_CALL = """
import json, time
start = time.perf_counter()
from mesocrete import preset
from mesocrete.geometry import build_mesh
imported = time.perf_counter()
build_mesh(preset("C3"))
first = time.perf_counter()
build_mesh(preset("C3"))
second = time.perf_counter()
print(json.dumps({"import": imported - start, "first": first - imported,
                  "warm": second - first}))
"""


def first_call_times() -> dict:
    """Seconds for import, first and second C3 build, with an empty and a filled cache."""
    results = {}
    with tempfile.TemporaryDirectory() as cache:
        environment = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for label in ("empty cache", "filled cache"):
            output = subprocess.run([sys.executable, "-c", _FIRST_CALL], env=environment,
                                    capture_output=True, text=True, check=True).stdout
            results[label] = json.loads(output.strip().splitlines()[-1])
    return results


def time_case(make_spec, runs: int) -> tuple[list[float], dict]:
    spec = make_spec()
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        mesh = build_mesh(spec)
        times.append(time.perf_counter() - start)
    return times, mesh.stats


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="timed runs per case")
    arguments = parser.parse_args(argv)

    compile_times = first_call_times()
    build_mesh(preset("C3"))          # compile or load the kernels in this process
    print(f"build_mesh, median of {arguments.runs} runs (compile time excluded), "
          f"{os.cpu_count()} CPUs")
    header = f"{'case':<24}{'cells':>7}{'facets':>8}{'median s':>10}{'min s':>8}{'max s':>8}" \
             f"{'fraction':>10}{'aggr.':>7}{'min area':>10}"
    print(header)
    print("-" * len(header))
    for label, make_spec in CASES:
        times, stats = time_case(make_spec, arguments.runs)
        print(f"{label:<24}{stats['n_cells']:>7}{stats['n_facets']:>8}"
              f"{statistics.median(times):>10.3f}{min(times):>8.3f}{max(times):>8.3f}"
              f"{stats['achieved_area_fraction']:>10.3f}{stats['n_aggregates']:>7}"
              f"{stats['min_cell_area_ratio']:>10.3f}")
    print("\nfirst build (C3) in a fresh process:")
    for label, t in compile_times.items():
        print(f"  {label:<13} import {t['import']:.2f} s, first build {t['first']:.2f} s, "
              f"second build {t['warm']:.3f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
