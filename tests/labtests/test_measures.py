"""The lab tests' measures of issue 33: the bending test's fracture energy from the springs'
dissipation and the damping's share, both volumetric strains and their reversals, the
biaxial test's "no peak" and plate friction, and the presets' labels (their hashes are
what they were)."""

from __future__ import annotations

import numpy as np
import pytest

from mesocrete import analysis, preset, preset_names
from mesocrete.labtests import REGISTRY, biaxial, compression, setup_of
from mesocrete.spec import SpecimenSpec
from mesocrete.studies.lab_suite import SuiteRun, suite_specs

#: The presets' spec hashes of 0.7.0, before their descriptions were reworded: a label is
#: not physics (a changed hash would be a new archive key for the same run).
PRESET_HASHES = {
    "C1": "debdf1da01717fea1eb3d864201e1386fc2eddf7ae5f85d7af8d93e5c25af758",
    "C2": "badad5bc0d36775bff176ee06479a7c0969dd9d565521163964a298625a2e68b",
    "C3": "ac43e720aff176ebf317fe9f54c6ed337cd6f67aa87701caa5515c1f6f9f59e9",
    "C4": "fe105331b03f1968ea19b370fff0c07495d084e60fc4dbce652de6af23aa1aa6",
    "C5": "ce00b59bba65b88fbd247c95621c2173d6e253131309c34530402997546aba7a",
    "DT": "1b67f6612d52ea1515e284f3f4bcd0a5ab9ee0335f80528b2be9de299fced1b8",
    "BR": "d178e1a5a286080ff4a516fc2dfb3f931d412244137e498596c1bebd52e4a740",
    "TPB": "1dca2f2fc0070697dea2d77d35b272e2fe6cb8ca89b6123fa2c196299bfd4246",
    "BX": "36855bbdab0bf56b09d4244da71ca56408ad8a9f5c29b8f5c71020227488cc37",
    "BX05": "a9526e0bc6e9364941dffb6aadb73246341d273fedabc1684cc32327303851e8",
    "HSC": "20301c1b80f54868fe18f1acea170a5404db13ed1c3fb41b4458638ac5f45157",
}


#: What each preset changed in 0.9.0 besides the default law: the biaxial plates'
#: friction.
CHANGED_IN_0_9 = {"BX": {"plates.friction_coefficient": 0.1},
                  "BX05": {"plates.friction_coefficient": 0.1}}
#: ... and in 0.10.0 the method 'auto' resolves to (an auto spec hashes as that method):
#: rate for tension and splitting, where it had been explicit.
CHANGED_IN_0_10 = {"DT": {"solver.method": "explicit"}, "BR": {"solver.method": "explicit"}}
#: ... and in 0.13.0: rate for biaxial compression between frictionless plates (the
#: presets since 0.9.0; back at μ 0.1 above, 'auto' gives them the explicit method again)
CHANGED_IN_0_13 = {"BX": {"solver.method": "explicit"}, "BX05": {"solver.method": "explicit"}}


def test_preset_hashes_are_unchanged_by_the_reworded_labels_and_the_new_default_law():
    # the paper's specimens state the paper's law: their hashes are those of 0.7.0
    # the others, back on the paper's law and their 0.8.0 settings (and method), hash
    # as then
    def as_before(name):
        spec = preset(name)
        if spec.materials.model != "paper":
            spec = spec.with_values({"materials.model": "paper",
                                     **CHANGED_IN_0_9.get(name, {}),
                                     **CHANGED_IN_0_10.get(name, {}),
                                     **CHANGED_IN_0_13.get(name, {})})
        return spec.spec_hash()

    assert {name: as_before(name) for name in PRESET_HASHES} == PRESET_HASHES
    assert set(PRESET_HASHES) == set(preset_names())
    for name in ("C1", "C2", "C3", "C4", "C5"):
        assert preset(name).materials.model == "paper"
        assert preset(name).spec_hash() == PRESET_HASHES[name]
    assert {preset(name).materials.model for name in ("DT", "BR", "TPB", "BX", "BX05",
                                                        "HSC")} == {"fracture"}


def test_the_labels_say_what_the_presets_are():
    from mesocrete.presets import preset_description
    from mesocrete.spec import Geometry
    beam = preset_description("TPB")
    assert "S/d = 3" in beam and "not its 840 mm beam" in beam
    assert "ASTM" not in preset_description("BR") and "D/12" in preset_description("BR")
    assert "ASTM" not in Geometry.model_fields["bearing_width_mm"].description
    assert "RILEM" not in Geometry.model_fields["span_mm"].description


# --- peak or no peak (analysis.peak_found, the biaxial results) -----------------------

def _curve(stress, **columns) -> dict:
    stress = np.asarray(stress, dtype=float)
    return {"strain": np.linspace(1e-4, 1e-4 * len(stress), len(stress)), "stress_mpa": stress,
            **{name: np.asarray(value, dtype=float) for name, value in columns.items()}}


def test_the_peak_fraction_is_the_stop_rule_s():
    from mesocrete.mechanics.stop_rule import PEAK_CONFIRM_FRACTION
    assert analysis.PEAK_FOUND_FRACTION == PEAK_CONFIRM_FRACTION


@pytest.mark.parametrize("stress, found", [
    ([10, 30, 40, 45, 46, 46.2, 46.3, 46.2, 46.25], False),    # a plateau
    ([10, 20, 30, 40, 50], False),                              # still rising
    ([10, 30, 49, 48.9, 46.1, 46.0], False),                    # softens 6 %: no peak yet
    ([10, 30, 49, 48, 40, 30], True),                           # softens past 10 %
    ([10, 30, 49, 44.0, 49.5, 49.6], False),                    # a dip before the largest
    ([], False),
])
def test_a_peak_is_found_only_where_the_stress_falls_10_percent_after_it(stress, found):
    assert analysis.peak_found(_curve(stress)) is found


def _biaxial_spec(**changes) -> SpecimenSpec:
    spec = SpecimenSpec.model_validate({"geometry": {"width_mm": 30.0, "height_mm": 30.0},
                                        "loading": {"test": "biaxial"}})
    return spec.with_values(changes) if changes else spec


def test_a_biaxial_plateau_reports_no_peak_and_its_largest_stress():
    spec = _biaxial_spec()
    plateau = _curve([10, 30, 40, 45, 46, 46.2, 46.3, 46.2], lateral_stress_mpa=[10, 30, 40, 45, 46, 46.2, 46.3, 46.2])
    s = biaxial.results(spec, plateau, 32.0)
    assert s["biaxial_peak_found"] is False and s["biaxial_peak_strength_ratio"] is None
    assert s["biaxial_strength_ratio"] == pytest.approx(46.3 / 32.0)   # unchanged meaning
    assert s["plate_friction_coefficient"] == 0.1
    peaked = _curve([10, 30, 46.3, 40, 30], lateral_stress_mpa=[10, 30, 46.3, 40, 30])
    s = biaxial.results(spec, peaked, 32.0)
    assert s["biaxial_peak_found"] is True
    assert s["biaxial_peak_strength_ratio"] == s["biaxial_strength_ratio"] == pytest.approx(46.3 / 32.0)
    assert set(s) == {r.key for r in REGISTRY["biaxial"].result_rows}


def test_the_kupfer_row_says_no_peak_instead_of_a_ratio():
    spec = _biaxial_spec()
    plateau = _curve([10, 30, 40, 45, 46, 46.2, 46.3, 46.2], lateral_stress_mpa=[0] * 8)
    summary = {**biaxial.results(spec, plateau, 32.0), "warnings": []}
    [row] = biaxial.validation({"biaxial": SuiteRun("biaxial", spec, summary, plateau)}, "biaxial")
    assert row["model"] is None and row["ratio"] is None and row["reference"] == 1.16
    assert "no peak by strain" in row["note"] and "largest stress 1.45 × uniaxial" in row["note"]
    assert "μ = 0.1" in row["note"]


def test_the_biaxial_comparison_runs_at_zero_plate_friction_by_a_field():
    """plates.friction_coefficient is a spec field: the biaxial presets (the Kupfer
    comparison) state μ = 0, reference run included; any other value is a new spec."""
    for name, spec in suite_specs({}, ["biaxial", "biaxial-0.5"]).items():
        assert {p.friction for p in setup_of(spec).plates} == {0.0}
        reference = REGISTRY["biaxial"].reference(spec)
        assert {p.friction for p in setup_of(reference).plates} == {0.0}
    rough = suite_specs({}, ["biaxial"], {"plates.friction_coefficient": 0.1})["biaxial"]
    assert rough.spec_hash() != preset("BX").spec_hash()
    assert {p.friction for p in setup_of(rough).plates} == {0.1}
    assert {p.friction for p in setup_of(REGISTRY["biaxial"].reference(rough)).plates} == {0.1}


# --- the volumetric strains --------------------------------------------------------------

def test_the_cylinder_reversal_never_comes_after_the_area_strain_s():
    """argmin(f − ε/2) ≤ argmin(f − ε) over rows of growing strain ε, for any lateral
    strain f: random lateral-strain paths, dilating ones and not."""
    rng = np.random.default_rng(33)
    for _ in range(300):
        n = int(rng.integers(5, 80))
        strain = np.cumsum(rng.uniform(1e-5, 1e-4, n))
        lateral = np.cumsum(rng.uniform(0.0, 1.0, n) ** rng.uniform(0.2, 4.0) * 2e-4
                            * rng.uniform(0, 1.5, n)) * rng.uniform(0.2, 1.0)
        stress = rng.uniform(1, 30, n)
        curve = {"strain": strain, "stress_mpa": stress, "volumetric_strain": lateral - strain,
                 "volumetric_strain_cylinder": 2.0 * lateral - strain}
        area = analysis.volumetric_reversal(curve)
        cylinder = analysis.volumetric_reversal(curve, "volumetric_strain_cylinder")
        assert cylinder[1] <= area[1]


def test_the_volumetric_columns_and_views_are_declared():
    for test in ("compression", "biaxial"):
        entry = REGISTRY[test]
        assert {"volumetric_strain", "volumetric_strain_cylinder"} <= set(entry.curve_columns)
        [view] = [v for v in entry.curve_views if v["id"] == "volumetric"]
        assert {view["y"], *(e["y"] for e in view["extra"])} == {"volumetric_strain",
                                                                 "volumetric_strain_cylinder"}
    assert "volumetric_strain_cylinder" not in REGISTRY["tension"].curve_columns


# --- real runs ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def compression_run():
    from mesocrete.simulation import simulate
    return simulate(SpecimenSpec.model_validate({
        "geometry": {"width_mm": 15.0, "height_mm": 30.0, "cell_size_mm": 2.5, "seed": 3},
        "aggregates": {"enabled": False},
        "loading": {"max_strain": 0.004, "n_frames": 2, "stop_stress_fraction": 0.5},
        "solver": {"method": "explicit"}}))


def test_the_cylinder_volumetric_strain_is_its_formula_of_the_curve_s_own_columns(compression_run):
    curve, s = compression_run.curve, compression_run.summary
    assert list(curve).index("volumetric_strain_cylinder") == \
        list(curve).index("volumetric_strain") + 1
    assert np.array_equal(curve["volumetric_strain_cylinder"],
                          2.0 * curve["lateral_strain"] - curve["strain"])
    assert np.array_equal(curve["volumetric_strain"], curve["lateral_strain"] - curve["strain"])
    # both compact first (ν < ½), and the cylinder's turns no later than the area strain's
    assert curve["volumetric_strain_cylinder"][0] < 0 and curve["volumetric_strain"][0] < 0
    area = analysis.volumetric_reversal(curve)
    cylinder = analysis.volumetric_reversal(curve, "volumetric_strain_cylinder")
    assert s["volumetric_reversal_stress_ratio"] == area[0]
    assert s["volumetric_reversal_stress_ratio_cylinder"] == cylinder[0]
    assert s["volumetric_reversal_strain_cylinder"] == cylinder[1] <= area[1]
    assert 0 < s["volumetric_reversal_stress_ratio_cylinder"] <= 1
    assert set(compression.results(compression_run.spec, curve)) == {
        r.key for r in REGISTRY["compression"].result_rows}


@pytest.fixture(scope="module")
def bending_run():
    from mesocrete.simulation import simulate
    return simulate(SpecimenSpec.model_validate({
        "geometry": {"width_mm": 60.0, "height_mm": 20.0, "span_mm": 54.0, "cell_size_mm": 3.0,
                     "seed": 1},
        "aggregates": {"enabled": False},
        "loading": {"test": "bending", "max_strain": 4e-3, "stop_stress_fraction": 0.05,
                    "n_frames": 2},
        "solver": {"method": "explicit"}}))


def test_the_fracture_energy_from_dissipation_is_the_springs_dissipation_over_the_ligament(
        bending_run):
    s, curve, g = bending_run.summary, bending_run.curve, bending_run.spec.geometry
    area = g.thickness_mm * (g.height_mm - g.notch_depth_mm)
    assert s["ligament_area_mm2"] == area
    # the bending plates are frictionless or bonded: nothing slides at them
    assert curve["dissipated_plate_friction"][-1] == 0.0
    assert s["dissipated_in_specimen_n_mm"] == s["energy"]["dissipated_energy"]
    assert s["fracture_energy_dissipated_n_per_m"] == pytest.approx(
        1000.0 * s["energy"]["dissipated_energy"] / area, rel=1e-12)
    # the work of fracture is still the load-deflection area over the same ligament
    assert s["fracture_energy_n_per_m"] == pytest.approx(
        1000.0 * s["work_of_fracture_n_mm"] / area, rel=1e-12)
    share = s["damping_share_of_dissipation"]
    energy = s["energy"]
    assert 0.0 <= share <= 1.0
    assert share == pytest.approx(energy["damping_energy"]
                                  / (energy["damping_energy"] + energy["dissipated_energy"]))
    assert s["fracture_energy_dissipated_n_per_m"] > 0
    assert set(REGISTRY["bending"].results(bending_run.spec, curve)) == {
        r.key for r in REGISTRY["bending"].result_rows}
