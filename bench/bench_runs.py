"""Wall time of full runs of the paper specimens C1–C5 (preset specs as they are:
2 mm cells, loading.deliver 'full', to 0.3 × peak or the default max strain) and of the
lab tests' presets DT, BR, TPB, BX, BX05 (issue 15: their own cell sizes, increments and
stop rules), one run each (they are long), in one process after warm_up() so that
compilation is not counted (bench_compile reports it); and C2 with the max strain raised
so that it runs to 0.3 × peak (issue #4's speed target). `quick` skips C1, C5 and TPB,
the longest.

    .venv/bin/python -m bench.bench_runs [--quick] [--only C3,C4]
"""

from __future__ import annotations

import argparse
import sys

from bench.table import Row, text

PRESETS = ("C1", "C2", "C3", "C4", "C5", "DT", "BR", "TPB", "BX", "BX05")
QUICK_PRESETS = ("C2", "C3", "C4", "DT", "BR", "BX", "BX05")
#: Far enough for C2 to fall below the stop fraction (it does near 0.0058).
TO_STOP_FRACTION_MAX_STRAIN = 0.01


def rows(quick: bool = False, only: list[str] | None = None) -> list[Row]:
    from mesocrete import preset
    from mesocrete.simulation import simulate, warm_up

    warm_up()
    names = only or (QUICK_PRESETS if quick else PRESETS)
    # (preset, case title, spec, what the case changes)
    runs = [(name, name, preset(name), "") for name in names]
    if "C2" in names:
        c2 = next(spec for name, _, spec, _ in runs if name == "C2")
        runs.append(("C2", f"C2 to {c2.loading.stop_stress_fraction:g} × peak",
                     c2.with_values({"loading.max_strain": TO_STOP_FRACTION_MAX_STRAIN}),
                     f", max strain {TO_STOP_FRACTION_MAX_STRAIN:g}"))
    out, baseline = [], None
    for name, title, spec, change in runs:
        summary = simulate(spec).summary
        wall = summary["wall_time_s"]
        if name == "C3":
            baseline = wall
        test = "" if summary["test"] == "compression" else f"{summary['test']}, "
        out.append(Row(
            "full run", f"{title} ({test}{summary['n_cells']} cells{change})", wall, "s", None,
            f"{summary['steps']} steps, {summary['n_increments']} increments, "
            f"{summary['spring_updates_per_s'] / 1e6:.1f} M updates/s, peak "
            f"{summary['peak_stress_mpa']:.2f} MPa at {summary['strain_at_peak']:.5f}, "
            f"ends at {summary['final_stress_mpa'] / summary['peak_stress_mpa']:.2f} × peak "
            f"at {summary['final_strain']:.4f}, "
            f"energy error {summary['energy_balance_error']:.1e}, mesh "
            f"{summary['mesh_time_s']:.2f} s"))
    if baseline is not None:
        for row in out:
            row.ratio = row.value / baseline
            row.note += "; ratio vs C3"
    skipped = [n for n in PRESETS if n not in names]
    if skipped and only is None:
        out.append(Row("full run", ", ".join(skipped), None, "s", None,
                       "skipped by --quick (the longest runs)"))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="skip C1, C5 and TPB")
    parser.add_argument("--only", help="comma-separated presets")
    arguments = parser.parse_args(argv)
    only = arguments.only.upper().split(",") if arguments.only else None
    print(text(rows(arguments.quick, only)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
