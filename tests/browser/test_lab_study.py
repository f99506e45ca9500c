"""A lab study in the browser (kind lab: the lab tests of one material): the study page
draws each test's curve on its own axes side by side, each linked to its run, with the
results and validation tables the API computed; the Studies page's form submits one and
shows a 422 next to the field it names."""

from __future__ import annotations

import random
import re

import pytest

from .conftest import screenshot

pytestmark = pytest.mark.browser

#: Each test's curve axes on the study page (frontend/js/lab_tests.js CURVE_VIEWS, the
#: first view whose columns the curve has; bending: load-CMOD).
AXES = {
    "compression": ("Axial strain (−)", "Axial stress σ = F/(W·t) (MPa)"),
    "tension": ("Axial strain (−)", "Tensile stress σ = F/(W·t) (MPa)"),
    "splitting": ("Nominal strain δ/D (−)", "Splitting stress 2P/(πDt) (MPa)"),
    "bending": ("Crack mouth opening CMOD (mm)", "Load P (N)"),
}
#: Coarse cells, runs to the peak: the four presets finish in a few seconds.
QUICK = {"geometry.cell_size_mm": 10, "loading.deliver": "peak"}

AXIS_TITLES_JS = """(name) => {
  const plot = document.querySelector(`.lab-curve[data-name="${name}"] .curve-plot`);
  return plot && plot.layout && plot.data.length
    ? [plot.layout.xaxis.title.text, plot.layout.yaxis.title.text, plot.data[0].x.length] : null;
}"""


def _all_finished(page, n: int) -> None:
    page.wait_for_function(
        f"document.querySelectorAll('#study-points tbody tr[data-status=finished]').length === {n}",
        timeout=120_000)


def test_lab_study_page_shows_the_tests_side_by_side(page, live):
    from .test_form import UNLABELLED_JS

    response = live.http.post("/api/studies", json={
        "kind": "lab", "name": "browser lab", "tests": list(AXES),
        "material": {"materials.mortar.tensile_strength_mpa": 3.2},
        "overrides": {**QUICK, "geometry.seed": random.randrange(2**32)}})
    assert response.status_code == 202, response.text
    submitted = response.json()
    page.goto(f"/#/study/{submitted['id']}")
    page.wait_for_selector(".lab-curve")
    assert page.locator("h1").inner_text() == "Study: browser lab"
    _all_finished(page, len(AXES))
    page.wait_for_selector("#lab-validation tbody tr")
    study = live.http.get(submitted["url"]).json()

    # One figure per test, in the study's order, each on its own axes and linked to its run.
    names = page.locator(".lab-curve").evaluate_all("(fs) => fs.map((f) => f.dataset.name)")
    assert names == list(AXES)
    for point in submitted["points"]:
        test = point["label"]
        figure = page.locator(f'.lab-curve[data-name="{test}"]')
        assert figure.locator("figcaption a").get_attribute("href") == f"#/run/{point['run']['id']}"
        page.wait_for_function(f"({AXIS_TITLES_JS})('{test}') !== null")
        x_title, y_title, n_points = page.evaluate(AXIS_TITLES_JS, test)
        assert (x_title, y_title) == AXES[test]
        assert n_points > 3

    # The results table: each test's own result, as the API reported it.
    rows = page.locator("#lab-results tbody tr")
    assert rows.count() == len(AXES)
    for result in study["results"]:
        row = page.locator(f'#lab-results tbody tr[data-name="{result["name"]}"]')
        cells = row.locator("td").all_inner_texts()
        assert cells[1] == result["preset"] and cells[2] == result["result"]
        assert float(cells[3]) == pytest.approx(result["value"], rel=1e-3)
        assert result["value"] > 0
    # The validation table: every row the API gave, with its reference.
    quantities = page.locator("#lab-validation tbody th").all_inner_texts()
    assert quantities == [row["quantity"] for row in study["validation"]]
    tension = page.locator("#lab-validation tbody tr", has_text="direct tension strength")
    assert tension.locator("td").nth(1).inner_text() == "3.2"   # the material's own f_t
    assert page.evaluate(UNLABELLED_JS) == []
    screenshot(page, "study-lab", full_page=True)

    # A figure's link opens its run's page.
    page.locator('.lab-curve[data-name="bending"] figcaption a').click()
    page.wait_for_url(re.compile(r".*#/run/[0-9a-f-]+$"))


def test_the_studies_page_form_submits_a_lab_study(page, live):
    from .test_form import UNLABELLED_JS

    page.goto("/#/studies")
    page.get_by_text("New study: lab tests of one material").click()
    form = page.locator("#lab-form")
    form.wait_for()
    assert page.get_by_label("Mortar tensile strength f_t").input_value() == "3.48"
    for name, checked in (("compression", True), ("tension", True), ("splitting", True),
                          ("bending", True), ("biaxial", False)):
        assert form.locator(f'input[name="tests"][value="{name}"]').is_checked() == checked
    assert page.evaluate(UNLABELLED_JS) == []
    form.locator('input[name="tests"][value="splitting"]').uncheck()
    form.locator('input[name="tests"][value="bending"]').uncheck()
    page.get_by_label("Cell size of every test").fill("10")
    page.get_by_label("Study name").fill("form lab")
    # ν = 0.6 is refused by the API; its message stands next to the field.
    page.get_by_label("Mortar Poisson's ratio ν").fill("0.6")
    page.locator("#lab-submit").click()
    error = page.locator('[data-error-for="materials.mortar.poisson_ratio"]')
    error.wait_for()
    assert "materials.mortar.poisson_ratio = 0.6: Input should be less than 0.5" in error.inner_text()
    assert "#/studies" in page.url
    screenshot(page, "studies-lab-form", full_page=True)

    page.get_by_label("Mortar Poisson's ratio ν").fill("0.2")
    page.get_by_label("Mortar tensile strength f_t").fill(f"{3 + random.randrange(1000) / 1e4:.4f}")
    page.locator("#lab-submit").click()
    page.wait_for_url(re.compile(r".*#/study/[0-9a-f-]+$"))
    _all_finished(page, 2)
    assert page.locator("h1").inner_text() == "Study: form lab"
    page.wait_for_selector("#lab-validation tbody tr")
    assert page.locator(".lab-curve").evaluate_all("(fs) => fs.map((f) => f.dataset.name)") == \
        ["compression", "tension"]
