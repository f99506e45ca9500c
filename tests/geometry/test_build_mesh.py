"""Properties of the bounded Voronoi mesh: partition, polygons, facets, boundary, cells."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from mesocrete import preset
from mesocrete.geometry import MIN_CELL_AREA_RATIO, build_mesh
from mesocrete.geometry.mesh import SIDE_BOTTOM, SIDE_LEFT, SIDE_RIGHT, SIDE_TOP

ARRAY_FIELDS = [
    "vertices", "cell_vertex_offsets", "cell_vertices", "nuclei", "centroid", "area",
    "polar_moment", "phase", "aggregate", "on_boundary", "facet_cells", "facet_endpoints",
    "facet_length", "facet_midpoint", "facet_normal", "facet_h", "facet_kind",
    "boundary_cell", "boundary_side", "boundary_endpoints", "boundary_length",
    "boundary_h", "aggregate_diameter", "aggregate_center_cell", "facet_vertices",
    "boundary_vertices",
]

DTYPES = {
    "cell_vertex_offsets": np.int64, "cell_vertices": np.int64, "phase": np.int8,
    "aggregate": np.int32, "on_boundary": np.bool_, "facet_cells": np.int64,
    "facet_kind": np.int8, "boundary_cell": np.int64, "boundary_side": np.int8,
    "aggregate_center_cell": np.int64, "vertices": np.float64, "area": np.float64,
}


def polygon_edges(mesh):
    """(cell, start vertex, end vertex) of every polygon edge, in CCW order."""
    offsets = mesh.cell_vertex_offsets
    following = np.arange(1, offsets[-1] + 1)
    following[offsets[1:] - 1] = offsets[:-1]
    cell = np.repeat(np.arange(mesh.n_cells), np.diff(offsets))
    return cell, mesh.cell_vertices, mesh.cell_vertices[following]


def test_fields_have_the_documented_shapes_and_dtypes(any_mesh):
    m = any_mesh
    n, f, e = m.n_cells, m.n_facets, len(m.boundary_cell)
    shapes = {"centroid": (n, 2), "area": (n,), "polar_moment": (n,), "phase": (n,),
              "aggregate": (n,), "on_boundary": (n,), "nuclei": (n, 2),
              "cell_vertex_offsets": (n + 1,), "facet_cells": (f, 2),
              "facet_endpoints": (f, 2, 2), "facet_length": (f,), "facet_midpoint": (f, 2),
              "facet_normal": (f, 2), "facet_h": (f, 2), "facet_kind": (f,),
              "facet_vertices": (f, 2), "boundary_side": (e,), "boundary_endpoints": (e, 2, 2),
              "boundary_length": (e,), "boundary_h": (e,), "boundary_vertices": (e, 2),
              "aggregate_center_cell": (m.n_aggregates,)}
    for name, shape in shapes.items():
        assert getattr(m, name).shape == shape, name
    for name, dtype in DTYPES.items():
        assert getattr(m, name).dtype == dtype, name


def test_cells_partition_the_specimen(any_mesh):
    m = any_mesh
    assert (m.area > 0).all()
    assert abs(m.area.sum() - m.width * m.height) / (m.width * m.height) < 1e-9


def test_polygons_are_convex_and_counter_clockwise(any_mesh):
    m = any_mesh
    cell, start, end = polygon_edges(m)
    edge = m.vertices[end] - m.vertices[start]
    offsets = m.cell_vertex_offsets
    following = np.arange(1, offsets[-1] + 1)
    following[offsets[1:] - 1] = offsets[:-1]
    turn = edge[:, 0] * edge[following, 1] - edge[:, 1] * edge[following, 0]
    scale = (m.width * m.height / m.n_cells)
    assert (turn > -1e-12 * scale).all()
    # Positive total turn ⇒ CCW; convex ⇒ each cell's edges wind exactly once.
    angle = np.arctan2(edge[:, 1], edge[:, 0])
    step = np.mod(angle[following] - angle, 2 * np.pi)
    winding = np.bincount(cell, weights=step, minlength=m.n_cells)
    np.testing.assert_allclose(winding, 2 * np.pi, rtol=1e-9)


def test_no_repeated_or_near_coincident_vertices(any_mesh):
    m = any_mesh
    cell, start, end = polygon_edges(m)
    assert (start != end).all()
    spacing = np.sqrt(m.width * m.height / m.n_cells)
    assert len(cKDTree(m.vertices).query_pairs(1e-7 * spacing)) == 0
    # every vertex is used by some cell
    assert np.array_equal(np.unique(m.cell_vertices), np.arange(len(m.vertices)))


def test_every_polygon_edge_is_one_facet_or_one_boundary_edge(any_mesh):
    m = any_mesh
    cell, start, end = polygon_edges(m)
    directed = {(int(a), int(b)): int(c) for c, a, b in zip(cell, start, end)}
    assert len(directed) == len(cell)        # no directed edge twice
    seen = set()
    for (c1, c2), (a, b) in zip(m.facet_cells.tolist(), m.facet_vertices.tolist()):
        assert c1 < c2
        assert directed[(a, b)] == c1 and directed[(b, a)] == c2
        seen.update([(a, b), (b, a)])
    for c, (a, b) in zip(m.boundary_cell.tolist(), m.boundary_vertices.tolist()):
        assert directed[(a, b)] == c
        assert (b, a) not in directed
        seen.add((a, b))
    assert seen == set(directed)
    np.testing.assert_array_equal(m.vertices[m.facet_vertices], m.facet_endpoints)
    np.testing.assert_array_equal(m.vertices[m.boundary_vertices], m.boundary_endpoints)
    pairs = {tuple(p) for p in m.facet_cells.tolist()}
    assert len(pairs) == m.n_facets           # two convex cells share at most one edge


def test_boundary_edges_lie_exactly_on_the_specimen_edges(any_mesh):
    m = any_mesh
    p, q = m.boundary_endpoints[:, 0], m.boundary_endpoints[:, 1]
    for side, column, value in [(SIDE_BOTTOM, 1, 0.0), (SIDE_TOP, 1, m.height),
                                (SIDE_LEFT, 0, 0.0), (SIDE_RIGHT, 0, m.width)]:
        on = m.boundary_side == side
        assert on.any()
        assert (p[on, column] == value).all() and (q[on, column] == value).all()
        length = m.height if column == 0 else m.width
        assert m.boundary_length[on].sum() == pytest.approx(length, rel=1e-12)
    # all vertices inside the closed rectangle, exactly
    assert (m.vertices >= 0).all()
    assert (m.vertices[:, 0] <= m.width).all() and (m.vertices[:, 1] <= m.height).all()
    corners = {(0.0, 0.0), (m.width, 0.0), (m.width, m.height), (0.0, m.height)}
    assert corners <= {tuple(v) for v in m.vertices.tolist()}


def test_on_boundary_marks_exactly_the_cells_with_boundary_edges(any_mesh):
    m = any_mesh
    expected = np.zeros(m.n_cells, dtype=bool)
    expected[m.boundary_cell] = True
    np.testing.assert_array_equal(m.on_boundary, expected)


def test_facet_geometry(any_mesh):
    m = any_mesh
    a, b = m.facet_endpoints[:, 0], m.facet_endpoints[:, 1]
    np.testing.assert_allclose(m.facet_length, np.linalg.norm(b - a, axis=1), rtol=1e-12)
    np.testing.assert_allclose(m.facet_midpoint, 0.5 * (a + b), rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(m.facet_normal, axis=1), 1.0, rtol=1e-12)
    tangent = (b - a) / m.facet_length[:, None]
    assert np.abs((tangent * m.facet_normal).sum(axis=1)).max() < 1e-12
    c1, c2 = m.centroid[m.facet_cells[:, 0]], m.centroid[m.facet_cells[:, 1]]
    # h1 + h2 is the centroid-to-centroid vector projected on the normal
    projected = ((c2 - c1) * m.facet_normal).sum(axis=1)
    np.testing.assert_allclose(m.facet_h.sum(axis=1), projected, rtol=1e-9, atol=1e-12)
    assert (m.facet_h > 0).all()
    # h is the perpendicular distance to the edge line
    np.testing.assert_allclose(m.facet_h[:, 0], np.abs(((c1 - a) * m.facet_normal).sum(axis=1)),
                               rtol=1e-9)
    # the normal points from cell 1 towards cell 2
    assert (projected > 0).all()
    spacing = np.sqrt(m.width * m.height / m.n_cells)
    assert m.facet_length.min() > 1e-6 * spacing


def test_boundary_h_is_the_centroid_distance_to_its_edge(any_mesh):
    m = any_mesh
    c = m.centroid[m.boundary_cell]
    distance = np.choose(m.boundary_side.astype(int),
                         [c[:, 1], m.width - c[:, 0], m.height - c[:, 1], c[:, 0]])
    np.testing.assert_allclose(m.boundary_h, distance, rtol=1e-12)
    assert (m.boundary_h > 0).all()


def test_mass_properties_match_a_triangle_fan(c2_mesh):
    m = c2_mesh
    for i in range(0, m.n_cells, 97):
        polygon = m.cell_polygon(i)
        o = polygon[0]
        area = centroid_sum = 0.0
        polar_origin = 0.0
        for p, q in zip(polygon[1:-1], polygon[2:]):
            u, v = p - o, q - o
            t = 0.5 * (u[0] * v[1] - u[1] * v[0])
            g = (o + p + q) / 3
            area += t
            centroid_sum = centroid_sum + t * g
            # ∫|x|² dA over the triangle (a, b, c) = A/6·(a·a + b·b + c·c + a·b + b·c + c·a)
            polar_origin += t / 6 * (o @ o + p @ p + q @ q + o @ p + p @ q + q @ o)
        centroid = centroid_sum / area
        assert m.area[i] == pytest.approx(area, rel=1e-10)
        np.testing.assert_allclose(m.centroid[i], centroid, rtol=1e-10)
        assert m.polar_moment[i] == pytest.approx(polar_origin - area * centroid @ centroid,
                                                  rel=1e-7)


def test_centroids_and_nuclei_are_inside_their_cells(c2_mesh):
    m = c2_mesh
    cell = np.repeat(np.arange(m.n_cells), np.diff(m.cell_vertex_offsets))
    offsets = m.cell_vertex_offsets
    following = np.arange(1, offsets[-1] + 1)
    following[offsets[1:] - 1] = offsets[:-1]
    a = m.vertices[m.cell_vertices]
    b = m.vertices[m.cell_vertices[following]]
    for point in (m.centroid, m.nuclei):
        p = point[cell]
        side = (b[:, 0] - a[:, 0]) * (p[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (p[:, 0] - a[:, 0])
        assert (side > 0).all()


def test_no_cell_is_smaller_than_the_documented_ratio(c1_mesh, c2_mesh, c3_mesh):
    for m in (c1_mesh, c2_mesh, c3_mesh):
        ratio = m.area.min() / m.area.mean()
        assert ratio >= MIN_CELL_AREA_RATIO
        assert m.stats["min_cell_area_ratio"] == pytest.approx(ratio)


def test_cell_count_follows_cell_size_and_n_cells():
    m = build_mesh(preset("C2", cell_size_mm=1.5, seed=4))
    assert abs(m.n_cells / (50 * 100 / 1.5**2) - 1) < 0.03
    m = build_mesh(preset("C3", n_cells=600, seed=4))
    assert abs(m.n_cells / 600 - 1) < 0.04


def test_same_seed_is_byte_identical_other_seed_differs():
    first = build_mesh(preset("C2", seed=21))
    again = build_mesh(preset("C2", seed=21))
    other = build_mesh(preset("C2", seed=22))
    for name in ARRAY_FIELDS:
        assert getattr(first, name).tobytes() == getattr(again, name).tobytes(), name
    assert first.stats == again.stats
    assert first.nuclei.shape != other.nuclei.shape or not np.array_equal(first.nuclei, other.nuclei)
    assert first.aggregate.tobytes() != other.aggregate.tobytes()


def test_tiny_and_slender_specimens_still_mesh():
    for spec in (preset("C3", n_cells=4, seed=1), preset("C5", n_cells=8, seed=195),
                 preset("C5", n_cells=8, seed=207)):
        m = build_mesh(spec)
        assert abs(m.area.sum() - m.width * m.height) < 1e-9 * m.width * m.height
        assert m.n_facets >= 1 and len(m.boundary_cell) >= 4


@pytest.mark.parametrize("failing", [1, 2])
def test_voronoi_fallbacks_give_the_same_kind_of_tessellation(monkeypatch, failing):
    """Force the first (band) or first two (band, all mirrored) attempts to fail: the
    wider mirroring and the joggled triangulation must still give a valid partition."""
    from mesocrete.geometry import voronoi
    from mesocrete.geometry.cells import polygon_properties
    from mesocrete.geometry.facets import build_facets
    from mesocrete.geometry.sampling import sample_nuclei

    real = voronoi._original_regions
    calls = []

    def failing_first(nuclei, outline, band, options):
        calls.append(options)
        if len(calls) <= failing:
            raise voronoi._OpenCell("forced")
        return real(nuclei, outline, band, options)

    monkeypatch.setattr(voronoi, "_original_regions", failing_first)
    nuclei, spacing = sample_nuclei(25.0, 50.0, 2.0, seed=0)
    vertices, offsets, cell_vertices = voronoi.bounded_voronoi(nuclei, 25.0, 50.0, spacing)
    area, centroid, _ = polygon_properties(vertices, offsets, cell_vertices, nuclei)
    facets = build_facets(vertices, offsets, cell_vertices, centroid, 25.0, 50.0)
    assert len(calls) == failing + 1
    assert abs(area.sum() - 1250.0) < 1e-9 * 1250.0 and (area > 0).all()
    assert (facets.h > 0).all() and facets.boundary_length.sum() == pytest.approx(150.0)
