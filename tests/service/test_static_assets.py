"""The UI's assets as served: plotly.js is the pinned package's, at the version the UI
asks for; 422 messages read as the validators wrote them."""

from __future__ import annotations

import re
import tomllib
from importlib.metadata import version
from pathlib import Path

from .conftest import SMALL_SPEC, spec_variant

ROOT = Path(__file__).resolve().parents[2]


def test_plotly_is_pinned_and_served_at_the_version_the_ui_loads(service):
    dependencies = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    pins = [d for d in dependencies if re.match(r"plotly\b", d)]
    assert pins == [f"plotly=={version('plotly')}"], pins
    wanted = re.search(r'PLOTLY_JS_VERSION = "([^"]+)"',
                       (ROOT / "frontend/js/curve_plot.js").read_text()).group(1)
    served = service.client.get(f"/vendor/plotly.min.js?v={wanted}")
    assert served.status_code == 200
    assert served.headers["content-type"].startswith("text/javascript")
    assert served.text[:200].splitlines()[1] == f"* plotly.js v{wanted}"


def test_422_messages_carry_no_pydantic_prefix(service):
    spec = spec_variant(SMALL_SPEC, cell_size_mm=30)      # larger than the 20 mm width
    answer = service.client.post("/api/simulations", json={"spec": spec})
    assert answer.status_code == 422
    messages = [item["msg"] for item in answer.json()["detail"]]
    assert any("larger than the specimen" in m for m in messages), messages
    assert not [m for m in messages if m.startswith("Value error")], messages
