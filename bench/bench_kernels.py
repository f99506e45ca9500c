"""Per-step speed of the explicit kernel across source trees, side by side in one run.

C2 (1 247 cells) relaxed in the elastic range, the plate moving and nothing checked
(mechanics relax with check_every = the step count, tolerance 0): spring updates per
second = steps × springs / wall time of one call. Every (tree, case, threads) is one
long-lived subprocess with its own NUMBA_CACHE_DIR and PYTHONPATH: it builds the network,
makes one untimed call (compile or cache load stays out of the figures), then times one
call each time the driver asks. The driver asks round-robin, one process at a time, so
the machine's load changes hit every variant alike; figures are medians of the rounds,
ratios against the first tree in the same run.

Cases: `paper` (the preset, small kinematics), `coupled` (materials.model 'coupled'),
`fracture` (materials.model 'fracture', the default law: the coupled law's kernel with its
own constants), `large` (solver.kinematics 'large'); a tree that lacks a case's option
(0.2.0 has none of them) is left out of that case.

    .venv/bin/python -m bench.bench_kernels --tree 0.2.0=/tmp/mesocrete-0.2.0 \\
        --tree main=/tmp/mesocrete-main --tree branch=. [--threads 1,2] [--rounds 7]
        [--cases paper,coupled,large]

Without --tree it measures this tree alone (the `kernel` rows of the `kernels` section of
`python -m bench`).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

from bench.table import Row, text

#: Spring updates per timed call: about half a second at 40 M/s.
UPDATES_PER_CALL = 2.0e7
CASES = ("paper", "coupled", "fracture", "large")

# Runs inside each tree: only APIs every tree since 0.2.0 has (relax moved from
# mechanics.solver to mechanics.explicit, SolverState to mechanics.state).
_WORKER = r"""
import json, sys, time
import numba
case, rounds, updates = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
import mesocrete
from mesocrete import preset
from mesocrete.geometry import build_mesh
from mesocrete.mechanics.network import build_network
from mesocrete.mechanics.stiffness import stable_time_step
try:
    from mesocrete.mechanics.explicit import relax
except ImportError:
    from mesocrete.mechanics.solver import relax
try:
    from mesocrete.mechanics.state import SolverState
except ImportError:
    from mesocrete.mechanics.solver import SolverState
try:
    from mesocrete.mechanics import threading_layers
    threading_layers.configure()
except ImportError:
    pass   # 0.2.0 chose its layers at import

values = {"coupled": {"materials.model": "coupled"},
          "fracture": {"materials.model": "fracture"},
          "large": {"solver.kinematics": "large"}}.get(case, {})
spec = preset("C2")
if values:
    spec = spec.with_values(values)
mesh = build_mesh(spec)
network = build_network(mesh, spec)
timestep = stable_time_step(network, spec)
steps = max(20, int(updates / network.n_springs))
# elastic range: all calls together move the plate by a tenth of the cracking strain
plate_step = 0.1 * 3.48 / 21876.0 * mesh.height / (steps * (rounds + 1))
state = SolverState.zeros(network)
extra = {"large": True} if case == "large" else {}

def call():
    started, cpu = time.perf_counter(), time.process_time()
    done, status, _ = relax(network, state, timestep, max_steps=steps, ramp_steps=steps,
                            plate_step=plate_step, tolerance=0.0, check_every=steps,
                            damping=spec.solver.damping, **extra)
    assert done == steps and status in (0, 1), (done, status)
    return time.perf_counter() - started, time.process_time() - cpu

started = time.perf_counter()
call()
print(json.dumps({"ready": True, "first_call_s": time.perf_counter() - started,
                  "version": mesocrete.__version__, "n_springs": network.n_springs,
                  "steps": steps, "threads": numba.get_num_threads(),
                  "layer": numba.threading_layer()}), flush=True)
for line in sys.stdin:
    wall, cpu = call()
    print(json.dumps({"s": wall, "cpu_s": cpu}), flush=True)
"""


class Worker:
    """One (tree, case, threads) subprocess."""

    def __init__(self, label: str, tree: Path, case: str, threads: int, rounds: int,
                 cache_root: Path):
        self.label, self.case, self.threads = label, case, threads
        cache = cache_root / label
        environment = {**os.environ, "PYTHONPATH": str(tree), "NUMBA_CACHE_DIR": str(cache),
                       "NUMBA_NUM_THREADS": str(threads),
                       "MESOCRETE_PARALLEL_MIN_EDGES": "0", "PYTHONDONTWRITEBYTECODE": "1"}
        self.process = subprocess.Popen(
            [sys.executable, "-c", _WORKER, case, str(rounds), str(UPDATES_PER_CALL)],
            env=environment, cwd=tree, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
            text=True)
        self.info: dict = {}
        self.times: list[float] = []
        self.cpu_times: list[float] = []

    def _read(self) -> dict:
        line = self.process.stdout.readline()
        if not line:
            raise RuntimeError(f"{self.label} {self.case} {self.threads} thread(s) died "
                               f"(exit {self.process.wait()})")
        return json.loads(line)

    def ready(self) -> None:
        self.info = self._read()

    def time_one(self) -> None:
        self.process.stdin.write("go\n")
        self.process.stdin.flush()
        answer = self._read()
        self.times.append(answer["s"])
        self.cpu_times.append(answer["cpu_s"])

    def close(self) -> None:
        self.process.stdin.close()
        self.process.wait(timeout=60)

    @property
    def rate(self) -> float:
        """Spring updates per second of wall time (median call)."""
        return self.info["steps"] * self.info["n_springs"] / statistics.median(self.times)

    @property
    def cpu_rate(self) -> float:
        """Spring updates per second of the process's CPU time (median call): on a shared
        machine, less of the other processes' load; on 2 threads it counts both."""
        return self.info["steps"] * self.info["n_springs"] / statistics.median(self.cpu_times)


def _has_case(tree: Path, case: str) -> bool:
    spec = (tree / "mesocrete" / "spec.py").read_text()
    return case == "paper" or {"coupled": '"coupled"', "fracture": '"fracture"',
                                "large": '"large"'}[case] in spec


def measure(trees: list[tuple[str, Path]], cases, threads, rounds: int,
            cache_root: Path) -> list[Worker]:
    workers = []
    try:
        for case in cases:
            for t in threads:
                for label, tree in trees:
                    if _has_case(tree, case):
                        # one at a time: a tree compiles once, its next process loads
                        workers.append(Worker(label, tree, case, t, rounds, cache_root))
                        workers[-1].ready()
        for _ in range(rounds):  # interleaved
            for worker in workers:
                worker.time_one()
    finally:
        for worker in workers:
            worker.close()
    return workers


def rows(workers: list[Worker], rounds: int) -> list[Row]:
    out = []
    for worker in workers:
        base = next(w for w in workers if w.case == worker.case and w.threads == worker.threads)
        info = worker.info
        spread = f"{min(worker.times):.3f}–{max(worker.times):.3f} s"
        out.append(Row(
            "kernels", f"C2 {worker.case}, {worker.threads} thread{'s' * (worker.threads > 1)}, "
            f"{worker.label}", worker.rate / 1e6, "M spring updates/s",
            worker.rate / base.rate,
            f"{info['version']}, {info['steps']} steps × {info['n_springs']} springs, median of "
            f"{rounds} interleaved ({spread}); per CPU second {worker.cpu_rate / 1e6:.1f} M/s "
            f"({worker.cpu_rate / base.cpu_rate:.2f}×); layer {info['layer']}; first call "
            f"{info['first_call_s']:.1f} s; ratio vs {base.label}, same run"))
    return out


def section_rows(quick: bool = False) -> list[Row]:
    """This tree alone (`python -m bench --only kernels`), its own cache folder."""
    here = Path(__file__).resolve().parent.parent
    cache = Path(os.environ.get("NUMBA_CACHE_DIR", here / "data" / "numba-cache"))
    rounds = 3 if quick else 7
    workers = measure([("this tree", here)], CASES, [t for t in (1, 2) if t <= (os.cpu_count() or 1)],
                      rounds, cache / "bench-kernels")
    return rows(workers, rounds)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tree", action="append", default=[], metavar="LABEL=PATH",
                        help="a source tree to measure (repeatable; the first is the baseline)")
    parser.add_argument("--threads", default="1,2")
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--cases", default="paper")
    parser.add_argument("--cache-root", default="/tmp/mesocrete-bench-kernels",
                        help="each tree's NUMBA_CACHE_DIR is <cache-root>/<label>")
    arguments = parser.parse_args(argv)
    trees = [(spec.split("=", 1)[0], Path(spec.split("=", 1)[1]).resolve())
             for spec in arguments.tree] or [("this tree", Path(__file__).resolve().parent.parent)]
    workers = measure(trees, arguments.cases.split(","),
                      [int(t) for t in arguments.threads.split(",")], arguments.rounds,
                      Path(arguments.cache_root))
    print(text(rows(workers, arguments.rounds)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
