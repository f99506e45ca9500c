"""Mesh JSON layouts (DESIGN §6 contract) and the writer."""

import json

import numpy as np

from mesocrete.geometry.mesh import FACET_KIND_NAMES
from mesocrete.io import mesh_to_compact_dict, mesh_to_dict, write_mesh_json
from mesocrete.io.mesh_json import COORDINATE_DECIMALS


def test_nested_layout_holds_the_contract_fields(c2_mesh):
    m = c2_mesh
    data = json.loads(json.dumps(mesh_to_dict(m), allow_nan=False))
    assert data["width"] == 50.0 and data["height"] == 100.0
    cells, facets = data["cells"], data["facets"]
    assert len(cells["polygons"]) == len(cells["phase"]) == len(cells["aggregate"]) == m.n_cells
    assert set(cells["phase"]) == {"mortar", "aggregate"}
    for phase, aggregate in zip(cells["phase"], cells["aggregate"]):
        assert (phase == "mortar") == (aggregate == -1)
    np.testing.assert_allclose(np.array(cells["polygons"][5]), m.cell_polygon(5),
                               atol=10.0**-COORDINATE_DECIMALS)
    assert len(cells["centroid"]) == m.n_cells
    assert facets["cells"] == m.facet_cells.tolist()
    assert facets["kind"] == [FACET_KIND_NAMES[k] for k in m.facet_kind]
    assert np.array(facets["endpoints"]).shape == (m.n_facets, 2, 2)
    boundary = data["boundary"]
    assert len(boundary["cell"]) == len(boundary["side"]) == len(m.boundary_cell)
    assert set(boundary["side"]) == {"bottom", "right", "top", "left"}
    bottom, top = data["plates"]
    assert bottom["y"] + bottom["height"] == 0.0 and top["y"] == m.height
    assert bottom["x"] <= 0 and bottom["x"] + bottom["width"] >= m.width
    assert data["stats"] == m.stats


def test_compact_layout_rebuilds_the_same_polygons(c2_mesh):
    m = c2_mesh
    data = json.loads(json.dumps(mesh_to_compact_dict(m), allow_nan=False))
    vertices = np.array(data["vertices"]).reshape(-1, 2)
    offsets = data["cells"]["vertex_offsets"]
    indices = data["cells"]["vertex_indices"]
    for i in (0, 17, m.n_cells - 1):
        polygon = vertices[indices[offsets[i]:offsets[i + 1]]]
        np.testing.assert_allclose(polygon, m.cell_polygon(i), atol=10.0**-COORDINATE_DECIMALS)
    facet_vertices = np.array(data["facets"]["vertex_indices"]).reshape(-1, 2)
    np.testing.assert_allclose(vertices[facet_vertices], m.facet_endpoints,
                               atol=10.0**-COORDINATE_DECIMALS)
    names = data["facets"]["kind_names"]
    assert [names[k] for k in data["facets"]["kind"]] == [FACET_KIND_NAMES[k] for k in m.facet_kind]
    assert len(data["facets"]["cells"]) == 2 * m.n_facets
    assert len(json.dumps(data)) < 0.6 * len(json.dumps(mesh_to_dict(m)))


def test_compact_layout_of_a_hand_built_mesh_without_vertex_indices(c3_mesh):
    import dataclasses
    bare = dataclasses.replace(c3_mesh, facet_vertices=np.zeros((0, 2), dtype=np.int64),
                               boundary_vertices=np.zeros((0, 2), dtype=np.int64))
    data = mesh_to_compact_dict(bare)
    assert len(data["facets"]["endpoints"]) == 4 * bare.n_facets


def test_write_mesh_json_round_trip(tmp_path, c3_mesh):
    path = write_mesh_json(c3_mesh, tmp_path / "out" / "mesh.json")
    data = json.loads(path.read_text())
    assert data["layout"] == "nested" and data["n_cells"] == c3_mesh.n_cells
    path = write_mesh_json(c3_mesh, tmp_path / "compact.json", compact=True)
    assert json.loads(path.read_text())["layout"] == "compact"
