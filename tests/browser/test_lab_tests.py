"""The lab tests in the browser: the form offers each test and shows only its fields; a
tiny notched beam and a tiny disc submitted from the form run through the real worker and
their run pages draw the test's plates, the notch or the disc and the test's curve
(bending: load-CMOD); the runs list shows each run's test; Compare plots one test at a
time and says so when the selection mixes tests."""

from __future__ import annotations

import random
import re

import pytest
from playwright.sync_api import expect

from .conftest import TINY_SPEC, screenshot, spec_variant

pytestmark = pytest.mark.browser

TESTS = ["compression", "tension", "splitting", "bending", "biaxial"]
TEST_FIELDS = {"geometry.span_mm": ["bending"], "geometry.notch_depth_mm": ["bending"],
               "geometry.bearing_width_mm": ["splitting", "bending"],
               "loading.stress_ratio": ["biaxial"]}

#: A notched beam the real solver finishes in about a second (190 cells, to the peak).
TINY_BEAM = {"name": "tiny beam",
             "geometry": {"width_mm": 60, "height_mm": 20, "span_mm": 54, "bearing_width_mm": 5,
                          "cell_size_mm": 2.5},
             "aggregates": {"enabled": False},
             "loading": {"test": "bending", "deliver": "peak", "n_frames": 6}}


def field(page, path: str):
    return page.locator(f'[name="spec.{path}"]')


def row(page, path: str):
    return page.locator(f'.field[data-path="spec.{path}"]')


def choose_test(page, test: str) -> None:
    field(page, "loading.test").select_option(test)
    page.wait_for_function("(t) => document.querySelector('#sketch svg').dataset.test === t", arg=test)


def test_the_form_shows_each_tests_fields(page, live):
    page.goto("/#/new")
    page.wait_for_selector('input[name="spec.geometry.width_mm"]')
    options = field(page, "loading.test").locator("option")
    assert options.evaluate_all("(os) => os.map((o) => o.value)") == TESTS
    assert "notched three-point bending" in options.all_inner_texts()
    for test in TESTS:
        choose_test(page, test)
        for path, tests in TEST_FIELDS.items():
            assert row(page, path).is_visible() == (test in tests), (test, path)
        assert field(page, "geometry.height_mm").get_attribute("readonly") == ("" if test == "splitting" else None)
        assert field(page, "plates.restraint").is_disabled() == (test == "tension")
        implicit = field(page, "solver.method").locator('option[value="implicit"]')
        assert implicit.is_disabled() == (test == "biaxial")

    # 'auto' says which method it will run, as the server's preview of the spec resolves
    # it (a moment after each change): implicit for the modulus of a test the implicit
    # method solves, rate for a compression test's peak and curve; biaxial takes a
    # stated 'implicit' back to 'auto'. The preview's note gives the method and the cost
    # estimate.
    method = field(page, "solver.method")
    auto = method.locator('option[value="auto"]')
    note = page.locator("#preview")

    choose_test(page, "compression")
    field(page, "loading.deliver").select_option("modulus")
    expect(auto).to_have_text("auto: implicit for this spec")
    field(page, "solver.kinematics").select_option("large")
    expect(auto).to_have_text("auto: explicit for this spec")
    field(page, "solver.kinematics").select_option("small")
    choose_test(page, "bending")
    # the blank form's 100 mm is too short a beam for the default span: the note says why
    expect(note).to_have_text(re.compile("^Not valid yet: geometry.span_mm .* does not fit"))
    field(page, "geometry.width_mm").fill("400")
    field(page, "loading.control").select_option("cmod")
    expect(auto).to_have_text("auto: explicit for this spec")
    field(page, "loading.control").select_option("displacement")
    expect(auto).to_have_text("auto: implicit for this spec")
    method.select_option("implicit")
    choose_test(page, "biaxial")
    assert method.input_value() == "auto"
    expect(auto).to_have_text("auto: explicit for this spec")
    field(page, "loading.deliver").select_option("full")
    expect(auto).to_have_text("auto: explicit for this spec")
    choose_test(page, "compression")
    expect(auto).to_have_text("auto: rate for this spec")
    expect(note).to_have_text(re.compile(r"^rate method · about [0-9,]+ cells( · typically .*)?$"))
    # mid-edit, an invalid spec: 'auto' has its general label back, the note says why
    field(page, "geometry.cell_size_mm").fill("-1")
    expect(note).to_have_text(re.compile("^Not valid yet: .*cell_size_mm"))
    expect(auto).to_have_text("auto (implicit for the modulus, rate for compression, tension and splitting, explicit otherwise)")
    field(page, "geometry.cell_size_mm").fill("2")
    expect(note).to_have_text(re.compile("^rate method"))
    # the peak of a compression specimen is rate at any size
    field(page, "loading.deliver").select_option("peak")
    expect(auto).to_have_text("auto: rate for this spec")
    field(page, "geometry.cell_size_mm").fill("1")
    expect(auto).to_have_text("auto: rate for this spec")

    # Tension glues its plates; leaving it gives the restraint back.
    choose_test(page, "tension")
    assert field(page, "plates.restraint").input_value() == "bonded"
    choose_test(page, "compression")
    assert field(page, "plates.restraint").input_value() == "friction"
    # Biaxial: the lateral plate is the servo, its stress ratio in the sketch.
    choose_test(page, "biaxial")
    field(page, "loading.stress_ratio").fill("0.5")
    assert page.locator("#sketch [data-part=plate-right]").get_attribute("data-role") == "servo"
    assert "σ2 = 0.5 σ1" in page.locator("#sketch").inner_html()
    # The splitting disc: its height is its diameter; strips top and bottom.
    choose_test(page, "splitting")
    field(page, "geometry.width_mm").fill("30")
    assert field(page, "geometry.height_mm").input_value() == "30"
    specimen = page.locator("#sketch [data-part=specimen]")
    assert specimen.evaluate("(n) => n.tagName") == "circle" and specimen.get_attribute("r") == "15"
    assert page.locator("#sketch [data-part=strip-top], #sketch [data-part=strip-bottom]").count() == 2
    assert "Diameter D" in row(page, "geometry.width_mm").inner_text()
    # The presets show their test.
    labels = page.locator("#preset option").all_inner_texts()
    assert any(t.startswith("TPB (bending)") for t in labels), labels
    assert any(t.startswith("BR (splitting)") for t in labels), labels
    assert page.locator('#preset optgroup[label="notched three-point bending"] option').count() == 1


def fill_small(page, test: str, geometry: dict, name: str) -> None:
    choose_test(page, test)
    for key, value in geometry.items():
        field(page, f"geometry.{key}").fill(str(value))
    field(page, "geometry.seed").fill(str(random.randrange(2**31)))
    field(page, "aggregates.enabled").uncheck()
    field(page, "loading.deliver").select_option("peak")
    field(page, "loading.n_frames").fill("6")
    page.get_by_label("Run name").fill(name)


def submit_and_open(page, live) -> str:
    page.locator("#submit").click()
    page.wait_for_url(re.compile(r".*#/run/[0-9a-f-]{36}"))
    page.wait_for_selector(".run-status[data-status=finished]", timeout=90_000)
    page.wait_for_selector("#mesh-canvas[data-frame]", timeout=30_000)
    page.wait_for_selector("#curve-plot .scatterlayer .trace path.js-line")
    return page.url.rsplit("/", 1)[-1]


def drawn_plates(page) -> list[str]:
    return page.evaluate("window.mesocreteViewer.meshCanvas.plates.map((p) => `${p.name}:${p.role}`)")


def test_a_notched_beam_from_the_form(page, live):
    page.goto("/#/new")
    page.wait_for_selector('input[name="spec.geometry.width_mm"]')
    fill_small(page, "bending", {"width_mm": 60, "height_mm": 20, "span_mm": 54, "bearing_width_mm": 5,
                                 "cell_size_mm": 2.5}, "tiny beam from the form")
    for part in ("specimen", "notch", "support-pin", "support-roller", "loading-head"):
        assert page.locator(f"#sketch [data-part={part}]").count() == 1, part
    assert "Beam length" in row(page, "geometry.width_mm").inner_text()
    screenshot(page, "new-simulation-bending")
    run_id = submit_and_open(page, live)
    run = live.run(run_id)
    assert run["test"] == "bending" and run["spec"]["geometry"]["notch_depth_mm"] == 10

    assert drawn_plates(page) == ["pin support:fixed", "roller support:fixed", "loading head:driven"]
    legend = page.locator(".legend li[data-plate]")
    assert legend.evaluate_all("(ls) => ls.map((l) => l.dataset.plate)") == ["pin support", "roller support", "loading head"]
    assert "notch 10 mm deep" in page.locator('.legend li[data-part="notch"]').inner_text()
    # The curve: load against CMOD by default, load-deflection on request.
    assert "CMOD" in page.locator("#curve-plot .xtitle").text_content()
    assert "Load" in page.locator("#curve-plot .ytitle").text_content()
    assert page.locator("#curve-title").text_content() == "Load–CMOD curve"
    curve = live.http.get(f"/api/simulations/{run_id}/curve").json()["data"]
    plotted = page.evaluate("document.getElementById('curve-plot').data[0].x")
    assert plotted == pytest.approx(curve["cmod_mm"])
    summary = page.locator("#summary-table")
    for key in ("flexural_strength_mpa", "fracture_energy_n_per_m", "cmod_at_peak_mm", "peak_force_n"):
        assert summary.locator(f'tr[data-key="{key}"]').count() == 1, key
    assert "N/m" in summary.locator('tr[data-key="fracture_energy_n_per_m"]').inner_text()
    assert summary.locator('tr[data-key="poisson_ratio"]').count() == 0   # no lateral strain
    screenshot(page, "run-viewer-bending")
    page.locator("#curve-view").select_option("load-deflection")
    page.wait_for_function("document.querySelector('#curve-plot .xtitle').textContent.includes('deflection')")
    assert page.evaluate("document.getElementById('curve-plot').data[0].x") == pytest.approx(curve["displacement_mm"])


def test_a_splitting_disc_from_the_form(page, live):
    page.goto("/#/new")
    page.wait_for_selector('input[name="spec.geometry.width_mm"]')
    fill_small(page, "splitting", {"width_mm": 30, "bearing_width_mm": 5, "cell_size_mm": 2.5}, "tiny disc from the form")
    run_id = submit_and_open(page, live)
    run = live.run(run_id)
    assert run["test"] == "splitting" and run["spec"]["geometry"]["height_mm"] == 30

    assert drawn_plates(page) == ["bottom strip:fixed", "top strip:driven"]
    assert page.evaluate("window.mesocreteViewer.mesh.shape") == "disc"
    assert "2P/(πDt)" in page.locator("#curve-plot .ytitle").text_content()
    assert page.locator("#curve-view").count() == 0
    summary = page.locator("#summary-table")
    assert "Splitting tensile strength" in summary.locator('tr[data-key="splitting_strength_mpa"]').inner_text()
    assert "5" in summary.locator('tr[data-key="bearing_width_mm"]').inner_text()
    screenshot(page, "run-viewer-splitting")


@pytest.fixture(scope="module")
def mixed_runs(live) -> dict[str, str]:
    """A finished tiny compression run and a finished tiny notched beam."""
    ids = {"compression": live.submit(spec_variant(TINY_SPEC), name="tiny prism for compare"),
           "bending": live.submit(spec_variant(TINY_BEAM), name="tiny beam for compare")}
    for run_id in ids.values():
        assert live.wait(run_id)["status"] == "finished"
    return ids


def test_compare_plots_one_test_and_says_so(page, live, mixed_runs):
    page.goto(f"/#/compare?ids={mixed_runs['compression']},{mixed_runs['bending']}")
    notice = page.locator("#compare-tests-notice")
    notice.wait_for()
    text = notice.inner_text()
    assert "different tests" in text and "tiny beam for compare (notched three-point bending)" in text
    plot = page.locator("#compare-plot")
    page.wait_for_selector("#compare-plot .scatterlayer .trace")
    assert plot.get_attribute("data-test") == "compression"
    names = page.evaluate("document.getElementById('compare-plot').data.map((t) => t.name)")
    assert not any("tiny beam" in n for n in names), names
    assert page.locator("#compare-table tbody:first-of-type tr").count() == 1
    screenshot(page, "compare-mixed-tests")
    # The notice's link compares the beam alone, on its own axes.
    notice.locator('a[data-test="bending"]').click()
    page.wait_for_function("document.querySelector('#compare-plot') && document.querySelector('#compare-plot').dataset.test === 'bending'")
    page.wait_for_selector("#compare-plot .xtitle")
    assert "CMOD" in page.locator("#compare-plot .xtitle").text_content()
    assert page.locator("#compare-tests-notice").count() == 0
    assert "notched three-point bending" in page.locator("#compare-table").inner_text()


def test_the_runs_list_shows_each_runs_test(page, live, mixed_runs):
    page.goto("/#/runs?q=for%20compare")
    for test, run_id in mixed_runs.items():
        badge = page.locator(f'tr[data-id="{run_id}"] td.test .badge')
        badge.wait_for()
        assert badge.inner_text() == test
