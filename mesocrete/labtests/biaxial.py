"""Biaxial compression: plates on all four sides with the spec's restraint; bottom and
left fixed, top pushed down, right pushed left by a servo force σ2·H·t that holds
σ2 = stress_ratio·σ1 (default 1); stress R/(W·t), strain c/H. Its headline result is the
largest stress over the uniaxial strength of the same specimen (same mesh), run to its
peak; that is a strength ratio only where the curve has a peak (its stress falls below
analysis.PEAK_FOUND_FRACTION of its largest value after it): `biaxial_peak_found` says
whether it has, and `biaxial_peak_strength_ratio` is the ratio there, None ("no peak")
where the curve plateaus or still rises at loading.max_strain.

The plates' friction is the spec's plates.friction_coefficient (default 0.1, on all four
plates); Kupfer et al. loaded through brush platens, near frictionless: their comparison
at μ = 0 is `--set plates.friction_coefficient=0` (the uniaxial reference run has the
same plates). The volumetric strains are the compression test's formulas
(mechanics/result.py): the plane specimen's lateral − axial, and 2·lateral − axial."""

from __future__ import annotations

from .. import analysis
from .base import (DOWN, ROLE_DRIVEN, ROLE_FIXED, ROLE_SERVO, Default, LabTest, PlateRule,
                   Result, Setup, SuiteEntry, plates_of, stress_strain_view, validation_row,
                   volumetric_view)

#: Kupfer, Hilsdorf & Rüsch (1969): biaxial / uniaxial compressive strength.
KUPFER_RATIOS = {0.5: 1.25, 1.0: 1.16}


PLATES = (PlateRule("bottom", "plate-bottom", ROLE_FIXED, "bottom"),
          PlateRule("top", "plate-top", ROLE_DRIVEN, "top", drive=DOWN),
          PlateRule("left", "plate-left", ROLE_FIXED, "left"),
          PlateRule("right", "plate-right", ROLE_SERVO, "right", drive=(-1.0, 0.0, 0.0)))


def setup(spec) -> Setup:
    g = spec.geometry
    # σ2·H·t = ratio·σ1·H·t = ratio·(R/(W·t))·H·t
    return Setup("biaxial", plates_of(spec, PLATES), g.width_mm * g.thickness_mm, g.height_mm,
                 servo_ratio=spec.loading.stress_ratio * g.height_mm / g.width_mm)


def reference(spec):
    """The same specimen (same mesh) in uniaxial compression, to its peak."""
    return spec.with_values({"loading.test": "compression", "loading.stress_ratio": None,
                             "loading.deliver": "peak"})


def results(spec, curve: dict, reference_strength: float | None = None) -> dict:
    peak_stress, _, peak_index = analysis.peak(curve)
    uniaxial = reference_strength
    achieved = (float(curve["lateral_stress_mpa"][peak_index] / peak_stress)
                if peak_index >= 0 and peak_stress else None)
    largest = peak_stress / uniaxial if uniaxial > 0 else None
    found = analysis.peak_found(curve)
    return {"uniaxial_strength_mpa": uniaxial,
            "biaxial_strength_ratio": largest,
            "stress_ratio_at_peak": achieved,
            "stress_ratio": spec.loading.stress_ratio,
            "biaxial_peak_found": found,
            "biaxial_peak_strength_ratio": largest if found else None,
            "plate_friction_coefficient": (spec.plates.friction_coefficient
                                           if spec.plates.restraint == "friction" else None)}


def sliding_plates(spec) -> bool:
    """Whether 'auto' runs this spec by the rate method: between frictionless plates,
    where its elastic analysis lets them slide as the run does (stiffness.
    first_load_stiffness). BX: the slow-ramp reference's largest stress to 0.001 % (the
    explicit preset's to 0.37 %) in 0.58× the preset's steps, no point flagged, halving
    the speed moves it 0.001 %. Plates with friction stick at the corners in that
    analysis, which then cracks early and sets a slow speed: on a small square at μ 0.1,
    5.7× the explicit method's steps (docs/notes/2026-12-24-frictionless-contacts.md)."""
    plates = spec.plates
    return plates.restraint == "friction" and plates.friction_coefficient == 0.0


def validation(runs, name: str) -> list[dict]:
    run = runs[name]
    s, ratio = run.summary, run.spec.loading.stress_ratio
    plates = run.spec.plates
    note = (f"uniaxial {s['uniaxial_strength_mpa']:.1f} MPa; plates "
            + (f"μ = {plates.friction_coefficient:g}" if plates.restraint == "friction"
               else "bonded")
            + " (Kupfer's brush platens: near 0)")
    found = s.get("biaxial_peak_found")
    if found is None:   # a summary of before the flag: the solver's warning
        found = not any("before the peak" in w for w in s.get("warnings", []))
    largest = s.get("biaxial_strength_ratio")
    if not found:
        note += (f"; no peak by strain {run.spec.loading.max_strain:g} (the stress stays "
                 f"above {analysis.PEAK_FOUND_FRACTION:g} × its largest)")
        if largest is not None:
            note += f": largest stress {largest:.3g} × uniaxial"
    return [validation_row(f"biaxial strength, σ2/σ1 = {ratio:g} (× uniaxial)",
                           largest if found else None,
                           KUPFER_RATIOS.get(ratio), "Kupfer et al. 1969", note)]


#: The volumetric strains against the axial strain, the area strain first (the cylinder's
#: formula does not describe a plate).
VOLUMETRIC_VIEW = volumetric_view("volumetric_strain",
                                  cylinder_name="cylinder formula ε_ax + 2ε_lat")


TEST = LabTest(
    name="biaxial", label="biaxial compression", title="Biaxial compression",
    description="a square specimen between plates on all four sides, the lateral stress "
                "held at stress_ratio × the axial stress",
    setup=setup, plates=PLATES, results=results,
    auto_rate=sliding_plates,
    result_rows=(Result("stress_ratio", "Stress ratio σ2/σ1 (spec)", "−"),
                 Result("stress_ratio_at_peak", "Stress ratio σ2/σ1 at peak", "−"),
                 Result("uniaxial_strength_mpa", "Uniaxial strength of the same specimen", "MPa"),
                 Result("biaxial_strength_ratio", "Largest stress / uniaxial strength", "−"),
                 Result("biaxial_peak_found", "Peak found (stress fell 10 % after it)", ""),
                 Result("biaxial_peak_strength_ratio",
                        "Biaxial / uniaxial strength (only where a peak was found)", "−"),
                 Result("plate_friction_coefficient", "Plate friction μ", "−")),
    headline=("biaxial_strength_ratio", "largest stress / uniaxial strength (-)"),
    printed=(("biaxial_strength_ratio", "largest stress / uniaxial strength"),
             ("biaxial_peak_strength_ratio", "biaxial / uniaxial strength at a peak"),
             ("uniaxial_strength_mpa", "uniaxial strength of the same specimen (MPa)")),
    report_axes=("strain", "axial strain (−)", "stress_mpa", "σ1 (MPa)"),
    report_extra=(("lateral_stress_mpa", "σ2"),),
    suite=(SuiteEntry("biaxial", "BX", "biaxial compression, σ2/σ1 = 1"),
           SuiteEntry("biaxial-0.5", "BX05", "biaxial compression, σ2/σ1 = 0.5")),
    curve_views=(stress_strain_view(title="Stress–strain curve", xTitle="Axial strain (−)",
                                    yTitle="Compressive stress (MPa)", name="σ1 (axial)",
                                    extra=[{"y": "lateral_stress_mpa", "name": "σ2 (lateral)"}]),
                 VOLUMETRIC_VIEW),
    fields=("loading.stress_ratio",),
    defaults=(Default("loading.stress_ratio", value=1.0),),
    curve_columns=("lateral_strain", "volumetric_strain", "volumetric_strain_cylinder",
                   "lateral_stress_mpa"),
    implicit_refusal=("the biaxial test holds its lateral stress with a stress-controlled "
                      "plate, which only the explicit and rate methods support: use "
                      "solver.method 'rate' or 'explicit'"),
    reference=reference,
    validation=validation,
)
