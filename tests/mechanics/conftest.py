"""Small specimens and an exact elastic reference for the solver tests."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from mesocrete.geometry import build_mesh
from mesocrete.mechanics.network import build_network
from mesocrete.mechanics.stiffness import assemble_stiffness, free_dofs
from mesocrete.spec import SpecimenSpec


def small_spec(aggregates: bool = False, **sections) -> SpecimenSpec:
    data = {
        "geometry": {"width_mm": 20.0, "height_mm": 40.0, "cell_size_mm": 2.0, "seed": 3},
        "aggregates": {"enabled": aggregates,
                       "grading": [{"diameter_mm": 6.0, "percent": 50.0},
                                   {"diameter_mm": 8.0, "percent": 50.0}]},
        "plates": {"restraint": "bonded"},
    }
    for key, value in sections.items():
        data[key] = {**data.get(key, {}), **value}
    return SpecimenSpec.model_validate(data)


def exact_elastic(network, plate_displacement: float):
    """spsolve of the same network with the top plate moved down by plate_displacement."""
    stiffness = assemble_stiffness(network)
    size = 3 * network.n_bodies
    u = np.zeros(size)
    u[3 * network.top_plate + 1] = -plate_displacement
    free = free_dofs(network)
    prescribed = np.setdiff1d(np.arange(size), free)
    rhs = -stiffness[free][:, prescribed] @ u[prescribed]
    u[free] = spla.spsolve(stiffness[free][:, free].tocsc(), rhs)
    reaction = -(stiffness @ u)[3 * network.top_plate + 1]
    return u, reaction, stiffness


@pytest.fixture(scope="session")
def mortar_network():
    spec = small_spec(aggregates=False)
    mesh = build_mesh(spec)
    return spec, mesh, build_network(mesh, spec)


@pytest.fixture(scope="session")
def aggregate_network():
    spec = small_spec(aggregates=True)
    mesh = build_mesh(spec)
    assert mesh.n_aggregates > 0
    return spec, mesh, build_network(mesh, spec)
