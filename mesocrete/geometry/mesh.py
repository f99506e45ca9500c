"""The Mesh: a bounded Voronoi tessellation of the specimen with aggregates assigned.

Struct of arrays with fixed dtypes (STYLE principle 2). Cells are the rigid bodies of the
mechanical model; facets are the common edges of neighbouring cells; boundary edges lie on
the four specimen edges (those on the bottom and top edges touch the loading plates).

Coordinates: x to the right in [0, width], y up in [0, height], mm. A disc (splitting
test) is the one of diameter `width` inscribed in that square.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

PHASE_MORTAR, PHASE_AGGREGATE = 0, 1
PHASE_NAMES = ("mortar", "aggregate")

FACET_MORTAR, FACET_AGGREGATE, FACET_INTERFACE = 0, 1, 2
FACET_KIND_NAMES = ("mortar", "aggregate", "interface")

SIDE_BOTTOM, SIDE_RIGHT, SIDE_TOP, SIDE_LEFT = 0, 1, 2, 3
#: the outline of a disc (splitting test), and the faces of a notch (bending test)
SIDE_ROUND, SIDE_NOTCH = 4, 5
SIDE_NAMES = ("bottom", "right", "top", "left", "round", "notch")


@dataclass(frozen=True)
class Mesh:
    width: float
    height: float
    thickness: float

    # --- vertices and cells -------------------------------------------------------------
    vertices: np.ndarray            # (n_vertices, 2) float64, mm
    cell_vertex_offsets: np.ndarray # (n_cells + 1,) int64: CSR offsets into cell_vertices
    cell_vertices: np.ndarray       # (n_refs,) int64: vertex indices, counter-clockwise
    nuclei: np.ndarray              # (n_cells, 2) float64: Voronoi sites, mm
    centroid: np.ndarray            # (n_cells, 2) float64, mm
    area: np.ndarray                # (n_cells,) float64, mm²
    polar_moment: np.ndarray        # (n_cells,) float64: ∫ r² dA about the centroid, mm⁴
    phase: np.ndarray               # (n_cells,) int8: PHASE_MORTAR or PHASE_AGGREGATE
    aggregate: np.ndarray           # (n_cells,) int32: aggregate id, -1 for mortar
    on_boundary: np.ndarray         # (n_cells,) bool: cell touches a specimen edge

    # --- interior facets (common edge of two cells) -------------------------------------
    facet_cells: np.ndarray         # (n_facets, 2) int64: (cell 1, cell 2), cell 1 < cell 2
    facet_endpoints: np.ndarray     # (n_facets, 2, 2) float64: the edge's two end points
    facet_length: np.ndarray        # (n_facets,) float64: b, mm
    facet_midpoint: np.ndarray      # (n_facets, 2) float64, mm
    facet_normal: np.ndarray        # (n_facets, 2) float64: unit normal from cell 1 to cell 2
    facet_h: np.ndarray             # (n_facets, 2) float64: h1, h2 = distance of each
                                    #   centroid to the edge line, mm
    facet_kind: np.ndarray          # (n_facets,) int8: FACET_MORTAR/AGGREGATE/INTERFACE

    # --- boundary edges (on the specimen outline) ---------------------------------------
    boundary_cell: np.ndarray       # (n_edges,) int64: the cell the edge belongs to
    boundary_side: np.ndarray       # (n_edges,) int8: SIDE_BOTTOM/RIGHT/TOP/LEFT, SIDE_ROUND
                                    #   (disc outline) or SIDE_NOTCH (notch faces)
    boundary_endpoints: np.ndarray  # (n_edges, 2, 2) float64
    boundary_length: np.ndarray     # (n_edges,) float64, mm
    boundary_h: np.ndarray          # (n_edges,) float64: centroid distance to the edge, mm

    # --- aggregates ---------------------------------------------------------------------
    aggregate_diameter: np.ndarray  # (n_aggregates,) float64: nominal class diameter, mm
    aggregate_center_cell: np.ndarray  # (n_aggregates,) int64

    #: Placement report: target/achieved area fraction, per-class target/placed counts,
    #: minimum cell area ratio, warnings (plain JSON-able values).
    stats: dict = field(default_factory=dict)

    # --- added by the geometry generator (optional, so hand-built meshes need not fill them)
    facet_vertices: np.ndarray = field(
        default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    #   (n_facets, 2) int64: vertex indices of facet_endpoints (same order)
    boundary_vertices: np.ndarray = field(
        default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    #   (n_edges, 2) int64: vertex indices of boundary_endpoints (same order)
    #: "rectangle", or "disc" (splitting: the disc of diameter `width` in the square)
    shape: str = "rectangle"
    #: (x, depth) of a notch cut from the bottom face (bending), or None
    notch: tuple[float, float] | None = None

    @property
    def n_cells(self) -> int:
        return len(self.area)

    @property
    def n_facets(self) -> int:
        return len(self.facet_length)

    @property
    def n_aggregates(self) -> int:
        return len(self.aggregate_diameter)

    def cell_polygon(self, i: int) -> np.ndarray:
        """(k, 2) vertices of cell i, counter-clockwise."""
        lo, hi = self.cell_vertex_offsets[i], self.cell_vertex_offsets[i + 1]
        return self.vertices[self.cell_vertices[lo:hi]]
