"""The calibration figure of docs/CALIBRATION.md: C1 and C2 stress-strain curves with the
default shear constants (cohesion 1.5 f_t lost over 0.3 mm of slip) and with the former
ones (2 f_t over 0.02 mm), against the paper's peaks and the issue's target box (±10 % in
strength, ±15 % in strain at peak).

    .venv/bin/python scripts/figure_calibrations.py [--seed 0] [--out docs/figures]

Writes calibrations.html (plotly from its CDN) and, where Debian's Chromium is installed,
calibrations.png. Full runs to 0.3 × peak or the default max strain: about 8 minutes on
the 2-core machine (C1 takes most of it).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import plotly.graph_objects as go
from plotly.subplots import make_subplots

from figure_png import save

from mesocrete import preset
from mesocrete.presets import PAPER_RESULTS
from mesocrete.simulation import simulate
from mesocrete.spec import SpecimenSpec

#: name → (materials fields changed from the defaults, colour)
CALIBRATIONS = {
    "defaults (cohesion 1.5 f_t lost over 0.3 mm of slip)": ({}, "#c05a00"),
    "former defaults (cohesion 2 f_t lost over 0.02 mm of slip)": (
        {"cohesion_factor": 2.0, "shear_slip_max_mm": 0.02}, "#2b5d8a"),
}
SPECIMENS = ("C2", "C1")
STRENGTH_TOLERANCE, STRAIN_TOLERANCE = 0.10, 0.15


def _spec(name: str, seed: int, materials: dict) -> SpecimenSpec:
    data = preset(name, seed=seed).model_dump(mode="json")
    data["materials"].update(materials)
    return SpecimenSpec.model_validate(data)


def figure(seed: int) -> go.Figure:
    fig = make_subplots(rows=1, cols=len(SPECIMENS), horizontal_spacing=0.08,
                        subplot_titles=[f"{name} ({preset(name).geometry.width_mm:g} × "
                                        f"{preset(name).geometry.height_mm:g} mm), seed {seed}"
                                        for name in SPECIMENS])
    for column, name in enumerate(SPECIMENS, start=1):
        paper = PAPER_RESULTS[name]
        strength, strain = paper["peak_stress_mpa"], paper["strain_at_peak"]
        fig.add_shape(type="rect", row=1, col=column, line={"color": "#888", "dash": "dot"},
                      fillcolor="rgba(120,120,120,0.08)",
                      x0=strain * (1 - STRAIN_TOLERANCE), x1=strain * (1 + STRAIN_TOLERANCE),
                      y0=strength * (1 - STRENGTH_TOLERANCE), y1=strength * (1 + STRENGTH_TOLERANCE))
        fig.add_trace(go.Scatter(
            x=[strain], y=[strength], mode="markers", showlegend=column == 1,
            marker={"symbol": "star", "size": 14, "color": "#222"},
            name="paper's peak, with the target box (±10 % strength, ±15 % strain)"),
            row=1, col=column)
        for label, (materials, colour) in CALIBRATIONS.items():
            result = simulate(_spec(name, seed, materials))
            s, curve = result.summary, result.curve
            print(f"{name} {label}: {s['peak_stress_mpa']:.2f} MPa at {s['strain_at_peak']:.5f}, "
                  f"final {s['final_stress_mpa'] / s['peak_stress_mpa']:.2f} × peak at "
                  f"{s['final_strain']:.5f} ({s['wall_time_s']:.0f} s)", flush=True)
            fig.add_trace(go.Scatter(
                x=curve["strain"], y=curve["stress_mpa"], mode="lines", showlegend=column == 1,
                line={"color": colour, "width": 2}, legendgroup=label, name=label),
                row=1, col=column)
            fig.add_trace(go.Scatter(
                x=[s["strain_at_peak"]], y=[s["peak_stress_mpa"]], mode="markers",
                marker={"color": colour, "size": 9}, showlegend=False, legendgroup=label,
                hovertext=f"{s['peak_stress_mpa']:.2f} MPa at {s['strain_at_peak']:.5f}"),
                row=1, col=column)
        fig.update_xaxes(title_text="Axial strain (−)", exponentformat="e", row=1, col=column,
                         gridcolor="#e5e8eb")
        fig.update_yaxes(title_text="Axial stress (MPa)", rangemode="tozero", row=1, col=column,
                         gridcolor="#e5e8eb")
    fig.update_layout(
        width=1200, height=620, margin={"l": 70, "r": 20, "t": 80, "b": 130},
        title="Two calibrations of the shear constants against the paper's table",
        legend={"x": 0.0, "y": -0.16, "yanchor": "top"},
        paper_bgcolor="#ffffff", plot_bgcolor="#ffffff")
    return fig


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("docs/figures"))
    args = parser.parse_args(argv)
    fig = figure(args.seed)
    print("wrote", ", ".join(str(p) for p in save(fig, args.out, "calibrations")))


if __name__ == "__main__":
    main()
