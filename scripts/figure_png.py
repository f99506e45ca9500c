"""Writing a plotly figure for the docs: NAME.html (plotly from its CDN) and NAME.png, a
screenshot in Debian's Chromium (installed by scripts/ensure-chromium.sh) of the figure
with plotly.js inlined. Used by the scripts/figure_*.py scripts."""

from __future__ import annotations

import tempfile
from pathlib import Path

import plotly.graph_objects as go

CHROMIUM = "/usr/bin/chromium"


def screenshot(fig: go.Figure, path: Path) -> bool:
    """Write `path`; False (nothing written) where Chromium is not installed."""
    if not Path(CHROMIUM).exists():
        return False
    from playwright.sync_api import sync_playwright

    width, height = fig.layout.width or 1000, fig.layout.height or 700
    with tempfile.TemporaryDirectory() as folder:
        page_file = Path(folder) / "figure.html"
        fig.write_html(page_file, include_plotlyjs=True, full_html=True, config={"staticPlot": True})
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=CHROMIUM, headless=True,
                                                 args=["--headless", "--no-sandbox", "--disable-gpu"])
            page = browser.new_page(viewport={"width": width + 20, "height": height + 20})
            page.goto(page_file.as_uri())
            page.wait_for_selector(".main-svg")
            page.locator(".plotly-graph-div").screenshot(path=str(path))
            browser.close()
    return True


def save(fig: go.Figure, folder: Path, name: str) -> list[Path]:
    """Write folder/name.html and, where Chromium is installed, folder/name.png."""
    folder.mkdir(parents=True, exist_ok=True)
    html = folder / f"{name}.html"
    fig.write_html(html, include_plotlyjs="cdn")
    png = folder / f"{name}.png"
    return [html, png] if screenshot(fig, png) else [html]
