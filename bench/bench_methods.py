"""The two solution methods side by side (issue 14): the same specimens run with
solver.method 'explicit' and 'implicit' in one process, after warm_up (compile excluded).

Per row: wall time (median of `repeats`), the ratio to the explicit run of the same
specimen in this run, peak stress and strain at peak, passes over the springs, and for the
implicit method its Newton/linear iterations, factorizations, cuts and the increments the
explicit method had to settle.
"""

from __future__ import annotations

import statistics
import time

from bench.table import Row
from mesocrete import preset
from mesocrete.simulation import simulate, warm_up
from mesocrete.spec import SpecimenSpec

#: (label, preset, loading.deliver): small enough for `make bench` on 2 cores.
CASES = (("C3 to the peak", "C3", "peak"), ("C2 to the peak", "C2", "peak"))
#: The elastic stage (deliver 'modulus', six increments) of C1-sized specimens at these
#: cell sizes (about 1 200, 5 000, 20 000 and 50 000 cells): how the cost of an increment
#: grows with the cell count for both methods.
SCALING_CELL_SIZES_MM = (4.0, 2.0, 1.0, 0.63)


def _spec(name: str, deliver: str, method: str) -> SpecimenSpec:
    return preset(name).with_values({"loading.deliver": deliver, "solver.method": method})


def _implicit_work(summary: dict) -> str:
    return (f"; Newton {summary['newton_iterations']}, linear {summary['linear_iterations']}, "
            f"factorizations {summary['factorizations']}, cuts {summary['increment_cuts']}, "
            f"explicit fallbacks {len(summary['explicit_fallback_increments'])}")


def rows(quick: bool = False, repeats: int = 3) -> list[Row]:
    warm_up()
    out = []
    for label, name, deliver in CASES[:1] if quick else CASES:
        baseline = None
        for method in ("explicit", "implicit"):
            times, summary = [], {}
            for _ in range(1 if quick else repeats):
                started = time.perf_counter()
                summary = simulate(_spec(name, deliver, method)).summary
                times.append(time.perf_counter() - started)
            wall = statistics.median(times)
            baseline = wall if method == "explicit" else baseline
            note = (f"peak {summary['peak_stress_mpa']:.3f} MPa at "
                    f"{summary['strain_at_peak']:.6f}; {summary['steps']} spring passes")
            if method == "implicit":
                note += _implicit_work(summary)
            out.append(Row("methods", f"{label}, {method}", wall, "s", wall / baseline,
                           note + f"; median of {len(times)}; ratio vs explicit, same run"))
    out.extend(scaling_rows(SCALING_CELL_SIZES_MM[:2] if quick else SCALING_CELL_SIZES_MM))
    return out


def scaling_rows(cell_sizes, deliver: str = "modulus", on_row=None) -> list[Row]:
    """The C1 geometry at each cell size with both methods, one run each: the elastic
    stage ('modulus', in `make bench`) or the full curve ('full': minutes at 2 mm, so not
    in `make bench`; `python -m bench.bench_methods full-scaling 4.0 2.0`). on_row(row)
    is called as each run ends (a 1 mm full curve takes most of an hour)."""
    stage = "elastic stage" if deliver == "modulus" else "full curve"
    out = []
    for size in cell_sizes:
        baseline = None
        for method in ("explicit", "implicit"):
            spec = preset("C1").with_values({"geometry.cell_size_mm": size,
                                             "loading.deliver": deliver,
                                             "loading.n_frames": 0, "solver.method": method})
            started = time.perf_counter()
            summary = simulate(spec).summary
            wall = time.perf_counter() - started
            solve = summary["solve_time_s"]
            baseline = solve if method == "explicit" else baseline
            note = (f"solve time of {summary['n_increments']} increments (whole run "
                    f"{wall:.1f} s); {summary['steps']} spring passes")
            if deliver != "modulus":
                note += (f"; peak {summary['peak_stress_mpa']:.3f} MPa at "
                         f"{summary['strain_at_peak']:.6f}")
                if method == "implicit":
                    note += _implicit_work(summary)
            out.append(Row("methods", f"C1 {stage}, {summary['n_cells']} cells, {method}",
                           solve, "s", solve / baseline, note + "; ratio vs explicit, same run"))
            if on_row is not None:
                on_row(out[-1])
    return out


if __name__ == "__main__":
    import sys

    from bench.table import machine, markdown

    if sys.argv[1:2] != ["full-scaling"]:
        sys.exit("usage: python -m bench.bench_methods full-scaling CELL_MM [CELL_MM ...]")
    warm_up()
    print(machine(), flush=True)
    sizes = [float(a) for a in sys.argv[2:]] or [4.0, 2.0]
    measured = scaling_rows(sizes, "full", on_row=lambda row: print(markdown([row]), flush=True))
    print(markdown(measured))
