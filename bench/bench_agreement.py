"""The implicit method against the explicit one (issue 14), too slow for `make bench`:

    .venv/bin/python -m bench.bench_agreement agree C3     # errors vs the tightest explicit
    .venv/bin/python -m bench.bench_agreement full 4.0     # a C1 full curve, both methods
    .venv/bin/python -m bench.bench_agreement agree C3 --set materials.model=coupled

agree: the preset's full curve with the explicit method at its tightest setting (tolerance
1e-6 for C3, 1e-5 otherwise) as the reference; the explicit preset, the implicit preset
and the implicit method with its tolerance 100× tighter, each by studies.metrics.errors
(strength, strain at peak, RMS of the whole curve / peak), and the tighter implicit run
against the preset one. full: one C1 full curve at the given cell size (mm) per method,
compile excluded, one run each (seconds compare only within the run). --set PATH=VALUE
(repeatable): a field for every run, e.g. the material model.
"""

from __future__ import annotations

import argparse
import json
import time

from mesocrete import preset
from mesocrete.cli import parse_assignments
from mesocrete.simulation import simulate, warm_up
from mesocrete.studies import metrics


def _run(name: str, common: dict, **solver):
    spec = preset(name).with_values({"loading.n_frames": 0, **common,
                                     **{f"solver.{k}": v for k, v in solver.items()}})
    return simulate(spec)


def agreement(name: str, common: dict | None = None) -> dict:
    """common: fields every run takes (--set)."""
    common = common or {}
    warm_up()
    reference = _run(name, common, tolerance=1e-6 if name == "C3" else 1e-5)
    max_strain = reference.spec.loading.max_strain
    out = {"reference": {"wall_s": reference.summary["wall_time_s"],
                         "peak_mpa": reference.summary["peak_stress_mpa"],
                         "strain_at_peak": reference.summary["strain_at_peak"]}}
    runs = {}
    for label, solver in (("explicit preset", {}), ("implicit", {"method": "implicit"}),
                          ("implicit, residual_tolerance 1e-8",
                           {"method": "implicit", "residual_tolerance": 1e-8})):
        runs[label] = result = _run(name, common, **solver)
        out[label] = {**metrics.errors(result.curve, reference.curve, max_strain),
                      "wall_s": result.summary["wall_time_s"],
                      "explicit_fallbacks": len(result.summary.get(
                          "explicit_fallback_increments") or [])}
    out["tighter implicit vs implicit, curve_error"] = metrics.curve_error(
        runs["implicit, residual_tolerance 1e-8"].curve, runs["implicit"].curve)
    return out


def full_curves(cell_size_mm: float, common: dict | None = None) -> list[dict]:
    warm_up()
    rows = []
    for method in ("explicit", "implicit"):
        spec = preset("C1").with_values({"geometry.cell_size_mm": cell_size_mm, **(common or {}),
                                         "solver.method": method, "loading.n_frames": 0})
        started = time.perf_counter()
        s = simulate(spec).summary
        rows.append({"method": method, "n_cells": s["n_cells"],
                     "wall_s": time.perf_counter() - started, "spring_passes": s["steps"],
                     "increments": s["n_increments"], "peak_mpa": s["peak_stress_mpa"],
                     "strain_at_peak": s["strain_at_peak"],
                     "explicit_fallbacks": len(s.get("explicit_fallback_increments") or [])})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", choices=("agree", "full"))
    parser.add_argument("value", help="preset name (agree) or cell size in mm (full)")
    parser.add_argument("--set", action="append", metavar="PATH=VALUE",
                        help="a field for every run, e.g. materials.model=coupled")
    arguments = parser.parse_args()
    common = parse_assignments(arguments.set)
    result = (agreement(arguments.value, common) if arguments.what == "agree"
              else full_curves(float(arguments.value), common))
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
