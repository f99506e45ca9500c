"""Errors against a reference: truncation where the solver stops, the curve L2 norm."""

from __future__ import annotations

import numpy as np
import pytest

from mesocrete.mechanics.stop_rule import QuestionClock
from mesocrete.simulation import simulate
from mesocrete.spec import SpecimenSpec
from mesocrete.studies import metrics

#: One method stated for every delivery ('auto' would solve the 'modulus' run implicitly).
TINY = {"geometry": {"width_mm": 8.0, "height_mm": 16.0, "cell_size_mm": 2.0, "seed": 1},
        "aggregates": {"enabled": False}, "loading": {"n_frames": 0},
        "solver": {"method": "explicit"}}


def _spec(deliver: str) -> SpecimenSpec:
    return SpecimenSpec.model_validate({**TINY, "loading": {**TINY["loading"], "deliver": deliver}})


@pytest.fixture(scope="module")
def runs():
    return {d: simulate(_spec(d)) for d in ("modulus", "peak", "full")}


@pytest.mark.parametrize("deliver", ["modulus", "peak"])
def test_truncated_full_curve_is_the_shorter_run(runs, deliver):
    """The solver's path does not depend on what is delivered: cutting the full curve
    where a 'peak' / 'modulus' run stops gives exactly that run's curve and steps."""
    full, short = runs["full"].curve, runs[deliver].curve
    cut = metrics.truncate(full, deliver, _spec("full").loading.max_strain)
    assert len(cut["strain"]) == len(short["strain"]) < len(full["strain"])
    for name in ("strain", "stress_mpa", "iterations"):
        np.testing.assert_array_equal(cut[name], short[name])
    fraction = metrics.step_fraction(full, deliver, 0.01)
    assert fraction * runs["full"].summary["steps"] == pytest.approx(runs[deliver].summary["steps"])


def test_quantities_match_the_summaries(runs):
    q = metrics.quantities(runs["full"].curve, 0.01)
    assert q["peak_stress_mpa"] == runs["peak"].summary["peak_stress_mpa"]
    assert q["strain_at_peak"] == runs["peak"].summary["strain_at_peak"]
    assert q["initial_modulus_mpa"] == pytest.approx(runs["modulus"].summary["initial_modulus_mpa"])


def _curve(strain, stress):
    return {"strain": np.asarray(strain, float), "stress_mpa": np.asarray(stress, float)}


def test_curve_error_is_zero_for_the_same_curve_and_scales_with_a_shift():
    strain = np.linspace(1e-4, 3e-3, 30)
    stress = 30 * np.sin(np.pi * strain / 3.2e-3)
    reference = _curve(strain, stress)
    assert metrics.curve_error(reference, reference) == 0.0
    # a constant offset of 1 % of the peak everywhere (but at the origin) → about 1 %
    shifted = _curve(strain, stress + 0.01 * stress.max())
    assert metrics.curve_error(shifted, reference) == pytest.approx(0.01, rel=0.05)
    # a proportional change of 3 %: rms(σ)/σ_peak × 3 %
    scaled = _curve(strain, 1.03 * stress)
    grid = np.linspace(0, strain[-1], 2000)
    rms = np.sqrt(np.trapezoid(np.interp(grid, np.r_[0, strain], np.r_[0, stress])**2, grid) / strain[-1])
    assert metrics.curve_error(scaled, reference) == pytest.approx(0.03 * rms / stress.max(), rel=0.01)


def test_curve_error_uses_the_shorter_curve():
    strain = np.linspace(1e-4, 3e-3, 30)
    reference = _curve(strain, 1e4 * strain)
    # the same line, stopped early, then something else beyond the reference's end
    short = _curve(strain[:10], 1e4 * strain[:10])
    assert metrics.curve_error(short, reference) == pytest.approx(0.0, abs=1e-12)
    longer = _curve(np.r_[strain, 4e-3], np.r_[1e4 * strain, 0.0])
    assert metrics.curve_error(longer, reference) == pytest.approx(0.0, abs=1e-12)


def test_errors_are_relative():
    strain = np.linspace(1e-4, 3e-3, 30)
    stress = 30 * np.sin(np.pi * strain / 3.2e-3)
    iterations = np.ones(30)
    reference = {**_curve(strain, stress), "iterations": iterations}
    other = {**_curve(strain, 1.05 * stress), "iterations": iterations}
    e = metrics.errors(other, reference, 0.01)
    assert e["strength_error"] == pytest.approx(0.05)
    assert e["modulus_error"] == pytest.approx(0.05)
    assert e["peak_strain_error"] == 0.0


def test_unknown_question():
    with pytest.raises(ValueError, match="deliver"):
        metrics.stop_row(_curve([1e-4], [1.0]), "energy", 0.01)


def test_the_run_clocks_each_question_at_the_row_a_shorter_run_stops_at(runs):
    """stop_rule.QuestionClock fed the full curve, with each row's index as its time,
    lands on metrics.stop_row for every question: the study's time per question is taken
    where the shorter run would really have stopped."""
    full = runs["full"].curve
    loading = _spec("full").loading
    clock = QuestionClock(loading)
    for i, (strain, stress) in enumerate(zip(full["strain"], full["stress_mpa"])):
        clock.add(float(strain), float(stress), float(i))
    rows = clock.finish(float(len(full["strain"]) - 1))
    assert rows == {q: metrics.stop_row(full, q, loading.max_strain) for q in metrics.QUESTIONS}
    assert rows["modulus"] < rows["peak"] < rows["full"]


@pytest.mark.parametrize("deliver", ["modulus", "peak", "full"])
def test_a_run_reports_the_time_of_each_question_it_answers(runs, deliver):
    summary = runs[deliver].summary
    clock = summary["solve_time_by_question_s"]
    answered = metrics.QUESTIONS[: metrics.QUESTIONS.index(deliver) + 1]
    assert tuple(clock) == answered
    times = [clock[q] for q in answered]
    assert 0 < times[0] and times == sorted(times)
    assert clock[deliver] == summary["solve_time_s"]
