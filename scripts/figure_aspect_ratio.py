"""The aspect-ratio figure of README "Against the paper" (paper §5.2): the full
stress-strain curves of C3, C4 and C5 (H/D = 2, 3, 8) at one seed, and, from seed studies
(`mesocrete study seeds --preset C3 --seeds 16 --out DIR/C3`, the same for C4 and C5), the
mean strength and strain at peak over the seeds with their standard errors.

    .venv/bin/python scripts/figure_aspect_ratio.py [--seed 0] [--studies DIR] [--out docs/figures]

Writes aspect-ratio.html (plotly from its CDN) and, where Debian's Chromium is installed,
aspect-ratio.png (a screenshot of the same figure with plotly.js inlined). About 20 s
for the three runs on the 2-core machine.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import plotly.graph_objects as go

from figure_png import save

from mesocrete import preset
from mesocrete.simulation import simulate

SPECIMENS = {"C3": ("H/D 2", "#2b5d8a"), "C4": ("H/D 3", "#c05a00"), "C5": ("H/D 8", "#3a8a3a")}


def figure(seed: int, studies: Path | None) -> go.Figure:
    fig = go.Figure()
    for name, (ratio, colour) in SPECIMENS.items():
        result = simulate(preset(name, seed=seed))
        curve = result.curve
        fig.add_trace(go.Scatter(
            x=curve["strain"], y=curve["stress_mpa"], mode="lines", line={"color": colour, "width": 2},
            name=f"{name} ({ratio}), seed {seed}: peak {result.summary['peak_stress_mpa']:.1f} MPa "
                 f"at {result.summary['strain_at_peak']:.5f}"))
        document = studies / name / "seeds.json" if studies else None
        if document and document.exists():
            stats = json.loads(document.read_text())["statistics"]
            strain, strength = stats["strain_at_peak"], stats["strength_mpa"]
            fig.add_trace(go.Scatter(
                x=[strain["mean"]], y=[strength["mean"]], mode="markers",
                marker={"color": colour, "size": 12, "symbol": "diamond", "line": {"color": "#fff", "width": 1}},
                error_x={"type": "data", "array": [strain["standard_error"]], "color": colour},
                error_y={"type": "data", "array": [strength["standard_error"]], "color": colour},
                name=f"{name}: mean peak over {strain['n']} seeds, {strength['mean']:.1f} MPa at "
                     f"{strain['mean']:.5f} (± standard error)"))
    fig.update_layout(
        width=1000, height=700, margin={"l": 70, "r": 20, "t": 50, "b": 190},
        title="Aspect ratio (paper §5.2): the strain at peak decreases as H/D grows",
        xaxis={"title": "Axial strain (−)", "exponentformat": "e"},
        yaxis={"title": "Axial stress (MPa)", "rangemode": "tozero"},
        legend={"x": 0.0, "y": -0.14, "yanchor": "top"},
        paper_bgcolor="#ffffff", plot_bgcolor="#ffffff")
    fig.update_xaxes(gridcolor="#e5e8eb")
    fig.update_yaxes(gridcolor="#e5e8eb")
    return fig


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--studies", type=Path, help="folder with C3/, C4/, C5/ seed studies")
    parser.add_argument("--out", type=Path, default=Path("docs/figures"))
    args = parser.parse_args(argv)
    fig = figure(args.seed, args.studies)
    print("wrote", ", ".join(str(p) for p in save(fig, args.out, "aspect-ratio")))


if __name__ == "__main__":
    main()
