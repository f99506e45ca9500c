"""Output of the convergence study: printed table, CSV, JSON, plotly HTML figure, and the
markdown used by docs/BENCHMARKS.md."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from . import metrics
from .convergence import StudyResult, own_error

#: Columns of the CSV (and JSON rows), in order.
CSV_COLUMNS = (
    "label", "factor", "reference", "status", "cell_size_mm", "strain_increment", "tolerance",
    "time_step_safety", "n_cells", "n_springs", "steps", "spring_updates", "n_increments",
    "unconverged_increments", "energy_balance_error", "wall_time_s", "mesh_time_s",
    "setup_time_s", "solve_time_s", "rate_updates_per_s", "updates_modulus", "updates_peak",
    "updates_full", "time_modulus_s", "time_peak_s", "time_full_s", "measured_time_modulus_s",
    "measured_time_peak_s", "measured_time_full_s", "initial_modulus_mpa", "peak_stress_mpa",
    "strain_at_peak", "modulus_error", "strength_error", "peak_strain_error", "curve_error",
    "modulus_error_vs_solver", "strength_error_vs_solver", "curve_error_vs_solver",
    "modulus_error_vs_mesh", "strength_error_vs_mesh", "peak_strain_error_vs_mesh",
    "curve_error_vs_mesh", "message")

FACTOR_NAMES = {"": "default / reference", "cell_size": "cell size",
                "strain_increment": "load increment", "tolerance": "relaxation tolerance",
                "time_step_safety": "time-step safety", "verification": "combined (verification)",
                "relaxed": "reference, one factor relaxed", "method": "other method"}
FACTOR_COLORS = {"": "#111111", "cell_size": "#1f77b4", "strain_increment": "#ff7f0e",
                 "tolerance": "#2ca02c", "time_step_safety": "#9467bd",
                 "verification": "#d62728", "relaxed": "#8c564b", "method": "#e377c2"}
QUESTION_TITLES = {"modulus": "modulus: initial-modulus error vs time to the modulus",
                   "peak": "peak: strength error vs time to the peak",
                   "full": "full: curve L2 error vs time of the full run"}


def _percent(value) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "—"
    return f"{100 * value:.2f}"


def text_table(result: StudyResult) -> str:
    header = ("run", "cells", "Mupd", "wall s", "t_mod s", "t_peak s", "t_full s", "E MPa", "σpk MPa",
              "εpk", "ΔE %", "Δσpk %", "Δεpk %", "Δcurve %", "ref", "unconv")
    lines = []
    for r in result.rows:
        if r["status"] != "ok":
            lines.append((r["label"], "failed: " + r["message"][:80]))
            continue
        lines.append((r["label"], str(r["n_cells"]), f"{r['spring_updates'] / 1e6:.0f}",
                      f"{r['wall_time_s']:.1f}", f"{r['time_modulus_s']:.2f}",
                      f"{r['time_peak_s']:.1f}", f"{r['time_full_s']:.1f}",
                      f"{r['initial_modulus_mpa']:.0f}",
                      f"{r['peak_stress_mpa']:.3f}", f"{r['strain_at_peak']:.5f}",
                      _percent(r.get("modulus_error")), _percent(r.get("strength_error")),
                      _percent(r.get("peak_strain_error")), _percent(r.get("curve_error")),
                      r.get("reference", "").replace(" reference", ""),
                      str(r["unconverged_increments"])))
    widths = [max(len(h), *(len(line[i]) for line in lines if len(line) == len(header)))
              for i, h in enumerate(header)]
    out = ["  ".join(h.rjust(w) if i else h.ljust(w) for i, (h, w) in enumerate(zip(header, widths)))]
    out.append("-" * len(out[0]))
    for line in lines:
        if len(line) != len(header):
            out.append(f"{line[0].ljust(widths[0])}  {line[1]}")
        else:
            out.append("  ".join(c.rjust(w) if i else c.ljust(w)
                                 for i, (c, w) in enumerate(zip(line, widths))))
    return "\n".join(out)


def recommendation_lines(result: StudyResult) -> list[str]:
    lines = []
    for question, rec in result.recommendations.items():
        s = rec["settings"]
        if not rec["found"]:
            lines.append(f"{question:>7}: {rec['statement']}; {rec['cell_size']}")
            continue
        lines.append(
            f"{question:>7}: run '{rec['run']}': method {s['method']}, "
            f"strain_increment {s['strain_increment']:.3g}, "
            f"tolerance {s['tolerance']:.3g}, time_step_safety {s['time_step_safety']:.3g} — "
            f"{metrics.QUESTION_METRIC[question]} {100 * rec['error']:.2f} % in "
            f"{rec['time_s']:.3g} s (default: {100 * rec['default_error']:.2f} % in "
            f"{rec['default_time_s']:.3g} s: {rec['speedup_vs_default']:.2f}× the speed); "
            f"{rec['cell_size']}")
    return lines


def print_report(result: StudyResult, file=None) -> None:
    print(text_table(result), file=file)
    print("Mupd: million spring updates; wall: measured; t_mod/t_peak/t_full: setup + work "
          "up to that question at the study's median rate "
          f"({result.machine.get('rate_updates_per_s', float('nan')) / 1e6:.2f} M updates/s); "
          "Δ: relative error against the run's reference (solver or mesh)", file=file)
    print("\nPareto front (fastest first):", file=file)
    for question, labels in result.pareto.items():
        print(f"  {question:>7}: {' → '.join(labels)}", file=file)
    print(f"\nRecommended settings (< {100 * metrics.ERROR_TARGET:g} % error at least time):",
          file=file)
    for line in recommendation_lines(result):
        print("  " + line, file=file)
    print("\nMesh-resolution dependence (default solver settings, coarse → fine):", file=file)
    for line in result.mesh_dependence["statement"]:
        print("  " + line, file=file)
    print(f"  ({result.mesh_dependence['note']})", file=file)


def _plain(value):
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items() if not k.startswith("_")}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_csv(result: StudyResult, path: Path) -> None:
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(CSV_COLUMNS)
        for r in result.rows:
            writer.writerow(["" if r.get(c) is None else r.get(c) for c in CSV_COLUMNS])


def to_dict(result: StudyResult) -> dict:
    return _plain({
        "spec": result.grid.base.model_dump(mode="json"),
        "quick": result.grid.quick,
        "error_target": metrics.ERROR_TARGET,
        "rows": result.rows,
        "curves": {r["label"]: {"strain": np.asarray(r["_curve"]["strain"]).tolist(),
                                "stress_mpa": np.asarray(r["_curve"]["stress_mpa"]).tolist()}
                   for r in result.rows if r["status"] == "ok"},
        "pareto": result.pareto,
        "recommendations": result.recommendations,
        "mesh_dependence": result.mesh_dependence,
        "machine": result.machine,
        "wall_time_s": result.wall_time_s,
    })


def from_dict(data: dict) -> StudyResult:
    """A StudyResult back from convergence.json (to redraw or tabulate a stored study;
    the curves keep strain and stress only)."""
    from ..spec import SpecimenSpec
    from .grid import convergence_grid

    grid = convergence_grid(SpecimenSpec.model_validate(data["spec"]), quick=data["quick"])
    rows = []
    for row in data["rows"]:
        row = {k: (float("nan") if v is None and k.endswith("_error") else v)
               for k, v in row.items()}
        curve = data["curves"].get(row["label"])
        if curve is not None:
            row["_curve"] = {k: np.asarray(v) for k, v in curve.items()}
        rows.append(row)
    return StudyResult(grid=grid, rows=rows, recommendations=data["recommendations"],
                       mesh_dependence=data["mesh_dependence"], pareto=data["pareto"],
                       machine=data.get("machine", {}), wall_time_s=data.get("wall_time_s", 0.0))


#: Errors below this are drawn at it (log axes; a reference has error 0).
ERROR_FLOOR = 1e-5


def figure(result: StudyResult):
    """Three panels (modulus / peak / full): error against time for every run, the
    Pareto front as a line, the target as a dashed line, the recommendation circled."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    figure = make_subplots(rows=1, cols=3, subplot_titles=[QUESTION_TITLES[q] for q in metrics.QUESTIONS],
                           horizontal_spacing=0.07)
    symbols = {"": "star", "cell_size": "square", "strain_increment": "circle",
               "tolerance": "diamond", "time_step_safety": "triangle-up",
               "verification": "x", "relaxed": "star-open", "method": "hexagon"}
    colors = FACTOR_COLORS
    rows = [r for r in result.rows if r["status"] == "ok"]
    for column, question in enumerate(metrics.QUESTIONS, start=1):
        time_key = f"time_{question}_s"
        for factor in symbols:
            chosen = [r for r in rows if r["factor"] == factor]
            if not chosen:
                continue
            figure.add_trace(go.Scatter(
                x=[r[time_key] for r in chosen],
                y=[max(own_error(r, question), ERROR_FLOOR) for r in chosen],
                mode="markers", name=FACTOR_NAMES[factor], legendgroup=factor,
                showlegend=column == 1,
                marker={"symbol": symbols[factor], "size": 10, "color": colors[factor]},
                text=[f"{r['label']} (vs {r.get('reference', '')})" for r in chosen],
                hovertemplate="%{text}<br>%{x:.2f} s, error %{y:.2%}<extra></extra>"),
                row=1, col=column)
        front = [next(r for r in rows if r["label"] == label) for label in result.pareto[question]]
        figure.add_trace(go.Scatter(
            x=[r[time_key] for r in front], y=[max(own_error(r, question), ERROR_FLOOR) for r in front],
            mode="lines", name="Pareto front", legendgroup="pareto", showlegend=column == 1,
            line={"color": "rgba(214,39,40,0.6)", "width": 3}, hoverinfo="skip"), row=1, col=column)
        best = next(r for r in rows if r["label"] == result.recommendations[question]["run"])
        figure.add_trace(go.Scatter(
            x=[best[time_key]], y=[max(own_error(best, question), ERROR_FLOOR)], mode="markers",
            name="recommended", legendgroup="recommended", showlegend=column == 1,
            marker={"symbol": "circle-open", "size": 22, "color": "#d62728", "line": {"width": 3}},
            hoverinfo="skip"), row=1, col=column)
        figure.add_hline(y=metrics.ERROR_TARGET, line_dash="dash", line_color="#888",
                         row=1, col=column)
        figure.update_xaxes(type="log", title_text="time (s): work at the study's median rate",
                            row=1, col=column)
        figure.update_yaxes(type="log", title_text="relative error" if column == 1 else None,
                            row=1, col=column)
    name = result.grid.base.name or "specimen"
    g = result.grid.base.geometry
    figure.update_layout(
        title=f"Speed against error: {name} ({g.width_mm:g} × {g.height_mm:g} mm, "
              f"{g.mean_cell_size_mm:g} mm cells); dashed: {100 * metrics.ERROR_TARGET:g} % "
              f"target; errors below {ERROR_FLOOR:g} drawn at it",
        height=520, width=1500, template="plotly_white",
        legend={"orientation": "h", "y": -0.18})
    return figure


def write_outputs(result: StudyResult, directory: str | Path,
                  include_plotlyjs: bool | str = True) -> dict[str, Path]:
    """convergence.csv, .json, .html (plotly), .svg (static) and .txt."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths = {name: directory / f"convergence.{name}" for name in ("csv", "json", "html", "svg", "txt")}
    paths["svg"].write_text(svg_figure(result))
    write_csv(result, paths["csv"])
    paths["json"].write_text(json.dumps(to_dict(result), indent=1, allow_nan=False))
    figure(result).write_html(paths["html"], include_plotlyjs=include_plotlyjs, full_html=True)
    import io
    buffer = io.StringIO()
    print_report(result, file=buffer)
    paths["txt"].write_text(buffer.getvalue())
    return paths


def markdown(result: StudyResult) -> str:
    """The study as markdown tables (docs/BENCHMARKS.md)."""
    out = ["| run | reference | cells | spring updates (M) | wall s (measured) | t modulus s "
           "| t peak s | t full s | E MPa | strength MPa | strain at peak | ΔE % | Δstrength % "
           "| Δε_peak % | Δcurve % | unconverged |",
           "|" + "---|" * 16]
    for r in result.rows:
        if r["status"] != "ok":
            out.append(f"| {r['label']} | failed: {r['message']} |" + " |" * 14)
            continue
        out.append(
            f"| {r['label']} | {r.get('reference', '').replace(' reference', '')} | {r['n_cells']} "
            f"| {r['spring_updates'] / 1e6:.0f} | {r['wall_time_s']:.1f} "
            f"| {r['time_modulus_s']:.2f} | {r['time_peak_s']:.1f} | {r['time_full_s']:.1f} "
            f"| {r['initial_modulus_mpa']:.0f} | {r['peak_stress_mpa']:.3f} "
            f"| {r['strain_at_peak']:.5f} | {_percent(r.get('modulus_error'))} "
            f"| {_percent(r.get('strength_error'))} | {_percent(r.get('peak_strain_error'))} "
            f"| {_percent(r.get('curve_error'))} | {r['unconverged_increments']} |")
    return "\n".join(out)


def svg_figure(result: StudyResult, width: int = 1200, height: int = 400) -> str:
    """The figure of `figure` as a dependency-free SVG (for docs: plotly's static export
    needs kaleido, which is not installed). Log-log panels, Pareto front, target line."""
    colors = FACTOR_COLORS
    rows = [r for r in result.rows if r["status"] == "ok"]
    panel_w, top, bottom, left = width / 3, 40, 60, 60
    plot_w, plot_h = panel_w - left - 20, height - top - bottom
    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height + 45}" '
             f'font-family="sans-serif" font-size="11">',
             '<rect width="100%" height="100%" fill="white"/>']

    def log_range(values):
        lo, hi = math.log10(min(values)), math.log10(max(values))
        pad = 0.08 * (hi - lo or 1)
        return math.floor((lo - pad) * 2) / 2, math.ceil((hi + pad) * 2) / 2

    for k, question in enumerate(metrics.QUESTIONS):
        x0 = k * panel_w + left
        times = [r[f"time_{question}_s"] for r in rows]
        errors = [max(own_error(r, question), ERROR_FLOOR) for r in rows]
        tx, ty = log_range(times), log_range(errors + [metrics.ERROR_TARGET])

        def X(v):
            return x0 + (math.log10(v) - tx[0]) / (tx[1] - tx[0]) * plot_w

        def Y(v):
            return top + plot_h - (math.log10(v) - ty[0]) / (ty[1] - ty[0]) * plot_h

        parts.append(f'<rect x="{x0:.1f}" y="{top}" width="{plot_w:.1f}" height="{plot_h}" '
                     'fill="none" stroke="#999"/>')
        parts.append(f'<text x="{x0 + plot_w / 2:.1f}" y="{top - 10}" text-anchor="middle" '
                     f'font-weight="bold">{QUESTION_TITLES[question].split(":")[0]}: '
                     f'{metrics.QUESTION_METRIC[question].replace("_", " ")}</text>')
        for e in range(math.ceil(tx[0]), math.floor(tx[1]) + 1):
            parts.append(f'<line x1="{X(10**e):.1f}" y1="{top}" x2="{X(10**e):.1f}" '
                         f'y2="{top + plot_h}" stroke="#eee"/>'
                         f'<text x="{X(10**e):.1f}" y="{top + plot_h + 14}" '
                         f'text-anchor="middle">{10**e:g}</text>')
        for e in range(math.ceil(ty[0]), math.floor(ty[1]) + 1):
            parts.append(f'<line x1="{x0:.1f}" y1="{Y(10**e):.1f}" x2="{x0 + plot_w:.1f}" '
                         f'y2="{Y(10**e):.1f}" stroke="#eee"/>'
                         f'<text x="{x0 - 4:.1f}" y="{Y(10**e) + 4:.1f}" '
                         f'text-anchor="end">{10**e:g}</text>')
        parts.append(f'<text x="{x0 + plot_w / 2:.1f}" y="{top + plot_h + 30}" '
                     'text-anchor="middle">time (s)</text>')
        parts.append(f'<line x1="{x0:.1f}" y1="{Y(metrics.ERROR_TARGET):.1f}" '
                     f'x2="{x0 + plot_w:.1f}" y2="{Y(metrics.ERROR_TARGET):.1f}" '
                     'stroke="#888" stroke-dasharray="5,4"/>')
        by_label = {r["label"]: r for r in rows}
        front = [by_label[label] for label in result.pareto[question]]
        points = " ".join(f"{X(r[f'time_{question}_s']):.1f},"
                          f"{Y(max(own_error(r, question), ERROR_FLOOR)):.1f}" for r in front)
        parts.append(f'<polyline points="{points}" fill="none" stroke="#d62728" '
                     'stroke-opacity="0.6" stroke-width="3"/>')
        for r in rows:
            x, y = X(r[f"time_{question}_s"]), Y(max(own_error(r, question), ERROR_FLOOR))
            parts.append(f'<circle cx="{x:.1f}" cy="{y:.1f}" r="4.5" '
                         f'fill="{colors.get(r["factor"], "#555")}"><title>{r["label"]}</title></circle>')
        rec = result.recommendations[question]
        if rec["found"]:
            r = by_label[rec["run"]]
            parts.append(f'<circle cx="{X(r[f"time_{question}_s"]):.1f}" '
                         f'cy="{Y(max(own_error(r, question), ERROR_FLOOR)):.1f}" r="10" '
                         'fill="none" stroke="#d62728" stroke-width="2"/>')
    legend_x = left
    for factor, color in colors.items():
        if not any(r["factor"] == factor for r in rows):
            continue
        parts.append(f'<circle cx="{legend_x}" cy="{height + 10}" r="5" fill="{color}"/>'
                     f'<text x="{legend_x + 9}" y="{height + 14}">{FACTOR_NAMES[factor]}</text>')
        legend_x += 40 + 7 * len(FACTOR_NAMES[factor])
    parts.append(f'<text x="{left}" y="{height + 34}">red line: Pareto front; ring: '
                 f'recommended; dashed: {100 * metrics.ERROR_TARGET:g} % target; errors below '
                 f'{ERROR_FLOOR:g} drawn at it</text>')
    parts.append("</svg>")
    return "\n".join(parts)
