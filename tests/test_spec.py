"""SpecimenSpec validation: clear pydantic errors for every kind of bad input."""

import json
import math

import pytest
from pydantic import ValidationError

from mesocrete import SpecimenSpec, preset
from mesocrete.presets import PAPER_SPECIMENS
from mesocrete.spec import MAX_CELLS, UnknownFieldError


def build(**sections) -> SpecimenSpec:
    return SpecimenSpec.model_validate(sections)


def error_text(**sections) -> str:
    with pytest.raises(ValidationError) as caught:
        build(**sections)
    return str(caught.value)


def test_defaults_and_presets_are_valid():
    spec = SpecimenSpec()
    assert spec.geometry.width_mm == 100 and spec.geometry.height_mm == 200
    assert spec.aggregates.area_fraction == 0.38
    assert sum(c.percent for c in spec.aggregates.grading) == pytest.approx(100)
    sizes = {name: (preset(name).geometry.width_mm, preset(name).geometry.height_mm)
             for name in PAPER_SPECIMENS}
    assert sizes == {"C1": (100, 200), "C2": (50, 100), "C3": (25, 50), "C4": (25, 75),
                     "C5": (25, 200)}


@pytest.mark.parametrize("field", ["width_mm", "height_mm", "thickness_mm", "cell_size_mm"])
@pytest.mark.parametrize("value", [0, -1.0])
def test_sizes_must_be_positive(field, value):
    text = error_text(geometry={field: value})
    # "greater than 0" (thickness) or "greater than or equal to" the smallest side or cell
    assert f"geometry.{field}" in text and "greater than" in text


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_nan_and_infinity_are_refused(value):
    text = error_text(geometry={"width_mm": value})
    assert "geometry.width_mm" in text and "finite number" in text
    assert "finite number" in error_text(aggregates={"area_fraction": value})


def test_cell_size_larger_than_the_specimen():
    text = error_text(geometry={"width_mm": 30, "height_mm": 60, "cell_size_mm": 40},
                      aggregates={"enabled": False})
    assert "cell_size_mm (40.0) is larger than the specimen's smaller side (30.0 mm)" in text


def test_cell_count_whose_cells_are_larger_than_the_specimen():
    text = error_text(geometry={"width_mm": 30, "height_mm": 2000, "cell_size_mm": None,
                                "n_cells": 4})
    assert "n_cells (4) gives cells of 122 mm, larger than the specimen's smaller side" in text
    build(geometry={"width_mm": 30, "height_mm": 2000, "cell_size_mm": None, "n_cells": 100})


def test_grading_must_sum_to_100():
    grading = [{"diameter_mm": 10, "percent": 60}, {"diameter_mm": 20, "percent": 30}]
    assert "grading percentages sum to 90, not 100" in error_text(aggregates={"grading": grading})
    # but a disabled grading is not checked
    build(aggregates={"enabled": False, "grading": grading})


def test_grading_diameters_must_be_distinct_and_not_empty():
    grading = [{"diameter_mm": 10, "percent": 50}, {"diameter_mm": 10, "percent": 50}]
    assert "distinct" in error_text(aggregates={"grading": grading})
    assert "grading is empty" in error_text(aggregates={"grading": []})


@pytest.mark.parametrize("value", [0, -0.1, 0.71, 1.0])
def test_area_fraction_outside_0_to_0_7(value):
    assert "aggregates.area_fraction" in error_text(aggregates={"area_fraction": value})


def test_area_fraction_bounds_are_inclusive_at_0_7():
    assert build(aggregates={"area_fraction": 0.7}).aggregates.area_fraction == 0.7


def test_aggregate_larger_than_the_smaller_side():
    text = error_text(geometry={"width_mm": 15, "height_mm": 50})
    assert "largest aggregate (20 mm) is larger than the specimen's smaller side (15 mm)" in text
    build(geometry={"width_mm": 15, "height_mm": 50}, aggregates={"enabled": False})


def test_more_cells_than_max_cells():
    text = error_text(geometry={"cell_size_mm": 0.1})
    assert f"the limit is {MAX_CELLS}" in text
    text = error_text(geometry={"n_cells": MAX_CELLS + 1})
    assert f"the limit is {MAX_CELLS}" in text
    assert build(geometry={"n_cells": MAX_CELLS}).geometry.estimated_cells == MAX_CELLS


def test_n_cells_overrides_cell_size():
    geometry = build(geometry={"width_mm": 50, "height_mm": 100, "n_cells": 800}).geometry
    assert geometry.mean_cell_size_mm == pytest.approx(math.sqrt(5000 / 800))
    assert geometry.estimated_cells == 800


def test_unknown_fields_are_errors():
    text = error_text(geometry={"widht_mm": 10})
    assert "geometry.widht_mm" in text and "Extra inputs are not permitted" in text


def test_seed_range():
    assert "geometry.seed" in error_text(geometry={"seed": -1})
    assert "geometry.seed" in error_text(geometry={"seed": 2**32})


def test_hash_ignores_the_name_and_follows_the_seed():
    a = preset("C2")
    b = SpecimenSpec.model_validate({**a.model_dump(), "name": "another label"})
    assert a.spec_hash() == b.spec_hash()
    assert a.with_seed(1).spec_hash() != a.spec_hash()
    assert SpecimenSpec.model_validate_json(a.canonical_json()).spec_hash() == a.spec_hash()


def test_variants_by_dotted_path_are_validated():
    base = SpecimenSpec()
    variant = base.with_values({"materials.mortar.tensile_strength_mpa": 4.0,
                                "loading.deliver": "peak"})
    assert variant.materials.mortar.tensile_strength_mpa == 4.0
    assert variant.loading.deliver == "peak"
    assert variant.value("materials.mortar.tensile_strength_mpa") == 4.0
    assert base.materials.mortar.tensile_strength_mpa == 3.48       # a copy, base unchanged
    with pytest.raises(UnknownFieldError, match="materials.mortar.strength"):
        base.with_values({"materials.mortar.strength": 4.0})
    with pytest.raises(UnknownFieldError):
        base.with_values({"materials.mortar": 4.0})                  # a section, not a field
    with pytest.raises(ValidationError, match="tensile_strength_mpa"):
        base.with_values({"materials.mortar.tensile_strength_mpa": -1.0})
    with pytest.raises(ValidationError):
        base.with_seed(-1)


# --- the lab tests (issue 15) -------------------------------------------------------------

def test_each_test_fills_its_own_defaults():
    splitting = build(loading={"test": "splitting"}, geometry={"width_mm": 120})
    assert splitting.geometry.height_mm == 120
    assert splitting.geometry.bearing_width_mm == pytest.approx(10.0)      # D/12
    bending = build(loading={"test": "bending"}, geometry={"width_mm": 400, "height_mm": 100})
    assert (bending.geometry.span_mm, bending.geometry.notch_depth_mm,
            bending.geometry.bearing_width_mm) == (300, 50, 10)
    assert build(loading={"test": "tension"}).plates.restraint == "bonded"
    assert build(loading={"test": "biaxial"}).loading.stress_ratio == 1.0
    # the defaults are explicit in the canonical JSON, so the hash follows them
    assert '"span_mm":300.0' in bending.canonical_json()


@pytest.mark.parametrize("sections, expected", [
    ({"loading": {"stress_ratio": 0.5}},
     "loading.stress_ratio is used only by the biaxial test, not by 'compression'"),
    ({"geometry": {"span_mm": 100}}, "geometry.span_mm is used only by the bending test"),
    ({"loading": {"test": "tension"}, "geometry": {"bearing_width_mm": 5}},
     "geometry.bearing_width_mm is used only by the splitting and bending tests"),
    ({"loading": {"test": "tension"}, "plates": {"restraint": "friction"}},
     "the tension test glues the specimen to its plates"),
    ({"loading": {"test": "splitting"}, "geometry": {"width_mm": 100, "height_mm": 50}},
     "height_mm must equal it or be left out (got 50)"),
    ({"loading": {"test": "bending"}, "geometry": {"width_mm": 300, "height_mm": 100}},
     "does not fit the beam length"),
    ({"loading": {"test": "bending"},
      "geometry": {"width_mm": 400, "height_mm": 100, "notch_depth_mm": 90}},
     "must leave a ligament"),
    ({"loading": {"test": "biaxial"}, "solver": {"method": "implicit"}},
     "only the explicit and rate methods support"),
    ({"loading": {"test": "shear"}}, "loading.test"),
    ({"loading": {"control": "cmod"}}, "loading.control 'cmod' is used only by the bending test"),
    ({"loading": {"test": "bending", "control": "cmod"}, "solver": {"method": "implicit"},
      "geometry": {"width_mm": 400, "height_mm": 100}}, "which only the explicit and rate methods have"),
])
def test_test_fields_are_checked(sections, expected):
    assert expected in error_text(**sections)


def test_presets_of_every_test():
    from mesocrete.presets import LAB_PRESETS, preset_names
    tests = {name: preset(name).loading.test for name in LAB_PRESETS}
    assert tests == {"DT": "tension", "BR": "splitting", "TPB": "bending", "BX": "biaxial",
                     "BX05": "biaxial"}
    assert set(LAB_PRESETS) <= set(preset_names())
    tpb = preset("TPB").geometry
    assert (tpb.height_mm, tpb.span_mm, tpb.notch_depth_mm) == (100, 300, 50)
    assert preset("BR").geometry.width_mm == 100 and preset("BX05").loading.stress_ratio == 0.5


def test_aggregate_strength_is_optional_and_leaves_the_hash_alone_when_unset():
    default = SpecimenSpec()
    assert default.materials.aggregate_fracture is False
    assert "aggregate_tensile_strength_mpa" not in default.canonical_json()
    unset = build(materials={"aggregate_tensile_strength_mpa": None,
                             "aggregate_cohesion_factor": None,
                             "aggregate_fracture_energy_n_per_m": None})
    assert unset.spec_hash() == default.spec_hash()
    strong = build(materials={"aggregate_tensile_strength_mpa": 8.0})
    assert strong.spec_hash() != default.spec_hash()
    assert SpecimenSpec.model_validate_json(strong.canonical_json()) == strong.resolved()
    # without a fracture energy of its own the aggregate keeps the mortar's: the paper
    # law's crack width, or the default law's G_F at the aggregate's own f_t
    paper = build(materials={"model": "paper", "aggregate_tensile_strength_mpa": 8.0})
    assert paper.materials.aggregate_crack_width_max_mm == paper.materials.crack_width_max_mm
    assert strong.materials.aggregate_crack_width_max_mm == pytest.approx(
        2 * strong.materials.mortar.fracture_energy_n_per_m * 1e-3 / 8.0)
    energy = build(materials={"aggregate_tensile_strength_mpa": 8.0,
                              "aggregate_fracture_energy_n_per_m": 100.0})
    assert energy.materials.aggregate_crack_width_max_mm == pytest.approx(2 * 0.1 / 8.0)


@pytest.mark.parametrize("field", ["aggregate_fracture_energy_n_per_m",
                                   "aggregate_cohesion_factor"])
def test_aggregate_constants_need_the_aggregate_strength(field):
    text = error_text(materials={field: 2.0})
    assert f"materials.{field} needs materials.aggregate_tensile_strength_mpa" in text
    assert "without a strength the aggregates are elastic and never crack" in text


def test_aggregate_crack_width_from_the_fracture_energy_is_bounded():
    text = error_text(materials={"aggregate_tensile_strength_mpa": 1.0,
                                 "aggregate_fracture_energy_n_per_m": 1000.0})
    assert "gives a crack width w_max = 2·G_F/f_t of 2 mm, above the 1 mm limit" in text
    assert "greater than 0" in error_text(materials={"aggregate_tensile_strength_mpa": 0})


def test_the_hsc_preset():
    from mesocrete.presets import preset_names
    hsc = preset("HSC")
    assert "HSC" in preset_names() and hsc.loading.test == "compression"
    m = hsc.materials
    assert m.aggregate_fracture
    # cracks can cross aggregates: the stone is no stronger than the mortar
    assert m.aggregate_tensile_strength_mpa <= m.mortar.tensile_strength_mpa
    assert m.aggregate_elastic_modulus_mpa > m.mortar.elastic_modulus_mpa
    assert m.interface_strength_factor == 0.8


def test_the_material_model_is_fracture_by_default_or_paper_or_coupled():
    default = SpecimenSpec()
    assert default.materials.model == "fracture"
    # the default law's w_max dissipates the mortar's G_F, the interface's its share of it
    m = default.materials
    f_t, g_f = m.mortar.tensile_strength_mpa, m.mortar.fracture_energy_n_per_m
    assert 0.5 * f_t * m.fracture.crack_width_for(g_f, f_t) * 1e3 == pytest.approx(g_f)
    # the paper's specimens state the paper's law; their hash is what it was before the
    # default changed (the paper law's canonical JSON leaves the fracture-only fields out)
    assert preset("C2").materials.model == "paper"
    paper = build(materials={"model": "paper"})
    stated = json.loads(paper.canonical_json())["materials"]
    assert "fracture" not in stated and "fracture_energy_n_per_m" not in stated["mortar"]
    assert paper.spec_hash() == build(materials={
        "model": "paper", "mortar": {"fracture_energy_n_per_m": 60.0},
        "fracture": {"compressive_strength_ratio": 9.0}}).spec_hash()
    # the default law's hash states its own constants
    assert default.spec_hash() != build(materials={
        "mortar": {"fracture_energy_n_per_m": 60.0}}).spec_hash()
    assert default.spec_hash() != paper.spec_hash()
    assert SpecimenSpec.model_validate_json(default.canonical_json()) == default.resolved()
    coupled = SpecimenSpec.model_validate({"materials": {"model": "coupled"}})
    assert coupled.materials.coupled.shear_strength_ratio > 0
    # the coupled law's w_max dissipates its G_t in linear softening: G = ½·f_t·w_max
    law = coupled.materials.coupled
    f_t = coupled.materials.mortar.tensile_strength_mpa
    assert 0.5 * f_t * law.crack_width_for(f_t) * 1e3 == pytest.approx(law.fracture_energy_n_per_m)
    with pytest.raises(ValidationError, match="materials.model"):
        SpecimenSpec.model_validate({"materials": {"model": "ldpm"}})
    with pytest.raises(ValidationError, match="shear_strength_ratio"):
        SpecimenSpec.model_validate({"materials": {"coupled": {"shear_strength_ratio": 0}}})


def test_compressive_softening_cap_is_optional_and_refuses_a_snap_back():
    default = build(materials={"model": "coupled"})
    assert default.materials.coupled.compressive_softening_ratio is None
    assert "compressive_softening_ratio" not in default.canonical_json()
    capped = build(materials={"model": "coupled",
                              "coupled": {"compressive_softening_ratio": 3.0}})
    assert capped.spec_hash() != build(materials={"model": "coupled"}).spec_hash()
    assert SpecimenSpec.model_validate_json(capped.canonical_json()) == capped.resolved()
    # r ≤ 1 would fall faster than the spring unloads: refused with the field's name
    with pytest.raises(ValidationError, match="compressive_softening_ratio"):
        build(materials={"model": "coupled", "coupled": {"compressive_softening_ratio": 1.0}})


# --- solver.method 'auto': the method the speed-versus-error study recommends -------------

def test_auto_method_is_implicit_for_the_modulus_rate_for_strengths_explicit_otherwise():
    assert SpecimenSpec().solver.method == "auto"
    for deliver, method in (("modulus", "implicit"), ("peak", "rate"), ("full", "rate")):
        assert build(loading={"deliver": deliver}).solution_method == method, deliver
    for lab, method in (("DT", "rate"), ("BR", "rate"), ("BX", "rate"),  # tension,
                        ("TPB", "explicit")):            # splitting, biaxial; bending
        assert preset(lab).with_deliver("full").solution_method == method, lab
        assert preset(lab).with_deliver("peak").solution_method == method, lab
    # biaxial only between frictionless plates (the presets'): with friction the rate
    # method's analysis sticks the corners and runs slowly
    assert preset("BX").with_values({"plates.friction_coefficient": 0.1}).solution_method \
        == "explicit"
    for lab in ("DT", "BR", "TPB"):
        assert preset(lab).with_deliver("modulus").solution_method == "implicit", lab
    # where the implicit method does not apply, a modulus is explicit
    no_implicit = [preset("BX").with_deliver("modulus"),
                   preset("TPB").with_values({"loading.control": "cmod",
                                              "loading.deliver": "modulus"}),
                   build(loading={"deliver": "modulus"}, solver={"kinematics": "large"})]
    assert [s.solution_method for s in no_implicit] == ["explicit"] * 3
    # large compression specimens and large kinematics are rate too
    assert build(geometry={"n_cells": 50_000}, loading={"deliver": "peak"}).solution_method \
        == "rate"
    assert build(solver={"kinematics": "large"}).solution_method == "rate"
    # a stated method is the method
    assert build(loading={"deliver": "modulus"},
                 solver={"method": "explicit"}).solution_method == "explicit"
    assert build(loading={"deliver": "full"},
                 solver={"method": "implicit"}).solution_method == "implicit"
    assert preset("TPB").with_values({"solver.method": "rate"}).solution_method == "rate"


def test_auto_method_hashes_as_the_method_it_resolves_to():
    for deliver in ("modulus", "peak", "full"):
        auto = build(loading={"deliver": deliver})
        stated = build(loading={"deliver": deliver}, solver={"method": auto.solution_method})
        other = build(loading={"deliver": deliver}, solver={
            "method": "explicit" if auto.solution_method == "implicit" else "implicit"})
        assert auto.canonical_json() == stated.canonical_json()
        assert auto.spec_hash() == stated.spec_hash() != other.spec_hash()
        assert f'"method":"{auto.solution_method}"' in auto.canonical_json()
        parsed = SpecimenSpec.model_validate_json(auto.canonical_json())
        assert parsed == auto.resolved() == stated.resolved()
    # a 'peak' or 'full' spec now hashes as the rate method stated: a new key, never a
    # stale archive hit for a result the explicit method gave
    assert '"method":"rate"' in preset("C2").canonical_json()
    # the rate method's own settings are left out at their defaults (hash-neutral)
    assert "rate_speed" not in preset("C2").canonical_json()
    assert preset("C2").with_values({"solver.rate_speed": 0.2}).spec_hash() \
        != preset("C2").spec_hash()


@pytest.mark.parametrize("geometry", [
    {"cell_size_mm": 2.2e-311},                      # its square underflows to 0
    {"width_mm": 1e-300, "cell_size_mm": 1e-301},    # a bearing of D/12 would be 0
    {"width_mm": 10_000, "height_mm": 10_000, "cell_size_mm": 0.01},   # 10^12 cells
])
def test_sizes_no_arithmetic_can_hold_are_refused_by_rule(geometry):
    """The schemathesis contract found a subnormal cell size crashing the cell count
    (a 500); each such size is a 422 that names its rule."""
    with pytest.raises(ValidationError) as refused:
        SpecimenSpec.model_validate({"geometry": geometry})
    message = str(refused.value)
    assert "greater than or equal to" in message or "cells requested" in message
