"""Run viewer: mesh and curve drawn, frame slider and play (mouse and keyboard), crack
field changes between frames, click on the curve, deformation, downloads, failed run."""

from __future__ import annotations

import pytest

from .conftest import COUNT_INK_JS, DIFF_JS, SNAPSHOT_JS, screenshot, spec_variant

pytestmark = pytest.mark.browser


def open_run(page, run_id: str) -> None:
    page.goto(f"/#/run/{run_id}")
    page.wait_for_selector("#mesh-canvas[data-frame]")
    page.wait_for_selector("#curve-plot .scatterlayer .trace path.js-line")


def current_frame(page) -> int:
    return int(page.locator("#mesh-canvas").get_attribute("data-frame"))


def wait_frame(page, index: int) -> None:
    page.wait_for_function("(k) => document.querySelector('#mesh-canvas').dataset.frame === String(k)", arg=index)


def test_slider_changes_the_crack_field(page, live, finished_runs):
    open_run(page, finished_runs[0])
    n = int(page.locator("#frame-slider").get_attribute("max")) + 1
    assert n >= 5
    # The viewer opens on the peak frame (the last one if none is marked).
    frames = live.http.get(f"/api/simulations/{finished_runs[0]}/frames").json()["data"]
    peak = next((f["index"] for f in frames if f["is_peak"]), None)
    assert current_frame(page) == (n - 1 if peak is None else peak)
    if peak is not None:
        assert "peak" in page.locator("#frame-label").inner_text()
    ink = page.evaluate(COUNT_INK_JS, "#mesh-canvas")
    assert ink["ink"] > 0.15 * ink["total"], ink
    screenshot(page, "run-viewer")

    slider = page.locator("#frame-slider")
    slider.focus()
    page.keyboard.press("Home")
    wait_frame(page, 0)
    assert page.locator("#mesh-canvas").get_attribute("data-cracks") == "0"
    before = page.evaluate(SNAPSHOT_JS, "#mesh-canvas")
    page.keyboard.press("End")
    wait_frame(page, n - 1)
    cracks = int(page.locator("#mesh-canvas").get_attribute("data-cracks"))
    assert cracks > 0
    after = page.evaluate(SNAPSHOT_JS, "#mesh-canvas")
    changed = page.evaluate(DIFF_JS, [before, after])
    assert changed >= 4 * cracks, f"only {changed} pixels changed between the first and the last frame ({cracks} cracks)"

    # Arrow keys step one frame; the label and the curve marker follow.
    page.keyboard.press("ArrowLeft")
    wait_frame(page, n - 2)
    assert f"Frame {n - 2} of {n - 1}" in page.locator("#frame-label").inner_text()
    marker_x = page.evaluate("document.getElementById('curve-plot').data[2].x[0]")
    assert marker_x == pytest.approx(frames[n - 2]["strain"])

    # Dragging the slider with the mouse works too.
    box = slider.bounding_box()
    page.mouse.click(box["x"] + 2, box["y"] + box["height"] / 2)
    wait_frame(page, 0)


def test_play_button_from_the_keyboard(page, finished_runs):
    open_run(page, finished_runs[0])
    page.locator("#frame-slider").focus()
    page.keyboard.press("Home")
    wait_frame(page, 0)
    play = page.locator("#play")
    page.keyboard.press("Shift+Tab")     # the play button comes just before the slider
    assert page.evaluate("document.activeElement.id") == "play"
    page.keyboard.press("Space")
    assert play.get_attribute("aria-pressed") == "true"
    page.wait_for_function("Number(document.querySelector('#mesh-canvas').dataset.frame) >= 2")
    page.keyboard.press("Enter")
    assert play.get_attribute("aria-pressed") == "false"
    stopped_at = current_frame(page)
    page.wait_for_timeout(800)
    assert current_frame(page) == stopped_at
    # Play runs to the end and stops there.
    page.keyboard.press("Enter")
    last = int(page.locator("#frame-slider").get_attribute("max"))
    page.wait_for_function("(k) => document.querySelector('#mesh-canvas').dataset.frame === String(k)", arg=last, timeout=15_000)
    page.wait_for_function("document.querySelector('#play').getAttribute('aria-pressed') === 'false'")


def test_clicking_the_curve_jumps_to_the_nearest_frame(page, live, finished_runs):
    open_run(page, finished_runs[0])
    # the energy plot below the curve drawn too: the layout no longer moves under the click
    page.wait_for_selector("#energy-plot[data-drawn-at]")
    frames = live.http.get(f"/api/simulations/{finished_runs[0]}/frames").json()["data"]
    target = len(frames) // 2
    if target == current_frame(page):   # a jump that can be seen
        target -= 1
    point = page.evaluate("""(k) => {
      const gd = document.getElementById('curve-plot');
      const xa = gd._fullLayout.xaxis, ya = gd._fullLayout.yaxis, box = gd.getBoundingClientRect();
      const x = gd.data[1].x[k], y = gd.data[1].y[k];
      return [box.left + xa._offset + xa.l2p(x), box.top + ya._offset + ya.l2p(y)];
    }""", target)
    page.mouse.move(point[0], point[1])
    # Plotly's click reports the point its (throttled) hover found: under load the click
    # came before the hover and reported none (1 suite in ~10). Click once it has one.
    page.wait_for_function("() => (document.getElementById('curve-plot')._hoverdata || []).length > 0")
    page.mouse.click(point[0], point[1])
    wait_frame(page, target)
    assert page.locator("#frame-slider").input_value() == str(target)


def test_energy_by_mechanism_is_stacked_and_meets_the_plate_work(page, live, finished_runs):
    open_run(page, finished_runs[0])
    page.wait_for_selector("#energy-plot[data-drawn-at]")
    curve = live.http.get(f"/api/simulations/{finished_runs[0]}/curve").json()["data"]
    traces = page.evaluate("""() => document.getElementById('energy-plot').data.map(
        (t) => ({name: t.name, stacked: t.stackgroup === 'energy', y: t.y}))""")
    names = [t["name"] for t in traces]
    assert names[:4] == ["tensile fracture", "shear: cohesion", "shear: friction",
                         "compressive plasticity"]
    assert names[-1] == "plate work"
    stacked = [t for t in traces if t["stacked"]]
    # the plotted layers are the run's own columns; their sum at the end is the plate work
    assert stacked[0]["y"] == pytest.approx(curve["dissipated_tension"])
    total = sum(t["y"][-1] for t in stacked)
    assert total == pytest.approx(curve["external_work"][-1], rel=0.02)
    assert page.get_by_role("heading", name="Energy by mechanism").is_visible()
    page.locator("#energy-plot").scroll_into_view_if_needed()
    screenshot(page, "run-viewer-energy")


def test_deformation_zoom_and_downloads(page, live, finished_runs):
    open_run(page, finished_runs[1])
    before = page.evaluate(SNAPSHOT_JS, "#mesh-canvas")
    page.get_by_label("Deformation ×").fill("150")
    # The displacements load on demand; the canvas redraws deformed when they arrive.
    page.wait_for_function("() => window.mesocreteViewer.meshCanvas.deformed()")
    deformed = page.evaluate(SNAPSHOT_JS, "#mesh-canvas")
    assert page.evaluate(DIFF_JS, [before, deformed]) > 500
    screenshot(page, "run-viewer-deformed")
    page.get_by_label("Deformation ×").fill("0")
    page.get_by_role("button", name="Zoom in on the mesh").click()
    zoomed = page.evaluate(SNAPSHOT_JS, "#mesh-canvas")
    assert page.evaluate(DIFF_JS, [before, zoomed]) > 500
    # Keyboard pan on the focused canvas.
    page.locator("#mesh-canvas").focus()
    page.keyboard.press("ArrowLeft")
    panned = page.evaluate(SNAPSHOT_JS, "#mesh-canvas")
    assert page.evaluate(DIFF_JS, [zoomed, panned]) > 500
    page.keyboard.press("0")

    links = page.locator("#downloads a")
    assert links.count() == 5
    for i in range(links.count()):
        href = links.nth(i).get_attribute("href")
        response = page.request.get(href)
        assert response.status == 200, href
        assert len(response.body()) > 100, href
    vtu = page.request.get(links.nth(3).get_attribute("href")).text()
    assert vtu.lstrip().startswith("<?xml") or "<VTKFile" in vtu
    assert page.locator("#run-spec").count() == 1


def test_failed_run_shows_its_error(page, live):
    spec = spec_variant({"name": "unstable", "geometry": {"width_mm": 20, "height_mm": 40, "cell_size_mm": 4},
                         "aggregates": {"enabled": False}, "loading": {"deliver": "peak"},
                         "solver": {"time_step_safety": 1.2}})
    run_id = live.submit(spec, name="unstable time step")
    page.goto(f"/#/run/{run_id}")
    error = page.locator("#run-error")
    error.wait_for(timeout=60_000)
    assert "time step" in error.inner_text()
    assert page.locator("#run-status").inner_text() == "failed"
    assert page.locator("#mesh-canvas").count() == 0
    screenshot(page, "run-failed")
