"""Study page (#/study/<id>): a seed study submitted through the API, its points filling
in as the real workers finish them, the statistics the API computed, the plot, and the
links from a run's tag and to the Compare page."""

from __future__ import annotations

import random
import re

import pytest

from .conftest import TINY_SPEC, screenshot, spec_variant

pytestmark = pytest.mark.browser


def test_seed_study_page_shows_points_statistics_and_plot(page, live, finished_runs):
    from .test_form import UNLABELLED_JS

    response = live.http.post("/api/studies", json={
        "kind": "seeds", "spec": spec_variant(TINY_SPEC), "seeds": [11, 12, 13],
        "name": "browser seeds"})
    assert response.status_code == 202, response.text
    submitted = response.json()
    study_id = submitted["id"]

    page.goto(f"/#/study/{study_id}")
    page.wait_for_selector("#study-points tbody tr")
    assert page.locator("h1").inner_text() == "Study: browser seeds"
    assert page.locator("#study-points tbody tr").count() == 3
    # The page polls until every run has ended.
    page.wait_for_function(
        "document.querySelectorAll('#study-points tbody tr[data-status=finished]').length === 3",
        timeout=120_000)
    page.wait_for_function(
        "/3 of 3 runs finished\\./.test((document.getElementById('study-message') || {}).textContent)")

    study = live.http.get(f"/api/studies/{study_id}").json()
    stats = study["statistics"]["strength_mpa"]
    assert stats["n"] == 3
    mean_cell = page.locator('#study-statistics tr[data-quantity="strength_mpa"] td[data-stat="mean"]')
    assert float(mean_cell.inner_text()) == pytest.approx(stats["mean"], rel=1e-3)
    strengths = {run["label"]: run["summary"]["peak_stress_mpa"] for run in study["runs"]}
    for label, strength in strengths.items():
        row = page.locator("#study-points tbody tr", has_text=label)
        assert f"{strength:.2f}" in row.inner_text()

    # The plot holds one strength and one strain-at-peak point per seed, and the mean.
    page.wait_for_selector("#study-plot .scatterlayer .trace")
    traces = page.evaluate("document.getElementById('study-plot').data.map((t) => [t.name, t.y.length])")
    assert ["strength", 3] in traces and ["strain at peak", 3] in traces
    assert any(name == "mean strength" for name, _ in traces)
    assert page.evaluate(UNLABELLED_JS) == []
    screenshot(page, "study")

    # The Studies page lists it with its progress and opens it.
    page.get_by_role("link", name="Studies").click()
    row = page.locator(f'#studies-table tr[data-id="{study_id}"]')
    row.wait_for()
    assert "3 of 3" in row.inner_text() and "seeds" in row.inner_text()
    assert page.evaluate(UNLABELLED_JS) == []
    assert page.get_by_role("link", name="Studies").get_attribute("aria-current") == "page"
    screenshot(page, "studies")
    row.get_by_role("link", name="browser seeds").click()
    page.wait_for_selector("#study-points tbody tr[data-status=finished]")

    # Compare link carries the three runs; a run's study tag leads back to the study.
    page.locator("#study-compare").click()
    page.wait_for_function("document.querySelectorAll('#compare-table tbody:first-of-type tr').length === 3")
    run_id = submitted["points"][0]["run"]["id"]
    page.goto(f"/#/run/{run_id}")
    page.locator(f'a.study-tag[href="#/study/{study_id}"]').click()
    page.wait_for_selector("#study-points tbody tr[data-status=finished]")
    assert page.locator("#study-points tbody tr").count() == 3


def test_unknown_study_says_so(page, live):
    page.goto("/#/study/no-such-study")
    page.wait_for_function(
        "/There is no study no-such-study/.test((document.getElementById('study-message') || {}).textContent)")


def test_the_form_submits_a_seed_study(page, live):
    from .test_form import field, wait_value

    page.goto("/#/new?preset=C3")
    wait_value(page, "geometry.width_mm", "25")
    field(page, "geometry.width_mm").fill("20")
    field(page, "geometry.height_mm").fill("40")
    field(page, "geometry.cell_size_mm").fill("2.5")
    first = random.randrange(2**31)
    field(page, "geometry.seed").fill(str(first))
    field(page, "aggregates.enabled").uncheck()
    page.locator('select[name="spec.loading.deliver"]').select_option("peak")
    page.get_by_label("Run name").fill("form seeds")

    seeds = page.get_by_label("Repeat over seeds")
    seeds.fill("0")
    page.locator("#submit").click()
    error = page.locator('[data-error-for="seeds"]')
    error.wait_for()
    assert "whole number from 1 to 40" in error.inner_text()
    assert "#/new" in page.url

    seeds.fill("3")
    assert page.locator("#submit").inner_text() == "Submit seed study (3 runs)"
    assert page.get_by_label("Tags").is_disabled()
    page.locator("#submit").click()
    page.wait_for_url(re.compile(r".*#/study/[0-9a-f-]+$"))
    page.wait_for_function(
        "document.querySelectorAll('#study-points tbody tr[data-status=finished]').length === 3",
        timeout=120_000)
    labels = page.locator("#study-points tbody tr td:first-child").all_inner_texts()
    assert labels == [f"seed {first + i}" for i in range(3)]
    assert page.locator("h1").inner_text() == "Study: form seeds"


def test_convergence_study_page_plots_error_against_time(page, live):
    response = live.http.post("/api/studies", json={
        "kind": "convergence", "spec": spec_variant(TINY_SPEC), "quick": True,
        "name": "browser convergence"})
    assert response.status_code == 202, response.text
    study_id = response.json()["id"]
    page.goto(f"/#/study/{study_id}")
    page.wait_for_selector("#study-points tbody tr")
    page.wait_for_function(
        "/(\\d+) of \\1 runs finished\\./.test((document.getElementById('study-message') || {}).textContent)",
        timeout=300_000)
    study = live.http.get(f"/api/studies/{study_id}").json()
    assert study["finished"] == study["count"]
    # One marker per run with a non-zero error, per question (its error against its time);
    # the references (error 0) are left out of the log axis.
    expected = {}
    for question, key in (("modulus", "modulus_error"), ("peak", "strength_error"),
                          ("full", "curve_error")):
        name = key.replace("_error", "").replace("_", " ") + " error"
        expected[name] = sum(1 for run in study["runs"]
                             if (run["errors"][key] or 0) > 0 and (run["times"][question] or 0) > 0)
    page.wait_for_function("(document.getElementById('study-plot').data || []).length > 0")
    traces = dict(page.evaluate(
        "document.getElementById('study-plot').data"
        ".filter((t) => t.mode === 'markers').map((t) => [t.name, t.x.length])"))
    assert traces == {name: n for name, n in expected.items() if n}
    assert "strength error" in traces
    # The front of each question is the API's (the study's own evaluation), drawn through
    # its runs: time rises and error falls along it.
    fronts = page.evaluate(
        "document.getElementById('study-plot').data.filter((t) => t.mode === 'lines')"
        ".map((t) => [t.x, t.y])")
    assert len(fronts) == len([n for n in expected.values() if n])
    for times, errors in fronts:
        assert times == sorted(times) and errors == sorted(errors, reverse=True)
    by_label = {run["label"]: run for run in study["runs"]}
    strength_front = [by_label[label]["times"]["peak"] for label in study["pareto"]["peak"]
                      if by_label[label]["errors"]["strength_error"] > 0]
    assert strength_front in [times for times, _ in fronts]
    screenshot(page, "study-convergence")
