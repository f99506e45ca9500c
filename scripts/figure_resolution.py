"""How a preset's strength and strain at peak move with the cell size, with the
mesh-to-mesh scatter measured rather than mixed in: at each cell size a seed study (each
seed is another tessellation and aggregate layout), each run to its peak.

    .venv/bin/python scripts/figure_resolution.py [--preset C2] [--cell-sizes 4,2.8,2,1.4,1]
                         [--seeds 3] [--set PATH=VALUE ...] [--scale PATH ...] [--label NAME]
                         [--compare LABEL[=NAME] ...] [--out docs/figures]

Writes, LABEL being the preset unless given: resolution-LABEL.json (every run; resumable:
a run recorded there by this version with the same --set and --scale is not run again,
one recorded otherwise is replaced), resolution-LABEL.md
(mean ± standard error per cell size, against the paper's figures where no --set changes
the preset) and resolution-LABEL.html/.png (scripts/figure_png.py). C2 with the
defaults: about 4 minutes on the 2-core machine; with --seeds 5 and 0.7 and 0.5 mm
added (docs/CALIBRATION.md) about 45, most of it at 0.5 mm.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import plotly.graph_objects as go
from plotly.subplots import make_subplots

from figure_png import save

import mesocrete
from mesocrete.cli import parse_assignments
from mesocrete.presets import PAPER_RESULTS, preset
from mesocrete.simulation import simulate
from mesocrete.studies.seeds import describe

QUANTITIES = (("peak_stress_mpa", "strength (MPa)"), ("strain_at_peak", "strain at peak"))
#: Dissipation terms whose share of the energy dissipated up to the peak is tabled.
MECHANISMS = ("tension", "shear", "compression", "damping")


def _share(run: dict, mechanism: str) -> float:
    dissipated = run["dissipation_at_peak"]
    return dissipated[f"{mechanism}_n_mm"] / dissipated["total_n_mm"]


def run_all(name: str, cell_sizes: list[float], seeds: int, record: Path,
            values: dict, scaled: list[str]) -> list[dict]:
    """Run what `record` lacks; `scaled`: spec fields set to their value in the spec
    (the preset with `values`) × cell size / its cell size."""
    runs = json.loads(record.read_text()) if record.exists() else []
    done = {(r["cell_size_mm"], r["seed"]) for r in runs
            if (r["version"], r["set"], r["scaled"]) == (mesocrete.__version__, values, scaled)}
    base = preset(name).with_values(values)
    for size in cell_sizes:
        ratio = size / base.geometry.mean_cell_size_mm
        sized = base.with_values({**{f: float(base.value(f)) * ratio for f in scaled},
                                  "geometry.cell_size_mm": size, "loading.deliver": "peak"})
        for seed in range(seeds):
            if (size, seed) in done:
                continue
            runs = [r for r in runs if (r["cell_size_mm"], r["seed"]) != (size, seed)]
            s = simulate(sized.with_seed(seed)).summary
            runs.append({"cell_size_mm": size, "seed": seed, "n_cells": s["n_cells"],
                         "peak_stress_mpa": s["peak_stress_mpa"],
                         "strain_at_peak": s["strain_at_peak"],
                         "initial_modulus_mpa": s["initial_modulus_mpa"],
                         "aggregate_area_fraction": s["aggregate_area_fraction"],
                         "dissipation_at_peak": s["dissipation"]["at_peak"],
                         "unconverged_increments": s["unconverged_increments"],
                         "method": s["method"], "steps": s["steps"],
                         "wall_time_s": s["wall_time_s"], "version": s["version"],
                         "set": values, "scaled": scaled})
            print(json.dumps(runs[-1]), flush=True)
            record.write_text(json.dumps(runs, indent=1))
    return runs


def statistics(runs: list[dict], cell_sizes: list[float]) -> list[dict]:
    """Per cell size (coarse to fine): cells and describe() of each quantity."""
    rows = []
    for size in cell_sizes:
        at = [r for r in runs if r["cell_size_mm"] == size]
        if at:
            rows.append({
                "cell_size_mm": size,
                **{q: describe([r[q] for r in at]) for q in
                   ("peak_stress_mpa", "strain_at_peak", "initial_modulus_mpa")},
                **{q: describe([r[q] for r in at])["mean"] for q in
                   ("n_cells", "aggregate_area_fraction")},
                **{f"{m}_share": describe([_share(r, m) for r in at])["mean"] for m in MECHANISMS}})
    return rows


def _sizes(runs: list[dict]) -> list[float]:
    return sorted({r["cell_size_mm"] for r in runs}, reverse=True)


def table(paper: dict, rows: list[dict]) -> str:
    lines = ["| cell size (mm) | cells | aggregate area | seeds | strength (MPa) | ± s.e. | / paper | "
             "strain at peak | ± s.e. | / paper | initial E (MPa) | dissipated to the peak: "
             "tension / shear / compression / damping |",
             "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    for row in rows:
        f, e, m = row["peak_stress_mpa"], row["strain_at_peak"], row["initial_modulus_mpa"]

        def error(s, digits):
            return "—" if s["standard_error"] is None else f"{s['standard_error']:.{digits}f}"

        def ratio(s, key):
            return f"{s['mean'] / paper[key]:.3f}" if key in paper else "—"

        lines.append(f"| {row['cell_size_mm']:g} | {row['n_cells']:.0f} | "
                     f"{row['aggregate_area_fraction']:.1%} | {f['n']} | "
                     f"{f['mean']:.2f} | {error(f, 2)} | {ratio(f, 'peak_stress_mpa')} | "
                     f"{e['mean']:.5f} | {error(e, 5)} | {ratio(e, 'strain_at_peak')} | "
                     f"{m['mean']:.0f} | "
                     + " / ".join(f"{row[f'{k}_share']:.0%}" for k in MECHANISMS) + " |")
    return "\n".join(lines)


def figure(name: str, paper: dict, runs: list[dict], rows: list[dict],
           others: dict[str, list[dict]]) -> go.Figure:
    """Each seed's run and the means over seeds per cell size; `others`: more studies'
    means (label -> rows), drawn for comparison."""
    fig = make_subplots(rows=1, cols=2, horizontal_spacing=0.1,
                        subplot_titles=[label[0].upper() + label[1:] for _, label in QUANTITIES])
    series = [(name, rows, "#2b5d8a")] + [(label, other, colour) for (label, other), colour
                                          in zip(others.items(), ("#3a8a3a", "#8a3a8a"))]
    cells = [r["n_cells"] for r in runs]
    padded = [math.log10(min(cells) / 1.6), math.log10(max(cells) * 1.3)]  # the end labels fit
    for column, (key, label) in enumerate(QUANTITIES, start=1):
        fig.add_trace(go.Scatter(
            x=cells, y=[r[key] for r in runs], mode="markers",
            marker={"color": "#9aa5b1", "size": 7}, name=f"{name}, one seed",
            showlegend=column == 1,
            hovertext=[f"{r['cell_size_mm']:g} mm, seed {r['seed']}" for r in runs]),
            row=1, col=column)
        for series_name, means, colour in series:
            fig.add_trace(go.Scatter(
                x=[r["n_cells"] for r in means], y=[r[key]["mean"] for r in means],
                mode="lines+markers+text", line={"color": colour, "width": 2}, marker={"size": 10},
                text=[f"{r['cell_size_mm']:g} mm" for r in means], textposition="top left",
                textfont={"size": 10, "color": colour},
                error_y={"type": "data", "array": [r[key]["standard_error"] or 0 for r in means]},
                name=f"{series_name}: mean over {means[0][key]['n']} seeds ± standard error",
                showlegend=column == 1), row=1, col=column)
        if key in paper:
            fig.add_hline(y=paper[key], line={"color": "#c05a00", "dash": "dash"}, row=1, col=column,
                          annotation_text=f"paper {paper[key]}", annotation_position="bottom right")
        fig.update_xaxes(type="log", title="cells (log scale; finer to the right)", row=1, col=column,
                         range=padded, gridcolor="#e5e8eb")
        fig.update_yaxes(title=label, row=1, col=column, gridcolor="#e5e8eb")
    fig.update_layout(
        width=1100, height=540, margin={"l": 70, "r": 20, "t": 80, "b": 90},
        title=f"{name}: strength and strain at peak against the resolution (mesocrete "
              f"{mesocrete.__version__})",
        legend={"orientation": "h", "x": 0, "y": -0.2},
        paper_bgcolor="#ffffff", plot_bgcolor="#ffffff")
    return fig


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="C2")
    parser.add_argument("--cell-sizes", default="4,2.8,2,1.4,1")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--set", action="append", metavar="PATH=VALUE",
                        help="a spec field for every run, e.g. aggregates.enabled=false")
    parser.add_argument("--scale", action="append", default=[], metavar="PATH",
                        help="a length of the spec made proportional to the cell size (its "
                             "value at the preset's cell size), e.g. materials.crack_width_max_mm")
    parser.add_argument("--label", help="output name: resolution-LABEL (default the preset)")
    parser.add_argument("--compare", action="append", default=[], metavar="LABEL[=NAME]",
                        help="also draw the means of resolution-LABEL.json (already run), "
                             "named NAME in the legend")
    parser.add_argument("--out", type=Path, default=Path("docs/figures"))
    args = parser.parse_args(argv)
    cell_sizes = [float(v) for v in args.cell_sizes.split(",")]
    args.out.mkdir(parents=True, exist_ok=True)
    stem = f"resolution-{args.label or args.preset}"
    runs = run_all(args.preset, cell_sizes, args.seeds, args.out / f"{stem}.json",
                   parse_assignments(args.set), args.scale)
    rows = statistics(runs, _sizes(runs))
    others = {}
    for compared in args.compare:
        label, _, legend = compared.partition("=")
        theirs = json.loads((args.out / f"resolution-{label}.json").read_text())
        others[legend or label] = statistics(theirs, _sizes(theirs))
    paper = {} if args.set or args.scale else PAPER_RESULTS.get(args.preset, {})
    text = table(paper, rows)
    print(text)
    (args.out / f"{stem}.md").write_text(text + "\n")
    written = save(figure(args.label or args.preset, paper, runs, rows, others), args.out, stem)
    print("wrote", ", ".join(str(p) for p in written))


if __name__ == "__main__":
    main()
