"""Where small and large kinematics differ (solver.kinematics, docs/SOLVER.md "Large
displacements"): the C2 compression preset (full curve, the preset's 2 mm cells) and the
TPB notched beam (full curve; 4 mm cells by default instead of the preset's 3 mm, to keep
the four runs to about ten minutes on the 2-core machine), each run with both kinematics.

    .venv/bin/python scripts/kinematics_study.py [--tpb-cell-size 4] [--out docs/figures]

Writes kinematics.md (and the numbers in kinematics.json): peak stress and strain at peak, the post-peak stress at 1.5 × the
strain at peak (compression) or the final force / peak force (bending), the largest cell
rotation and the largest facet slip / cell size at the end of the run (and their 99th
percentiles over the cells and the facets' integration points), the linearisation
error (|δ_small − δ_large| at the large run's final displacements, / cell size), and the
differences large − small.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from mesocrete.mechanics.explicit import spring_pass
from mesocrete.mechanics.network import build_network
from mesocrete.mechanics.state import SolverState
from mesocrete.presets import preset
from mesocrete.simulation import simulate


def facet_deformation(network, cell_displacement, large: bool):
    """(δn, δs) of every facet's integration points at these cell displacements (one pass of
    the solver's kernel; the plates, which no facet touches, left in place)."""
    state = SolverState.zeros(network)
    state.displacement[: network.n_cells] = cell_displacement
    n, s = network, state
    spring_pass(n, s, large)
    points = 2 * network.n_facets
    return state.delta_n[:points], state.delta_s[:points]


def post_peak(curve, test: str, strain_at_peak: float) -> float | None:
    """Compression: stress at 1.5 × the strain at peak (None if the run ended before);
    bending: the final force as a fraction of the peak force."""
    if test == "bending":
        return float(curve["force_n"][-1] / np.max(curve["force_n"]))
    strain, stress = curve["strain"], curve["stress_mpa"]
    target = 1.5 * strain_at_peak
    if strain[-1] < target:
        return None
    return float(np.interp(target, strain, stress))


def run(spec, kinematics: str) -> dict:
    spec = spec.with_values({"solver.kinematics": kinematics})
    started = time.perf_counter()
    result = simulate(spec)
    wall = time.perf_counter() - started
    network = build_network(result.mesh, spec)
    final = result.frames[-1].displacement.astype(np.float64)
    cell = spec.geometry.mean_cell_size_mm
    _, slip = facet_deformation(network, final, kinematics == "large")
    s = result.summary
    return {"spec": spec, "network": network, "final": final, "cell": cell,
            "peak": s["peak_stress_mpa"], "strain_at_peak": s["strain_at_peak"],
            "post_peak": post_peak(result.curve, spec.loading.test, s["strain_at_peak"]),
            "final_strain": s["final_strain"],
            "rotation": float(np.abs(final[:, 2]).max()),
            "rotation_p99": float(np.percentile(np.abs(final[:, 2]), 99)),
            "slip": float(np.abs(slip).max()) / cell,
            "slip_p99": float(np.percentile(np.abs(slip), 99)) / cell,
            "energy_error": s["energy_balance_error"], "wall": wall,
            "n_cells": s["n_cells"]}


def linearisation_error(large: dict) -> float:
    """max |δ_small − δ_large| over the facet points at the large run's end, / cell size."""
    dn_s, ds_s = facet_deformation(large["network"], large["final"], False)
    dn_l, ds_l = facet_deformation(large["network"], large["final"], True)
    return float(max(np.abs(dn_s - dn_l).max(), np.abs(ds_s - ds_l).max())) / large["cell"]


def fmt(value, pattern: str) -> str:
    return "—" if value is None else format(value, pattern)


def difference(small, large, relative: bool = True) -> str:
    if small is None or large is None:
        return "—"
    if relative:
        return f"{(large - small) / abs(small):+.2%}" if small else "—"
    return f"{large - small:+.3g}"


def table(rows: dict[str, dict[str, dict]]) -> str:
    lines = [
        "| specimen | kinematics | cells | peak (MPa) | strain at peak | post-peak | "
        "final strain | largest rotation (rad) (99 %) | largest slip / cell (99 %) | "
        "linearisation error / cell | energy error | wall (s) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, pair in rows.items():
        post_label = "F_end/F_peak" if pair["small"]["spec"].loading.test == "bending" \
            else "σ at 1.5 ε_peak (MPa)"
        for kinematics in ("small", "large"):
            r = pair[kinematics]
            error = fmt(linearisation_error(r), ".2e") if kinematics == "large" else ""
            lines.append(
                f"| {name} | {kinematics} | {r['n_cells']} | {r['peak']:.3f} | "
                f"{r['strain_at_peak']:.5f} | {fmt(r['post_peak'], '.3f')} ({post_label}) | "
                f"{r['final_strain']:.5f} | {r['rotation']:.3g} ({r['rotation_p99']:.1e}) | "
                f"{r['slip']:.3f} ({r['slip_p99']:.1e}) | {error} | "
                f"{r['energy_error']:.1e} | {r['wall']:.1f} |")
        s, g = pair["small"], pair["large"]
        lines.append(
            f"| {name} | large − small | | {difference(s['peak'], g['peak'])} | "
            f"{difference(s['strain_at_peak'], g['strain_at_peak'])} | "
            f"{difference(s['post_peak'], g['post_peak'])} | | "
            f"{difference(s['rotation'], g['rotation'])} | "
            f"{difference(s['slip'], g['slip'])} | | | ×{g['wall'] / s['wall']:.2f} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/figures", type=Path)
    parser.add_argument("--tpb-cell-size", default=4.0, type=float,
                        help="cell size of the TPB beam (mm); the preset's is 3")
    arguments = parser.parse_args()
    specs = {"C2": preset("C2"),
             f"TPB ({arguments.tpb_cell_size:g} mm cells)":
                 preset("TPB").with_values({"geometry.cell_size_mm": arguments.tpb_cell_size})}
    rows = {}
    for name, spec in specs.items():
        rows[name] = {}
        for kinematics in ("small", "large"):
            rows[name][kinematics] = run(spec, kinematics)
            r = rows[name][kinematics]
            print(f"{name} {kinematics}: peak {r['peak']:.3f}, rotation {r['rotation']:.2e}, "
                  f"slip/cell {r['slip']:.3f}, {r['wall']:.1f} s", flush=True)
    text = (f"Small against large kinematics (`python scripts/kinematics_study.py "
            f"--tpb-cell-size {arguments.tpb_cell_size:g}`, explicit method, seed of the "
            f"preset). Columns: docs/SOLVER.md, \"Large displacements\".\n\n" + table(rows))
    print(text)
    arguments.out.mkdir(parents=True, exist_ok=True)
    (arguments.out / "kinematics.md").write_text(text + "\n")
    numbers = {name: {kinematics: {key: value for key, value in r.items()
                                   if key not in ("spec", "network", "final")}
                      for kinematics, r in pair.items()} for name, pair in rows.items()}
    (arguments.out / "kinematics.json").write_text(json.dumps(numbers, indent=1) + "\n")


if __name__ == "__main__":
    main()
