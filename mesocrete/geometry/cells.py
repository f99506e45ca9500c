"""Area, centroid and polar moment of the cell polygons (rigid-body mass properties).

Vectorised over the CSR polygon arrays: every vertex reference k and the next vertex of
the same cell form one edge, and the shoelace sums are reduced per cell with bincount.
Each cell's terms are taken relative to a reference point inside it (its nucleus) so
that the sums do not lose digits far from the origin.
"""

from __future__ import annotations

import numpy as np


def next_reference(offsets: np.ndarray) -> np.ndarray:
    """(n_refs,) int64: index of the next vertex reference in the same cell (cyclic)."""
    n_refs = int(offsets[-1])
    following = np.arange(1, n_refs + 1, dtype=np.int64)
    following[offsets[1:] - 1] = offsets[:-1]
    return following


def cell_of_reference(offsets: np.ndarray) -> np.ndarray:
    """(n_refs,) int64: the cell each vertex reference belongs to."""
    return np.repeat(np.arange(len(offsets) - 1, dtype=np.int64), np.diff(offsets))


def polygon_properties(vertices: np.ndarray, offsets: np.ndarray, cell_vertices: np.ndarray,
                       reference: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Area (mm²), centroid (mm) and polar moment ∫r²dA about the centroid (mm⁴).

    vertices (n_vertices, 2); offsets (n_cells + 1,); cell_vertices (n_refs,), polygons
    counter-clockwise; reference (n_cells, 2), a point inside each cell.
    Returns area (n_cells,), centroid (n_cells, 2), polar_moment (n_cells,).
    """
    n_cells = len(offsets) - 1
    cell = cell_of_reference(offsets)
    start = vertices[cell_vertices] - reference[cell]
    end = vertices[cell_vertices[next_reference(offsets)]] - reference[cell]
    x0, y0, x1, y1 = start[:, 0], start[:, 1], end[:, 0], end[:, 1]
    cross = x0 * y1 - x1 * y0

    def per_cell(values):
        return np.bincount(cell, weights=values, minlength=n_cells)

    area = 0.5 * per_cell(cross)
    cx = per_cell((x0 + x1) * cross) / (6.0 * area)
    cy = per_cell((y0 + y1) * cross) / (6.0 * area)
    # Second moments about the reference point, then parallel-axis shift to the centroid.
    ixx = per_cell((y0 * y0 + y0 * y1 + y1 * y1) * cross) / 12.0
    iyy = per_cell((x0 * x0 + x0 * x1 + x1 * x1) * cross) / 12.0
    polar = ixx + iyy - area * (cx * cx + cy * cy)
    centroid = np.column_stack([cx, cy]) + reference
    return area, centroid, polar
