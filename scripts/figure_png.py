"""Writing a plotly figure for the docs: NAME.html (plotly from its CDN) and NAME.png, a
screenshot in Debian's Chromium (installed by scripts/ensure-chromium.sh) of the figure
with plotly.js inlined. Used by the scripts/figure_*.py scripts, and on its own for a
figure already written as HTML (a study's convergence.html):

    .venv/bin/python scripts/figure_png.py docs/figures/convergence-C3.html   # → .png
"""

from __future__ import annotations

import json
import sys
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


def from_html(path: Path) -> go.Figure:
    """The figure of a plotly HTML file (the data and layout of its Plotly.newPlot call)."""
    text = path.read_text()
    decoder = json.JSONDecoder()
    position = text.index("Plotly.newPlot(") + len("Plotly.newPlot(")
    values = []
    for _ in range(3):  # the div id, the data, the layout
        position = len(text) - len(text[position:].lstrip(" \n,"))
        value, position = decoder.raw_decode(text, position)
        values.append(value)
    return go.Figure(data=values[1], layout=values[2])


if __name__ == "__main__":
    for name in sys.argv[1:]:
        html = Path(name)
        if not screenshot(from_html(html), html.with_suffix(".png")):
            sys.exit(f"{CHROMIUM} is not installed: run scripts/ensure-chromium.sh")
        print(html.with_suffix(".png"))
