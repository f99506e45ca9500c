"""The rate method against the explicit preset and an unbiased reference:

    .venv/bin/python -m bench.bench_rate agree C3 --seeds 0 1 2   # errors vs the reference
    .venv/bin/python -m bench.bench_rate speed C2 C1 BR TPB       # full-curve time ratios
    .venv/bin/python -m bench.bench_rate cells 1250 5000 20000    # cost against the size
    .venv/bin/python -m bench.bench_rate lab DT BR TPB BX --cell-size TPB=6   # lab tests

agree: per seed, the preset's full curve by
  reference           the explicit method with a 16x slower ramp (plate_step_fraction
                      0.05/16) and tolerance 1e-5: not biased by its own ramp (C3's peak
                      moves 0.02 % from a 4x to a 16x slower ramp)
  explicit preset     the defaults of solver.method 'explicit'
  explicit 1e-5       the preset with its tolerance 10x tighter
  rate                the defaults of solver.method 'rate'
  rate, half speed    solver.rate_speed halved
each by studies.metrics.errors against the reference (strength, strain at peak, RMS of
the whole curve / peak), with its steps and seconds; and the two sensitivities the issue
compares: rate against rate at half speed, explicit preset against explicit 1e-5.
lab: each lab test's full curve by the reference, the explicit preset, rate and rate at
half speed, compared on the test's headline result (`labtests.LabTest.headline`; the
biaxial tests on their largest stress, whose ratio's uniaxial run is the same for all)
and its strength; --cell-size NAME=MM coarsens a test's mesh (a reference of TPB at its
preset's 3 mm is hours).
speed: each preset's full curve, explicit preset then rate, `--repeats` times (medians),
compile excluded; the ratio of the medians, each run's seconds, the step ratio (which
load does not change), what a rate step cost in explicit steps, and the ratio of the
median CPU seconds (which other jobs' load moves less). cells: the C1
geometry at about N cells, a full curve by rate (and by the explicit preset up to
--explicit-max cells).
Prints JSON (one object per command) and, with --out, writes it there.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time
from pathlib import Path

import numpy as np

from mesocrete import __version__, preset
from mesocrete.simulation import simulate, warm_up
from mesocrete.spec import Solver
from mesocrete.studies import metrics

REFERENCE = {"solver.method": "explicit", "solver.plate_step_fraction": 0.05 / 16,
             "solver.tolerance": 1e-5}
VARIANTS = {
    "explicit preset": {"solver.method": "explicit"},
    "explicit 1e-5": {"solver.method": "explicit", "solver.tolerance": 1e-5},
    "rate": {"solver.method": "rate"},
    "rate, half speed": {"solver.method": "rate",
                         "solver.rate_speed": Solver().rate_speed / 2},
}


def _run(spec, changes: dict, cpu: list | None = None):
    """(result, wall seconds) of spec's full curve; cpu, when given, gets the process's
    CPU seconds of it appended (all threads)."""
    started, started_cpu = time.perf_counter(), time.process_time()
    result = simulate(spec.with_values({"loading.n_frames": 0, "loading.deliver": "full",
                                        **changes}))
    if cpu is not None:
        cpu.append(time.process_time() - started_cpu)
    return result, time.perf_counter() - started


#: References are slow (C3 about 3x, C2 about 6x the explicit preset's time) and do not
#: change with the rate method: kept here by spec hash and version.
REFERENCE_CACHE = Path("data/bench-cache")


def _reference_path(spec, kind: str, suffix: str) -> Path:
    """Where the cache keeps the reference run of spec (by its spec hash and version)."""
    key = spec.with_values({"loading.n_frames": 0, "loading.deliver": "full",
                            **REFERENCE}).spec_hash()
    return REFERENCE_CACHE / f"{kind}-{key[:16]}-{__version__}.{suffix}"


def _reference(spec):
    """(curve, summary row) of the reference run of spec, from the cache when there."""
    path = _reference_path(spec, "reference", "npz")
    if path.exists():
        stored = np.load(path, allow_pickle=False)
        curve = {k: stored[k] for k in stored.files if k != "_row"}
        return curve, json.loads(str(stored["_row"]))
    result, seconds = _run(spec, REFERENCE)
    row = {"peak_mpa": result.summary["peak_stress_mpa"],
           "strain_at_peak": result.summary["strain_at_peak"],
           "steps": result.summary["steps"], "wall_s": seconds}
    REFERENCE_CACHE.mkdir(parents=True, exist_ok=True)
    np.savez(path, **result.curve, _row=json.dumps(row))
    return result.curve, row


def agree(name: str, seeds: list[int]) -> dict:
    warm_up()
    out = {}
    for seed in seeds:
        spec = preset(name).with_seed(seed)
        reference_curve, reference_row = _reference(spec)
        max_strain = spec.loading.max_strain
        rows = {"reference": reference_row}
        curves = {}
        for label, changes in VARIANTS.items():
            result, seconds = _run(spec, changes)
            curves[label] = result.curve
            rows[label] = {**metrics.errors(result.curve, reference_curve, max_strain),
                           "peak_mpa": result.summary["peak_stress_mpa"],
                           "steps": result.summary["steps"], "wall_s": seconds}
            if "quasi_static" in result.summary:
                rows[label]["quasi_static"] = result.summary["quasi_static"]
        rows["rate vs rate, half speed"] = metrics.errors(curves["rate"],
                                                          curves["rate, half speed"],
                                                          max_strain)
        rows["explicit preset vs explicit 1e-5"] = metrics.errors(
            curves["explicit preset"], curves["explicit 1e-5"], max_strain)
        out[f"{name} seed {seed}"] = rows
        print(json.dumps({f"{name} seed {seed}": rows}), flush=True)
    return out


def _lab_figures(spec, result) -> dict:
    from mesocrete.labtests import lab_test

    summary = result.summary
    key = lab_test(spec.loading.test).headline[0]
    if spec.loading.test == "biaxial":
        key = "peak_stress_mpa"
    return {"headline": key, "value": summary.get(key),
            "peak_mpa": summary["peak_stress_mpa"], "steps": summary["steps"],
            "damping_share": summary.get("damping_share_of_dissipation"),
            "quasi_static": summary.get("quasi_static")}


def _lab_reference(spec) -> dict:
    """The reference run's lab figures (_lab_figures) for spec, from the cache when there."""
    path = _reference_path(spec, "lab-reference", "json")
    if path.exists():
        return json.loads(path.read_text())
    result, seconds = _run(spec, REFERENCE)
    row = {**_lab_figures(spec, result), "wall_s": seconds}
    REFERENCE_CACHE.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(row))
    return row


def lab(names: list[str], cell_sizes: dict[str, float]) -> dict:
    """The lab tests' headline results by each method against the unbiased reference."""
    warm_up()
    out = {}
    for name in names:
        spec = preset(name)
        if name in cell_sizes:
            spec = spec.with_values({"geometry.cell_size_mm": cell_sizes[name]})
        rows = {"reference": _lab_reference(spec)}
        reference = rows["reference"]["value"]
        for label, changes in VARIANTS.items():
            if label == "explicit 1e-5":
                continue
            result, seconds = _run(spec, changes)
            row = {**_lab_figures(spec, result), "wall_s": seconds}
            if reference and row["value"] is not None:
                row["error"] = row["value"] / reference - 1.0
            rows[label] = row
        out[f"{name} at {spec.geometry.cell_size_mm:g} mm"] = rows
        print(json.dumps({name: rows}), flush=True)
    return out


def speed(names: list[str], repeats: int) -> dict:
    warm_up()
    out = {}
    for name in names:
        spec = preset(name)
        times = {"explicit": [], "rate": []}
        cpu = {"explicit": [], "rate": []}
        steps = {}
        for _ in range(repeats):
            for method in times:            # interleaved: the same load on both
                result, seconds = _run(spec, {"solver.method": method}, cpu[method])
                times[method].append(seconds)
                steps[method] = result.summary["steps"]
        median = {method: statistics.median(values) for method, values in times.items()}
        median_cpu = {method: statistics.median(values) for method, values in cpu.items()}
        step_ratio = steps["explicit"] / steps["rate"]
        speed_up = median["explicit"] / median["rate"]
        out[name] = {"explicit_s": median["explicit"], "rate_s": median["rate"],
                     "speed_up": speed_up,
                     "explicit_steps": steps["explicit"], "rate_steps": steps["rate"],
                     # steps do not depend on the machine's load, seconds do: the time
                     # ratio is the step ratio over a rate step's cost in explicit steps
                     "step_ratio": step_ratio, "rate_step_cost": step_ratio / speed_up,
                     "explicit_s_each": times["explicit"], "rate_s_each": times["rate"],
                     # CPU seconds (both threads) move less with other jobs' load than
                     # wall seconds do
                     "cpu_speed_up": median_cpu["explicit"] / median_cpu["rate"],
                     "explicit_cpu_s_each": cpu["explicit"], "rate_cpu_s_each": cpu["rate"],
                     "repeats": repeats}
        print(json.dumps({name: out[name]}), flush=True)
    return out


def cells(counts: list[int], explicit_max: int) -> dict:
    warm_up()
    out = {}
    base = preset("C1")
    area = base.geometry.width_mm * base.geometry.height_mm
    for count in counts:
        spec = base.with_values({"geometry.cell_size_mm": round(math.sqrt(area / count), 4)})
        row = {}
        for method in ("rate", "explicit"):
            if method == "explicit" and count > explicit_max:
                continue
            result, seconds = _run(spec, {"solver.method": method})
            row[method] = {"wall_s": seconds, "steps": result.summary["steps"],
                           "n_cells": result.summary["n_cells"],
                           "peak_mpa": result.summary["peak_stress_mpa"]}
        out[str(count)] = row
        print(json.dumps({count: row}), flush=True)
    return out


#: `make bench`'s rate section: full curves, the explicit preset as the baseline of each.
BENCH_PRESETS = ("C2", "BR", "TPB", "C1")


def rows(quick: bool) -> list:
    from bench.table import Row

    names = BENCH_PRESETS[:-1] if quick else BENCH_PRESETS
    out = []
    for name, row in speed(list(names), repeats=1).items():
        out.append(Row("rate", f"{name} full curve, rate", row["rate_s"], "s",
                       row["explicit_s"] / row["rate_s"],
                       f"speed-up over the explicit preset ({row['explicit_s']:.1f} s, "
                       f"{row['explicit_steps']:,} steps) in the same run; rate "
                       f"{row['rate_steps']:,} steps ({row['step_ratio']:.2f}× fewer; a "
                       f"rate step cost {row['rate_step_cost']:.2f} explicit steps)"))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    a = commands.add_parser("agree")
    a.add_argument("preset")
    a.add_argument("--seeds", type=int, nargs="+", default=[0])
    s = commands.add_parser("speed")
    s.add_argument("presets", nargs="+")
    s.add_argument("--repeats", type=int, default=1)
    c = commands.add_parser("cells")
    c.add_argument("counts", type=int, nargs="+")
    c.add_argument("--explicit-max", type=int, default=5000)
    lab_parser = commands.add_parser("lab")
    lab_parser.add_argument("presets", nargs="+")
    lab_parser.add_argument("--cell-size", nargs="*", default=[],
                            help="NAME=MM: that test's cell size")
    for command in (a, s, c, lab_parser):
        command.add_argument("--out")
    args = parser.parse_args()
    if args.command == "agree":
        result = agree(args.preset, args.seeds)
    elif args.command == "lab":
        result = lab(args.presets, {name: float(mm) for name, mm in
                                    (item.split("=") for item in args.cell_size)})
    elif args.command == "speed":
        result = speed(args.presets, args.repeats)
    else:
        result = cells(args.counts, args.explicit_max)
    if args.out:
        with open(args.out, "w") as handle:
            json.dump(result, handle, indent=1)


if __name__ == "__main__":
    main()
