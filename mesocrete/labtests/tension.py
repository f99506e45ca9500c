"""Direct tension: the specimen glued to its plates (elastic contacts that carry
tension), the bottom one fixed, the top one pulled up; stress R/(W·t), strain c/H."""

from __future__ import annotations

from .. import analysis
from .base import (UP, ROLE_DRIVEN, ROLE_FIXED, Default, LabTest, PlateRule, Requirement, Result,
                   Setup, SuiteEntry, plates_of, stress_strain_view, validation_row)


PLATES = (PlateRule("bottom", "plate-bottom", ROLE_FIXED, "bottom", contact="elastic"),
          PlateRule("top", "plate-top", ROLE_DRIVEN, "top", contact="elastic", drive=UP))


def setup(spec) -> Setup:
    g = spec.geometry
    return Setup("tension", plates_of(spec, PLATES), g.width_mm * g.thickness_mm, g.height_mm)


def results(spec, curve: dict, reference_strength: float | None = None) -> dict:
    return {"tensile_strength_mpa": analysis.peak(curve)[0]}



def validation(runs, name: str) -> list[dict]:
    run = runs[name]
    return [validation_row("direct tension strength (MPa)", run.summary["tensile_strength_mpa"],
                           run.spec.materials.mortar.tensile_strength_mpa,
                           "input f_t of the mortar springs")]


TEST = LabTest(
    name="tension", label="direct tension", title="Direct tension",
    description="direct tension, the specimen glued to a fixed bottom plate and a top "
                "plate pulled up",
    setup=setup, plates=PLATES, results=results,
    result_rows=(Result("tensile_strength_mpa", "Tensile strength", "MPa"),),
    headline=("tensile_strength_mpa", "tensile strength (MPa)"),
    printed=(("tensile_strength_mpa", "tensile strength (MPa)"),),
    report_axes=("displacement_mm", "elongation (mm)", "stress_mpa", "tensile stress (MPa)"),
    suite=(SuiteEntry("tension", "DT", "direct tension"),),
    curve_views=(stress_strain_view(title="Stress–strain curve", xTitle="Axial strain (−)",
                                    yTitle="Tensile stress σ = F/(W·t) (MPa)", name="σ"),),
    defaults=(Default("plates.restraint", value="bonded", absent_only=True),),
    requirements=(Requirement("plates.restraint", "bonded",
                              "the tension test glues the specimen to its plates: "
                              "plates.restraint must be 'bonded' (its default there)"),),
    curve_columns=("lateral_strain",),
    # the rate method's strength is the unbiased reference's to 0.3 % in 8x fewer steps
    # (docs/notes/2026-12-24-rate-speed-0.10.md)
    auto_rate=True,
    validation=validation,
)
