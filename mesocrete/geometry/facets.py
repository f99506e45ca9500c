"""Facets (common edges of neighbouring cells) and boundary edges (paper §3, Fig. 9).

Derived from the polygon edges themselves rather than from Qhull's ridge list: an edge
(vertex pair) used by two cells is an interior facet, an edge used by one cell lies on
the specimen outline. The facets are then consistent with the polygons by construction,
and an edge used once but not on the outline means the tessellation is broken (raised).

Geometry per facet, with cell 1 < cell 2 and the end points in cell 1's
counter-clockwise order a → b:
- length b = |b − a|, midpoint (a + b)/2;
- unit normal n = (b − a)⊥ pointing out of cell 1, i.e. from cell 1 to cell 2;
- h1 = (a − c1)·n, h2 = (c2 − a)·n: the perpendicular distances of the centroids to the
  edge line, so that h1 + h2 = (c2 − c1)·n exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .cells import cell_of_reference, next_reference
from .mesh import SIDE_BOTTOM, SIDE_RIGHT, SIDE_TOP
from .outline import Outline, Rectangle


@dataclass(frozen=True)
class Facets:
    """Interior facets and boundary edges, shapes as in `Mesh`."""

    cells: np.ndarray          # (n_facets, 2) int64
    endpoints: np.ndarray      # (n_facets, 2, 2) float64
    length: np.ndarray         # (n_facets,)
    midpoint: np.ndarray       # (n_facets, 2)
    normal: np.ndarray         # (n_facets, 2)
    h: np.ndarray              # (n_facets, 2)
    boundary_cell: np.ndarray      # (n_edges,) int64
    boundary_side: np.ndarray      # (n_edges,) int8
    boundary_endpoints: np.ndarray  # (n_edges, 2, 2)
    boundary_length: np.ndarray    # (n_edges,)
    boundary_h: np.ndarray         # (n_edges,)
    vertices: np.ndarray           # (n_facets, 2) int64: vertex indices of endpoints
    boundary_vertices: np.ndarray  # (n_edges, 2) int64


def build_facets(vertices: np.ndarray, offsets: np.ndarray, cell_vertices: np.ndarray,
                 centroid: np.ndarray, width: float, height: float,
                 outline: Outline | None = None) -> Facets:
    """Facets and boundary edges of a counter-clockwise CSR polygon tessellation."""
    outline = outline if outline is not None else Rectangle(width, height)
    cell = cell_of_reference(offsets)
    start = cell_vertices
    end = cell_vertices[next_reference(offsets)]
    n_vertices = len(vertices)
    key = np.minimum(start, end) * n_vertices + np.maximum(start, end)
    order = np.argsort(key, kind="stable")
    key_sorted = key[order]

    first = np.ones(len(key_sorted), dtype=bool)
    first[1:] = key_sorted[1:] != key_sorted[:-1]
    group_start = np.flatnonzero(first)
    group_size = np.diff(np.append(group_start, len(key_sorted)))
    if (group_size > 2).any():
        raise RuntimeError("tessellation: an edge is shared by more than two cells")

    # --- interior facets: edges used twice ----------------------------------------------
    pair = group_start[group_size == 2]
    ref_a, ref_b = order[pair], order[pair + 1]
    cell_a, cell_b = cell[ref_a], cell[ref_b]
    swap = cell_a > cell_b
    ref_1 = np.where(swap, ref_b, ref_a)     # reference of the edge in cell 1's polygon
    cell_1 = np.where(swap, cell_b, cell_a)
    cell_2 = np.where(swap, cell_a, cell_b)
    sort = np.lexsort((cell_2, cell_1))
    ref_1, cell_1, cell_2 = ref_1[sort], cell_1[sort], cell_2[sort]

    a = vertices[start[ref_1]]
    b = vertices[end[ref_1]]
    tangent = b - a
    length = np.hypot(tangent[:, 0], tangent[:, 1])
    normal = np.column_stack([tangent[:, 1], -tangent[:, 0]]) / length[:, None]
    h1 = np.einsum("ij,ij->i", a - centroid[cell_1], normal)
    h2 = np.einsum("ij,ij->i", centroid[cell_2] - a, normal)

    # --- boundary edges: edges used once ------------------------------------------------
    single = order[group_start[group_size == 1]]
    boundary_cell = cell[single]
    boundary_pair = np.column_stack([start[single], end[single]])
    p = vertices[boundary_pair[:, 0]]
    q = vertices[boundary_pair[:, 1]]
    side = outline.sides(p, q)
    if (side < 0).any():
        raise RuntimeError(
            f"tessellation: {int((side < 0).sum())} open edges are not on the specimen outline")
    midpoint = 0.5 * (p + q)
    along = outline.along(side, midpoint)
    sort = np.lexsort((along, side))
    boundary_cell, side, p, q = boundary_cell[sort], side[sort], p[sort], q[sort]
    boundary_pair = boundary_pair[sort]
    c = centroid[boundary_cell]
    if outline.shape == "rectangle":
        boundary_h = np.select(
            [side == SIDE_BOTTOM, side == SIDE_RIGHT, side == SIDE_TOP],
            [c[:, 1], width - c[:, 0], height - c[:, 1]], default=c[:, 0])
    else:
        boundary_h = distance_to_line(c, p, q)

    return Facets(
        cells=np.column_stack([cell_1, cell_2]).astype(np.int64),
        endpoints=np.stack([a, b], axis=1),
        length=length,
        midpoint=0.5 * (a + b),
        normal=normal,
        h=np.column_stack([h1, h2]),
        boundary_cell=boundary_cell.astype(np.int64),
        boundary_side=side,
        boundary_endpoints=np.stack([p, q], axis=1),
        boundary_length=np.hypot(*(q - p).T),
        boundary_h=boundary_h,
        vertices=np.column_stack([start[ref_1], end[ref_1]]).astype(np.int64),
        boundary_vertices=boundary_pair.astype(np.int64),
    )


def distance_to_line(point: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(n,) distance of each point to the line through p and q (all (n, 2), mm)."""
    tangent = q - p
    cross = tangent[:, 0] * (point[:, 1] - p[:, 1]) - tangent[:, 1] * (point[:, 0] - p[:, 0])
    return np.abs(cross) / np.hypot(tangent[:, 0], tangent[:, 1])
