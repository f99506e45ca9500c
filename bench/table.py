"""The one table every benchmark module feeds: rows of (section, case, value, unit,
ratio, note), printed as text or markdown."""

from __future__ import annotations

import math
import os
import platform
from dataclasses import asdict, dataclass


@dataclass
class Row:
    section: str
    case: str
    value: float | str | None        # None: not measured (the note says why)
    unit: str = ""
    ratio: float | None = None       # against the baseline named in the note
    note: str = ""

    def as_dict(self) -> dict:
        return asdict(self)


def _value(v) -> str:
    if v is None:
        return "not measured"
    if isinstance(v, str):
        return v
    if not math.isfinite(v):
        return "—"
    if abs(v) >= 1000:
        return f"{v:,.0f}"
    if abs(v) >= 10:
        return f"{v:.1f}"
    if abs(v) >= 0.1:
        return f"{v:.2f}"
    return f"{v:.3g}"


def _ratio(r) -> str:
    return "" if r is None else f"{r:.2f}×"


def text(rows: list[Row]) -> str:
    cells = [("section", "case", "value", "unit", "ratio", "note")] + [
        (r.section, r.case, _value(r.value), r.unit, _ratio(r.ratio), r.note) for r in rows]
    widths = [max(len(c[i]) for c in cells) for i in range(5)]
    lines = []
    for k, c in enumerate(cells):
        lines.append("  ".join([c[0].ljust(widths[0]), c[1].ljust(widths[1]),
                                c[2].rjust(widths[2]), c[3].ljust(widths[3]),
                                c[4].rjust(widths[4]), c[5]]).rstrip())
        if k == 0:
            lines.append("-" * len(lines[0]))
    return "\n".join(lines)


def markdown(rows: list[Row]) -> str:
    out = ["| section | case | value | unit | ratio | note |", "|---|---|---:|---|---:|---|"]
    for r in rows:
        note = r.note.replace("|", "\\|")
        out.append(f"| {r.section} | {r.case} | {_value(r.value)} | {r.unit} | "
                   f"{_ratio(r.ratio)} | {note} |")
    return "\n".join(out)


def load_average() -> str:
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "unknown"


def machine() -> dict:
    model = platform.processor() or "unknown"
    try:
        with open("/proc/cpuinfo") as handle:
            for line in handle:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {"nproc": os.cpu_count(), "cpu": model, "python": platform.python_version(),
            "load_average": load_average()}
