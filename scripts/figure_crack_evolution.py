"""The README's first figure: one preset run (C2 by default) as four panels — the mesh
with its aggregates, the cracks at the peak, the cracks at the end, and the stress-strain
curve with the paper's peak. The panels are those of the run's report.html
(mesocrete.io.report), side by side.

    .venv/bin/python scripts/figure_crack_evolution.py [--preset C2] [--seed 0] [--out docs]

Writes c2-crack-evolution.html and, where Debian's Chromium is installed,
c2-crack-evolution.png. One full run: about a minute for C2 on the 2-core machine.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import plotly.graph_objects as go
from plotly.subplots import make_subplots

from figure_png import save

from mesocrete import preset
from mesocrete.io.report import crack_figure, mesh_figure
from mesocrete.mechanics.result import peak_frame
from mesocrete.presets import PAPER_RESULTS
from mesocrete.simulation import simulate


def figure(name: str, seed: int) -> go.Figure:
    result = simulate(preset(name, seed=seed))
    s, curve, mesh = result.summary, result.curve, result.mesh
    peak = peak_frame(result.frames)
    last = result.frames[-1]
    fig = make_subplots(
        rows=1, cols=4, column_widths=[0.18, 0.18, 0.18, 0.46], horizontal_spacing=0.04,
        subplot_titles=["Mesh (aggregates dark)",
                        f"Cracks at the peak, {s['peak_stress_mpa']:.1f} MPa",
                        f"Cracks at the end, ε = {last.strain:.4f}", "Stress-strain"])
    panels = [mesh_figure(result), crack_figure(result, peak, "peak"),
              crack_figure(result, last, "end")]
    for column, panel in enumerate(panels, start=1):
        for trace in panel.data:
            fig.add_trace(trace.update(showlegend=False), row=1, col=column)
        fig.update_xaxes(range=[-1, mesh.width + 1], showticklabels=False, row=1, col=column)
        fig.update_yaxes(range=[-1, mesh.height + 1], showticklabels=False, row=1, col=column,
                         scaleanchor=f"x{column if column > 1 else ''}")
    fig.add_trace(go.Scatter(x=curve["strain"], y=curve["stress_mpa"], mode="lines",
                             line={"color": "#2b5d8a", "width": 2}, name=f"{name}, seed {seed}"),
                  row=1, col=4)
    if name in PAPER_RESULTS:
        paper = PAPER_RESULTS[name]
        fig.add_trace(go.Scatter(x=[paper["strain_at_peak"]], y=[paper["peak_stress_mpa"]],
                                 mode="markers", marker={"symbol": "star", "size": 13, "color": "#222"},
                                 name=f"paper {name}"), row=1, col=4)
    fig.update_xaxes(title_text="strain (−)", row=1, col=4, gridcolor="#e5e8eb")
    fig.update_yaxes(title_text="stress (MPa)", rangemode="tozero", row=1, col=4,
                     gridcolor="#e5e8eb")
    fig.update_layout(width=1400, height=540, margin={"l": 20, "r": 20, "t": 50, "b": 50},
                      legend={"x": 0.93, "y": 0.98}, paper_bgcolor="#ffffff",
                      plot_bgcolor="#ffffff")
    return fig


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="C2")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("docs"))
    args = parser.parse_args(argv)
    fig = figure(args.preset.upper(), args.seed)
    stem = f"{args.preset.lower()}-crack-evolution"
    print("wrote", ", ".join(str(p) for p in save(fig, args.out, stem)))


if __name__ == "__main__":
    main()
