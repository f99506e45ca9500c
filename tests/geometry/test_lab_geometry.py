"""The lab tests' geometries (issue 15): the splitting disc and the notched beam."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mesocrete.geometry import build_mesh
from mesocrete.geometry.mesh import SIDE_NOTCH, SIDE_ROUND
from mesocrete.geometry.notch import crosses_notch
from mesocrete.io.arrays import mesh_from_npz, mesh_to_npz
from mesocrete.spec import SpecimenSpec


@pytest.fixture(scope="module")
def disc():
    return build_mesh(SpecimenSpec.model_validate(
        {"loading": {"test": "splitting"}, "geometry": {"width_mm": 60, "cell_size_mm": 2.0}}))


@pytest.fixture(scope="module")
def beam():
    return build_mesh(SpecimenSpec.model_validate(
        {"loading": {"test": "bending"},
         "geometry": {"width_mm": 140, "height_mm": 40, "cell_size_mm": 2.0}}))


def test_the_disc_is_a_disc(disc):
    radius = 30.0
    assert disc.shape == "disc"
    # the outline is the polygon of tangents: its area exceeds the circle's by O(s²/R)
    assert disc.area.sum() == pytest.approx(math.pi * radius**2, rel=5e-3)
    assert disc.area.sum() > math.pi * radius**2
    assert (disc.boundary_side == SIDE_ROUND).all()
    ends = disc.boundary_endpoints.reshape(-1, 2) - radius
    rho = np.hypot(ends[:, 0], ends[:, 1])
    assert rho.min() >= radius * (1 - 1e-9) and rho.max() < radius + 0.2
    # the cells' mean size is the requested one
    assert math.sqrt(disc.area.mean()) == pytest.approx(2.0, rel=0.05)
    # a closed outline: its length is the circle's within the tangent-polygon excess
    assert disc.boundary_length.sum() == pytest.approx(2 * math.pi * radius, rel=5e-3)
    assert disc.stats["achieved_area_fraction"] > 0.3
    assert {p["name"] for p in disc.stats["plates"]} == {"bottom strip", "top strip"}


def test_no_spring_crosses_the_notch(beam):
    x, depth = beam.notch
    assert (x, depth) == (70.0, 20.0)
    assert not crosses_notch(beam, x, depth).any()
    faces = beam.boundary_side == SIDE_NOTCH
    assert faces.sum() >= 2 * depth / 2.0 * 0.8     # both faces, about a cell apart
    # the faces lie on both sides of the notch line, below its tip
    centre = beam.centroid[beam.boundary_cell[faces], 0]
    assert (centre < x).any() and (centre > x).any()
    assert beam.boundary_endpoints[faces][:, :, 1].min() < 2.0
    # the ligament above the tip is intact: some facet link crosses x there
    a = beam.centroid[beam.facet_cells[:, 0]]
    b = beam.centroid[beam.facet_cells[:, 1]]
    assert (((a[:, 0] - x) * (b[:, 0] - x) < 0) & (np.minimum(a[:, 1], b[:, 1]) > depth)).any()


@pytest.mark.parametrize("which", ["disc", "beam"])
def test_archive_round_trip_keeps_shape_and_notch(which, request):
    mesh = request.getfixturevalue(which)
    back = mesh_from_npz(mesh_to_npz(mesh))
    assert back.shape == mesh.shape and back.notch == mesh.notch
    assert back.stats["plates"] == mesh.stats["plates"]
    np.testing.assert_array_equal(back.boundary_side, mesh.boundary_side)
