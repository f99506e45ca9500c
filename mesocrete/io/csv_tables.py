"""The CSV files of a run: its curve (CLI `curve.csv`, API curve and export) and one
frame's crack width per facet (API export). Written here only, so every download of the
same table has the same header.

The curve: one row per load increment, a header of column names with their units
(``stress_mpa (MPa)``; unitless columns bare), floats in full precision (``repr``).
The facets: ``facet,cell_1,cell_2,kind,crack_width_mm`` with the facet kind's name.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..geometry.mesh import FACET_KIND_NAMES
from ..mechanics.result import CURVE_COLUMNS


def curve_header(names) -> list[str]:
    units = (CURVE_COLUMNS.get(name, "-") for name in names)
    return [name if unit in ("-", "") else f"{name} ({unit})" for name, unit in zip(names, units)]


def _cell(value: int | float) -> str:
    return str(value) if isinstance(value, int) else repr(float(value))


def curve_csv(curve: Mapping[str, Any]) -> str:
    """The curve's columns (in their order) as CSV text."""
    names = list(curve)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(curve_header(names))
    for row in zip(*(np.asarray(curve[name]).tolist() for name in names)):
        writer.writerow([_cell(v) for v in row])
    return buffer.getvalue()


def facets_csv(facet_cells: np.ndarray, facet_kind: np.ndarray,
               crack_width: np.ndarray) -> str:
    """One row per facet: its number, its two cells, its kind and its crack width (mm)."""
    cells = np.asarray(facet_cells).reshape(-1, 2)
    lines = ["facet,cell_1,cell_2,kind,crack_width_mm"]
    lines += [f"{i},{a},{b},{FACET_KIND_NAMES[k]},{w:.7g}" for i, (a, b, k, w) in
              enumerate(zip(cells[:, 0].tolist(), cells[:, 1].tolist(),
                            np.asarray(facet_kind).tolist(),
                            np.asarray(crack_width, dtype=np.float64).tolist()))]
    return "\n".join(lines) + "\n"
