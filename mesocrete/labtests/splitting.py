"""Splitting (Brazilian): a disc of diameter D = width_mm between two bearing strips of
width w (default D/12: this model's choice, not a standard's strip width; ASTM C496's
plywood strips are about 25 mm wide whatever the cylinder), the bottom one fixed, the top
one pushed down; stress 2R/(π·D·t), strain c/D."""

from __future__ import annotations

import math

from .. import analysis
from .base import (DOWN, ROLE_DRIVEN, ROLE_FIXED, Default, LabTest, PlateRule, Result, Setup,
                   SuiteEntry, plates_of, stress_strain_view, validation_row)

#: fib Model Code 2010: f_ct = 0.9·f_ct,sp (eq. 5.1-4).
MC2010_SPLITTING_FACTOR = 0.9


PLATES = (PlateRule("bottom strip", "strip-bottom", ROLE_FIXED, "round", strip=(0.5, 0.0),
                    half_plane=-1),
          PlateRule("top strip", "strip-top", ROLE_DRIVEN, "round", drive=DOWN,
                    strip=(0.5, 0.0), half_plane=1))


def setup(spec) -> Setup:
    g = spec.geometry
    return Setup("splitting", plates_of(spec, PLATES),
                 0.5 * math.pi * g.width_mm * g.thickness_mm, g.width_mm,
                 notes={"bearing_width_mm": g.bearing_width_mm})


def check(spec) -> None:
    g = spec.geometry
    if g.width_mm != g.height_mm:
        raise ValueError(f"the splitting test loads a disc of diameter "
                         f"geometry.width_mm ({g.width_mm:g} mm): height_mm must "
                         f"equal it or be left out (got {g.height_mm:g})")
    if g.bearing_width_mm >= 0.5 * g.width_mm:
        raise ValueError(f"geometry.bearing_width_mm ({g.bearing_width_mm:g} mm) "
                         f"must be below half the diameter ({g.width_mm:g} mm)")


def results(spec, curve: dict, reference_strength: float | None = None) -> dict:
    return {"splitting_strength_mpa": analysis.peak(curve)[0],
            "bearing_width_mm": spec.geometry.bearing_width_mm}



def validation(runs, name: str) -> list[dict]:
    run = runs[name]
    f_sp = run.summary["splitting_strength_mpa"]
    rows = [validation_row("0.9 × splitting strength (MPa)", MC2010_SPLITTING_FACTOR * f_sp,
                           run.spec.materials.mortar.tensile_strength_mpa,
                           "fib MC2010: f_ct = 0.9 f_ct,sp, against the input f_t")]
    if "tension" in runs:
        rows.append(validation_row("0.9 × splitting / direct tension (-)",
                                   MC2010_SPLITTING_FACTOR * f_sp
                                   / runs["tension"].summary["tensile_strength_mpa"], 1.0,
                                   "fib MC2010: f_ct = 0.9 f_ct,sp, against the model's own f_ct"))
    return rows


TEST = LabTest(
    name="splitting", label="splitting (Brazilian disc)", title="Splitting (Brazilian)",
    description="a disc of diameter width_mm between two bearing strips, the bottom one "
                "fixed, the top one pushed down",
    setup=setup, plates=PLATES, results=results,
    result_rows=(Result("splitting_strength_mpa", "Splitting tensile strength 2P/(πDt)", "MPa"),
                 Result("bearing_width_mm", "Bearing strip width", "mm")),
    headline=("splitting_strength_mpa", "splitting strength (MPa)"),
    printed=(("splitting_strength_mpa", "splitting strength 2P/(πDt) (MPa)"),),
    report_axes=("displacement_mm", "strip displacement (mm)", "stress_mpa",
                 "splitting stress 2P/(πDt) (MPa)"),
    suite=(SuiteEntry("splitting", "BR", "splitting (Brazilian disc)"),),
    curve_views=(stress_strain_view(title="Splitting stress–strain curve",
                                    xTitle="Nominal strain δ/D (−)",
                                    yTitle="Splitting stress 2P/(πDt) (MPa)", name="2P/(πDt)"),),
    fields=("geometry.bearing_width_mm",),
    field_labels={"geometry.width_mm": "Diameter D", "geometry.height_mm": "Height (= diameter)"},
    defaults=(Default("geometry.height_mm", source="geometry.width_mm", absent_only=True,
                      tied=True),
              Default("geometry.bearing_width_mm", source="geometry.width_mm", divisor=12.0)),
    check=check, shape="disc",
    # the rate method's strength is the unbiased reference's to 0.03 % in 3x fewer steps
    # (docs/notes/2026-12-24-rate-speed-0.10.md)
    auto_rate=True,
    validation=validation,
)
