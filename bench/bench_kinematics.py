"""The cost of large kinematics (solver.kinematics 'large') against small, in one process
after warm_up (compile excluded), the ratio column against small in the same run:

  kernel  relaxation steps on the C2 network (1 247 cells) in the elastic range, the plate
          moving and nothing checked (mechanics.explicit.relax, tolerance 0): the price of
          the rotations and the turned frame per spring update;
  run     C3 to the peak with each kinematics: the whole run, whose step count may differ.

    .venv/bin/python -m bench.bench_kinematics [--quick]
"""

from __future__ import annotations

import argparse
import statistics
import time

from bench.table import Row, text
from mesocrete import preset
from mesocrete.simulation import simulate, warm_up

KINEMATICS = ("small", "large")
#: Spring updates per timed kernel call: about a second at 20 M/s.
UPDATES_PER_CALL = 2.0e7


def kernel_rows(repeats: int) -> list[Row]:
    from mesocrete.geometry import build_mesh
    from mesocrete.mechanics.explicit import relax
    from mesocrete.mechanics.network import build_network
    from mesocrete.mechanics.state import SolverState
    from mesocrete.mechanics.stiffness import stable_time_step

    spec = preset("C2")
    mesh = build_mesh(spec)
    network = build_network(mesh, spec)
    timestep = stable_time_step(network, spec)
    steps = max(20, int(UPDATES_PER_CALL / network.n_springs))
    calls = len(KINEMATICS) * (repeats + 1)
    # elastic range: all calls together move the plate by a tenth of the cracking strain
    plate_step = 0.1 * 3.48 / 21876.0 * mesh.height / (steps * calls)
    state = SolverState.zeros(network)

    def call(kinematics):
        return relax(network, state, timestep, max_steps=steps, ramp_steps=steps,
                     plate_step=plate_step, tolerance=0.0, check_every=steps,
                     damping=spec.solver.damping, large=kinematics == "large")

    times = {kinematics: [] for kinematics in KINEMATICS}
    for kinematics in KINEMATICS:
        call(kinematics)  # compiled or loaded from the cache
    for _ in range(repeats):   # interleaved: a change of the machine's load hits both
        for kinematics in KINEMATICS:
            started = time.perf_counter()
            done, _, _ = call(kinematics)
            times[kinematics].append(time.perf_counter() - started)
            assert done == steps
    out, baseline = [], None
    for kinematics in KINEMATICS:
        median = statistics.median(times[kinematics])
        baseline = baseline or median
        out.append(Row("kinematics", f"kernel, C2 ({mesh.n_cells} cells), {kinematics}",
                       steps * network.n_springs / median / 1e6, "M updates/s",
                       median / baseline,
                       f"{steps} steps in {median:.3f} s, median of {repeats} (interleaved); "
                       "ratio: time vs small, same run"))
    return out


def run_rows(repeats: int) -> list[Row]:
    times = {kinematics: [] for kinematics in KINEMATICS}
    summaries = {}
    for _ in range(repeats):   # interleaved, as the kernel rows
        for kinematics in KINEMATICS:
            spec = preset("C3").with_values({"loading.deliver": "peak",
                                             "solver.kinematics": kinematics})
            started = time.perf_counter()
            summaries[kinematics] = simulate(spec).summary
            times[kinematics].append(time.perf_counter() - started)
    out, baseline = [], None
    for kinematics in KINEMATICS:
        wall = statistics.median(times[kinematics])
        baseline = baseline or wall
        summary = summaries[kinematics]
        out.append(Row("kinematics", f"C3 to the peak, {kinematics}", wall, "s",
                       wall / baseline,
                       f"peak {summary['peak_stress_mpa']:.3f} MPa at "
                       f"{summary['strain_at_peak']:.6f}; {summary['steps']} spring passes; "
                       f"median of {repeats} (interleaved); ratio vs small, same run"))
    return out


def rows(quick: bool = False) -> list[Row]:
    warm_up()
    return kernel_rows(3 if quick else 5) + run_rows(1 if quick else 3)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    print(text(rows(parser.parse_args().quick)))
