"""The two solution methods side by side (issue 14): the same specimens run with
solver.method 'explicit' and 'implicit' in one process, after warm_up (compile excluded).

Per row: wall time (median of `repeats`), the ratio to the explicit run of the same
specimen in this run, peak stress and strain at peak, passes over the springs, and for the
implicit method its Newton/linear iterations, factorizations, cuts and the increments the
explicit method had to settle. Longer studies run from the command line (`--help`):
full curves and curves to the peak against the cell count (`full-scaling`,
`peak-scaling`), presets to the peak over seeds
against a tight reference (`peak-seeds`), and full curves over seeds with the implicit
method at coarser increments (`full-seeds`).
"""

from __future__ import annotations

import statistics
import time

from bench.table import Row
from mesocrete import preset
from mesocrete.simulation import simulate, warm_up
from mesocrete.spec import SpecimenSpec
from mesocrete.studies import metrics
from mesocrete.studies.grid import METHOD_INCREMENT_FACTOR, with_setting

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


def scaling_rows(cell_sizes, deliver: str = "modulus", on_row=None,
                 methods=("explicit", "implicit"), seed: int = 0) -> list[Row]:
    """The C1 geometry at each cell size with both methods, one run each: the elastic
    stage ('modulus', in `make bench`), the curve to the peak ('peak') or the full curve
    ('full': minutes at 2 mm, so not in `make bench`; `python -m bench.bench_methods
    full-scaling 4.0 2.0`, `peak-scaling`). on_row(row)
    is called as each run ends (a 1 mm full curve takes most of an hour; a 0.63 mm one
    over an hour per method, so `methods` can name one, and then no ratio is given)."""
    stage = {"modulus": "elastic stage", "peak": "to the peak"}.get(deliver, "full curve")
    out = []
    for size in cell_sizes:
        baseline = None
        for method in methods:
            spec = preset("C1").with_seed(seed).with_values({
                "geometry.cell_size_mm": size, "loading.deliver": deliver,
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
            ratio = solve / baseline if len(methods) > 1 else None
            label = f"C1 {stage}, {summary['n_cells']} cells" + (f", seed {seed}" if seed else "")
            out.append(Row("methods", f"{label}, {method}",
                           solve, "s", ratio,
                           note + ("; ratio vs explicit, same run" if ratio else "")))
            if on_row is not None:
                on_row(out[-1])
    return out


#: To the peak, per preset and seed (peak_seed_rows): the explicit preset (the baseline),
#: the implicit preset, the explicit method at the C3 study's recommendation for the peak
#: (docs/BENCHMARKS.md, "Solution methods") and the reference, the explicit method at a
#: tight tolerance.
PEAK_SETTINGS = (
    ("explicit preset", {"solver.method": "explicit"}),
    ("implicit preset", {"solver.method": "implicit"}),
    ("explicit, study's peak setting", {"solver.method": "explicit",
                                        "loading.strain_increment": 4e-5,
                                        "solver.tolerance": 1e-3,
                                        "solver.time_step_safety": 1.0}),
)


#: The reference's tolerance per preset, others 1e-6 (C1 at 1e-5: at 1e-6 seed 0 took
#: 316 s against 141 s and moved by 0.06 % in strength, 0.05 % in strain at peak).
REFERENCE_TOLERANCE = {"C1": 1e-5}


def _seed_row(case: str, summary: dict, baseline_s: float, note: str) -> Row:
    """One run of a seed study: its solve time, the ratio to the explicit preset's, the
    note and, for the implicit method, its work."""
    if summary["method"] == "implicit":
        note += _implicit_work(summary)
    solve = summary["solve_time_s"]
    return Row("methods", case, solve, "s", solve / baseline_s,
               note + "; ratio vs the explicit preset, same run")


def peak_seed_rows(presets, seeds: int, on_row=None) -> list[Row]:
    """Each preset to its peak on seeds 0..seeds-1 with PEAK_SETTINGS and the reference
    (the explicit method at REFERENCE_TOLERANCE, else 1e-6); one run each, solve time.
    Minutes for C2, most of an hour for C1 with three seeds, so not in `make bench`:
    `python -m bench.bench_methods peak-seeds C2,C1 3`."""
    out = []
    for name in presets:
        for seed in range(seeds):
            runs = {}
            tolerance = REFERENCE_TOLERANCE.get(name, 1e-6)
            settings = PEAK_SETTINGS + (
                (f"reference, explicit at tolerance {tolerance:g}",
                 {"solver.method": "explicit", "solver.tolerance": tolerance}),)
            for label, values in settings:
                spec = preset(name).with_seed(seed).with_values(
                    {"loading.deliver": "peak", "loading.n_frames": 0, **values})
                runs[label] = simulate(spec).summary
            baseline = runs[PEAK_SETTINGS[0][0]]["solve_time_s"]
            reference = runs[settings[-1][0]]
            for label, summary in runs.items():
                strength = summary["peak_stress_mpa"] / reference["peak_stress_mpa"] - 1
                strain = summary["strain_at_peak"] / reference["strain_at_peak"] - 1
                note = (f"peak {summary['peak_stress_mpa']:.3f} MPa at "
                        f"{summary['strain_at_peak']:.6f} ({100 * strength:+.2f} %, "
                        f"{100 * strain:+.2f} % from the reference); "
                        f"{summary['n_increments']} increments")
                out.append(_seed_row(f"{name} seed {seed} to the peak, {label}", summary,
                                     baseline, note))
                if on_row is not None:
                    on_row(out[-1])
    return out


#: Full curves whose reference (the explicit method at 1e-5) would take too long: their
#: errors are against the explicit preset (C1: about 20 minutes against 6).
NO_FULL_REFERENCE = ("C1",)


def full_seed_rows(presets, seeds: int, on_row=None) -> list[Row]:
    """Each preset's full curve on seeds 0..seeds-1: the explicit preset (the baseline),
    the implicit method at METHOD_INCREMENT_FACTOR × the increments, and the reference
    (the explicit method at tolerance 1e-6 for C3, 1e-5 otherwise; none for
    NO_FULL_REFERENCE); one run each, solve time, errors by metrics.errors. About 5
    minutes per C2 seed: `python -m bench.bench_methods full-seeds C3,C2 3`."""
    out = []
    for name in presets:
        for seed in range(seeds):
            base = preset(name).with_seed(seed).with_values({"loading.n_frames": 0})
            coarse = with_setting(base, "strain_increment",
                                  METHOD_INCREMENT_FACTOR * base.loading.strain_increment)
            settings = {"explicit preset": base.with_values({"solver.method": "explicit"}),
                        f"implicit, increments x{METHOD_INCREMENT_FACTOR:g}":
                            coarse.with_values({"solver.method": "implicit"})}
            against = "explicit preset"
            if name not in NO_FULL_REFERENCE:
                tolerance = 1e-6 if name == "C3" else 1e-5
                against = f"reference, explicit at tolerance {tolerance:g}"
                settings[against] = base.with_values({"solver.method": "explicit",
                                                      "solver.tolerance": tolerance})
            runs = {label: simulate(spec) for label, spec in settings.items()}
            baseline = runs["explicit preset"].summary["solve_time_s"]
            reference = runs[against]
            for label, result in runs.items():
                s = result.summary
                found = metrics.errors(result.curve, reference.curve, base.loading.max_strain)
                note = (f"strength / strain at peak / curve {100 * found['strength_error']:.2f}"
                        f" / {100 * found['peak_strain_error']:.2f} / "
                        f"{100 * found['curve_error']:.2f} % from the {against}; "
                        f"{s['n_increments']} increments")
                out.append(_seed_row(f"{name} seed {seed} full curve, {label}", s, baseline,
                                     note))
                if on_row is not None:
                    on_row(out[-1])
    return out


def _arguments():
    import argparse

    parser = argparse.ArgumentParser(prog="python -m bench.bench_methods",
                                     description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    for name, what in (("full-scaling", "full curves"), ("peak-scaling", "curves to the peak")):
        by_size = commands.add_parser(name, help=f"{what} of the C1 geometry per cell size")
        by_size.add_argument("cell_mm", type=float, nargs="*", default=[4.0, 2.0])
        by_size.add_argument("--method", choices=("explicit", "implicit"),
                             help="run one method only (no ratio then)")
        by_size.add_argument("--seed", type=int, default=0)
    for name, example in (("peak-seeds", "C2,C1"), ("full-seeds", "C3,C2")):
        by_seed = commands.add_parser(name, help=f"presets over seeds, e.g. {example} 3")
        by_seed.add_argument("presets", type=lambda text: text.split(","))
        by_seed.add_argument("seeds", type=int, nargs="?", default=3)
    return parser.parse_args()


if __name__ == "__main__":
    from bench.table import machine, markdown

    arguments = _arguments()
    warm_up()
    print(machine(), flush=True)
    def printed(row):   # each run as it ends: the C1 runs take minutes
        print(markdown([row]), flush=True)

    if arguments.command.endswith("-scaling"):
        deliver = "full" if arguments.command == "full-scaling" else "peak"
        methods = (arguments.method,) if arguments.method else ("explicit", "implicit")
        measured = scaling_rows(arguments.cell_mm, deliver, on_row=printed, methods=methods,
                                seed=arguments.seed)
    else:
        by_seed = {"peak-seeds": peak_seed_rows, "full-seeds": full_seed_rows}
        measured = by_seed[arguments.command](arguments.presets, arguments.seeds,
                                              on_row=printed)
    print(markdown(measured))
