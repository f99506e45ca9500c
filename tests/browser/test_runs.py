"""Runs page (archive table, live progress with ETA, filters, search, paging, cancel) and
Compare page (two runs overlaid with the paper's reference points)."""

from __future__ import annotations

import pytest

from .conftest import screenshot, spec_variant

pytestmark = pytest.mark.browser

#: Runs for minutes (full softening branch in tiny increments): to watch live progress,
#: then cancel it.
LONG_SPEC = {
    "name": "long",
    "geometry": {"width_mm": 40, "height_mm": 80, "cell_size_mm": 2},
    "aggregates": {"enabled": False},
    "loading": {"deliver": "full", "strain_increment": 2e-6, "min_strain_increment": 2e-7},
    # settled tightly at every increment (the rate method finishes this curve in 2 s)
    "solver": {"method": "explicit", "tolerance": 1e-6},
}


def test_live_progress_with_eta_then_cancel(page, live, finished_runs):
    run_id = live.submit(spec_variant(LONG_SPEC), name="long running", tags=["browser-test"])
    try:
        page.goto("/#/runs")
        row = page.locator(f'tr[data-id="{run_id}"]')
        row.wait_for()
        # The table polls: the bar fills and an ETA appears once the worker reports.
        page.wait_for_function("""(id) => {
          const bar = document.querySelector(`tr[data-id="${id}"] progress`);
          return bar && Number(bar.value) > 0 && /ETA/.test(bar.parentNode.textContent);
        }""", arg=run_id, timeout=60_000)
        assert row.get_attribute("data-status") == "running"
        screenshot(page, "runs")

        row.get_by_role("link").click()
        page.wait_for_selector(".run-status[data-status=running]")
        # The page polls: the progress text (fraction, ETA, strain) moves on.
        text = page.locator("#run-progress-text").inner_text()
        page.wait_for_function("(t) => document.querySelector('#run-progress-text').textContent !== t", arg=text, timeout=30_000)
        assert float(page.locator("#run-progress").get_attribute("value")) > 0
        assert "left" in page.locator("#run-progress-text").inner_text()
        page.get_by_role("button", name="Cancel run").click()
        page.wait_for_selector(".run-status[data-status=canceled]", timeout=30_000)
    finally:
        if live.run(run_id)["status"] in ("queued", "running"):
            live.http.post(f"/api/simulations/{run_id}/cancel")


def test_filters_search_and_paging(page, live, finished_runs):
    page.goto("/#/runs")
    page.wait_for_selector("#runs-table tbody tr")
    page.get_by_label("Search names").fill("tiny api")
    page.wait_for_function("document.querySelectorAll('#runs-table tbody tr').length === 2")
    names = page.locator("#runs-table tbody tr td:nth-child(2) a").all_inner_texts()
    assert sorted(names) == ["tiny api 0", "tiny api 1"]
    assert "q=tiny" in page.url                     # the filter is in the address (shareable)
    # Sizes come from each run's record.
    page.wait_for_function("[...document.querySelectorAll('#runs-table td.size')].every((td) => td.textContent === '20 × 40 mm')")

    page.get_by_label("Status").select_option("failed")
    page.wait_for_function("document.querySelector('#runs-message').textContent === 'No runs match.'")
    page.get_by_label("Status").select_option("finished")
    page.wait_for_function("document.querySelectorAll('#runs-table tbody tr').length === 2")

    page.get_by_label("Search names").fill("")
    page.get_by_label("Status").select_option("")
    page.get_by_label("Per page").select_option("10")
    page.goto("/#/runs?limit=1")
    page.wait_for_function("document.querySelectorAll('#runs-table tbody tr').length === 1")
    info = page.locator("#page-info")
    assert info.inner_text().startswith("Page 1 of ")
    total = int(info.inner_text().rsplit(" ", 1)[-1])
    assert total >= 2
    first = page.locator("#runs-table tbody tr").get_attribute("data-id")
    page.get_by_role("button", name="Next page").click()
    page.wait_for_function("document.querySelector('#page-info').textContent.startsWith('Page 2 ')")
    assert page.locator("#runs-table tbody tr").get_attribute("data-id") != first
    assert page.get_by_role("button", name="Previous page").is_enabled()


def test_compare_two_runs(page, live, finished_runs):
    page.goto("/#/runs?q=tiny%20api")
    page.wait_for_function("document.querySelectorAll('#runs-table tbody tr').length === 2")
    page.get_by_role("button", name="Clear selection").click(force=True)
    for name in ("tiny api 0", "tiny api 1"):
        page.get_by_label(f"Select {name} for comparison").check()
    compare = page.get_by_role("button", name="Compare selected (2)")
    compare.click()
    page.wait_for_selector("#compare-plot .scatterlayer .trace")
    traces = page.evaluate("document.getElementById('compare-plot').data.map((t) => t.name)")
    assert sum(name.startswith(("1. ", "2. ")) for name in traces) == 2
    assert any("paper C1: 28.89 MPa at 0.001833" == t for t in traces)
    assert any("paper C2: 28.37 MPa at 0.002101" == t for t in traces)
    assert any("RBSM" in t and "0.00133" in t for t in traces)
    assert any("DEM" in t and "0.00175" in t for t in traces)
    # The run curves are drawn (SVG paths with points), not just declared.
    drawn = page.evaluate("""() => [...document.querySelectorAll('#compare-plot .scatterlayer .trace path.js-line')]
                              .map((p) => (p.getAttribute('d') || '').split('L').length)""")
    assert sum(1 for n in drawn[:2] if n >= 5) == 2, drawn
    rows = page.locator("#compare-table tbody:first-of-type tr")
    assert rows.count() == 2
    table = page.locator("#compare-table").inner_text()
    assert "28.89" in table and "0.00175" in table
    screenshot(page, "compare")

    # Removing one run updates the comparison.
    page.get_by_role("button", name="Remove 1. tiny api").first.click()
    page.wait_for_function("document.querySelectorAll('#compare-table tbody:first-of-type tr').length === 1")


def test_every_control_on_every_page_is_labelled(page, live, finished_runs):
    from .test_form import UNLABELLED_JS

    for url, ready in ((f"/#/run/{finished_runs[0]}", "#mesh-canvas[data-frame]"),
                       ("/#/runs", "#runs-table tbody tr"),
                       (f"/#/compare?ids={','.join(finished_runs)}", "#compare-table")):
        page.goto(url)
        page.wait_for_selector(ready)
        # plotly's own mode bar buttons carry aria-labels too (data-title).
        assert page.evaluate(UNLABELLED_JS) == [], url
