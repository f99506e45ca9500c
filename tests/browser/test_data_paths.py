"""What the pages download: the viewer's first draw needs the mesh, the curve, the frame
list and one frame's crack widths as float32 (no other frame, no displacements); the
runs page shows every size from the list alone; plotly.js loads only on a page that
plots, and a page left purges its plots."""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.browser

#: Resource entries (path, start time in ms since navigation) of the page so far.
RESOURCES_JS = """() => performance.getEntriesByType('resource').map((e) => [
  e.name.replace(location.origin, ''), e.startTime])"""


def api_paths(page) -> list[str]:
    return [path for path, _ in page.evaluate(RESOURCES_JS)]


def test_first_draw_downloads_one_frame_as_float32(page, live, finished_runs):
    run_id = finished_runs[0]
    frames = live.http.get(f"/api/simulations/{run_id}/frames").json()["data"]
    assert len(frames) >= 2
    page.goto(f"/#/run/{run_id}")
    first_draw = float(page.wait_for_selector("#mesh-canvas[data-first-draw-at]")
                       .get_attribute("data-first-draw-at"))
    shown = int(page.locator("#mesh-canvas").get_attribute("data-frame"))
    before_draw = [path for path, start in page.evaluate(RESOURCES_JS) if start <= first_draw]
    frame_requests = [path for path in before_draw if "/frames/" in path]
    assert frame_requests == [f"/api/simulations/{run_id}/frames/{shown}/crack_width"], before_draw
    # The colour scale tops out at the widest crack the frame list reports.
    scale = page.evaluate("window.mesocreteViewer.meshCanvas.scaleMax")
    widest = max(f["max_crack_width_mm"] for f in frames)
    assert scale == pytest.approx(widest if widest > 0 else 1e-2, rel=1e-6)
    # The array the canvas draws is the API's float32 crack widths of that frame.
    drawn = page.evaluate("Array.from(window.mesocreteViewer.meshCanvas.crack)")
    served = live.http.get(f"/api/simulations/{run_id}/frames/{shown}").json()["crack_width"]
    assert drawn == pytest.approx(served, rel=1e-6, abs=1e-12)


def test_runs_page_takes_sizes_from_the_list_and_loads_no_plotly(page, live, finished_runs):
    page.goto("/#/runs")
    page.wait_for_selector(f'tr[data-id="{finished_runs[0]}"]')
    sizes = page.locator(f'tr[data-id="{finished_runs[0]}"] td.size').inner_text()
    assert sizes == "20 × 40 mm"
    paths = api_paths(page)
    assert not [p for p in paths if p.startswith("/api/simulations/") and "?" not in p], paths
    assert not [p for p in paths if "plotly" in p], paths
    assert page.evaluate("typeof window.Plotly") == "undefined"


def test_plot_pages_load_plotly_and_purge_their_plots_when_left(page, live, finished_runs):
    page.goto("/#/new")
    page.wait_for_selector("form")
    assert page.evaluate("typeof window.Plotly") == "undefined"
    # every plot a page draws is purged when it is left (the run page: its curve and its
    # energy by mechanism)
    for route, plots in ((f"#/run/{finished_runs[0]}", ["curve-plot", "energy-plot"]),
                         (f"#/compare?ids={','.join(finished_runs)}", ["compare-plot"])):
        page.goto(f"/{route}")
        for plot in plots:
            page.wait_for_selector(f"#{plot} .main-svg")
        page.evaluate("""() => {
          window.__purged = [];
          if (window.__purgeSpied) return;        // the same Plotly serves every page
          window.__purgeSpied = true;
          const purge = window.Plotly.purge;
          window.Plotly.purge = (div) => { window.__purged.push(div.id); return purge(div); };
        }""")
        page.goto("/#/runs")
        page.wait_for_selector("#runs-table")
        assert page.evaluate("window.__purged") == plots
    loads = [p for p in api_paths(page) if "plotly" in p]
    assert len(loads) == 1 and loads[0].startswith("/vendor/plotly.min.js?v="), loads  # once
