"""`mesocrete run` writes the DESIGN §6 files with the documented summary fields."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from mesocrete.cli import main
from mesocrete.io.arrays import result_arrays

SUMMARY_FIELDS = (
    "peak_stress_mpa", "strain_at_peak", "initial_modulus_mpa", "poisson_ratio", "n_cells",
    "n_facets", "n_aggregates", "aggregate_area_fraction", "steps", "wall_time_s",
    "spring_updates_per_s", "energy_balance_error", "version", "spec_hash")


def test_run_writes_summary_curve_arrays_and_report(tmp_path, capsys):
    spec = {"name": "cli tiny",
            "geometry": {"width_mm": 20, "height_mm": 40, "cell_size_mm": 3, "seed": 2},
            "aggregates": {"grading": [{"diameter_mm": 6, "percent": 100}]},
            "loading": {"deliver": "peak", "n_frames": 5}}
    spec_path = tmp_path / "spec.json"
    spec_path.write_text(json.dumps(spec))
    out = tmp_path / "run"
    assert main(["run", str(spec_path), "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    for field in SUMMARY_FIELDS:
        assert field in summary, field
    assert summary["peak_stress_mpa"] > 1.0
    assert summary["energy_balance_error"] < 0.02
    with open(out / "curve.csv") as handle:
        rows = list(csv.reader(handle))
    stress = np.array([float(r[1]) for r in rows[1:]])
    assert rows[0][:2] == ["strain", "stress_mpa (MPa)"]
    assert stress.max() == summary["peak_stress_mpa"]
    arrays = result_arrays((out / "results.npz").read_bytes())
    assert set(arrays) >= {"mesh", "curve", "frames"}
    assert len(arrays["frames"]) >= 2
    report = (out / "report.html").read_text()
    assert "Plotly.newPlot" in report and "Compression curve" in report
    assert "Energy by mechanism" in report
    assert set(summary["dissipation"]) >= {"tension_n_mm", "shear_n_mm", "compression_n_mm",
                                           "damping_n_mm", "total_n_mm", "at_peak"}
    printed = capsys.readouterr().out
    assert "peak stress" in printed
    peak = summary["crack_pattern"]["peak"]
    assert peak["strain"] == summary["strain_at_peak"]
    assert f"cracks at the peak (strain {peak['strain']:.5f}): {peak['clusters']} separate" in printed


def test_run_rejects_an_invalid_spec_with_a_field_message(tmp_path, capsys):
    spec_path = tmp_path / "bad.json"
    spec_path.write_text(json.dumps({"geometry": {"width_mm": -5}}))
    assert main(["run", str(spec_path), "--out", str(tmp_path / "x"), "--quiet"]) == 2
    assert "geometry.width_mm" in capsys.readouterr().err


LAB_TESTS = {
    "tension": ("tensile_strength_mpa", "tensile stress (MPa)", "lateral_strain"),
    "splitting": ("splitting_strength_mpa", "splitting stress 2P", None),
    "bending": ("fracture_energy_n_per_m", "CMOD (mm)", "cmod_mm (mm)"),
    "biaxial": ("biaxial_strength_ratio", "σ1 (MPa)", "lateral_stress_mpa (MPa)"),
}


@pytest.mark.parametrize("test", list(LAB_TESTS))
def test_run_of_each_lab_test_writes_its_own_results(test, tmp_path):
    """Every test through the CLI: its own summary field, curve columns and report axes."""
    geometry = {"splitting": {"width_mm": 30},
                "bending": {"width_mm": 70, "height_mm": 20, "bearing_width_mm": 4},
                "biaxial": {"width_mm": 20, "height_mm": 20}}.get(test, {"width_mm": 15, "height_mm": 30})
    spec = {"geometry": {"cell_size_mm": 3, "seed": 1, **geometry},
            "aggregates": {"enabled": False},
            "loading": {"test": test, "deliver": "peak", "n_frames": 3}}
    spec_path = tmp_path / "spec.json"
    spec_path.write_text(json.dumps(spec))
    out = tmp_path / "run"
    assert main(["run", str(spec_path), "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    field, axis, column = LAB_TESTS[test]
    assert summary["test"] == test and summary[field] > 0
    with open(out / "curve.csv") as handle:
        header = next(csv.reader(handle))
    assert "force_n (N)" in header and "displacement_mm (mm)" in header
    if column:
        assert column in header
    report = (out / "report.html").read_text()
    assert axis in report or json.dumps(axis)[1:-1] in report   # plotly escapes non-ASCII
