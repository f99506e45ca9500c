"""Meshes shared by the geometry tests (built once per session: C1 takes ~0.2 s)."""

import pytest

from mesocrete import preset
from mesocrete.geometry import build_mesh


@pytest.fixture(scope="session")
def c1_mesh():
    return build_mesh(preset("C1"))


@pytest.fixture(scope="session")
def c2_mesh():
    return build_mesh(preset("C2"))


@pytest.fixture(scope="session")
def c3_mesh():
    return build_mesh(preset("C3"))


@pytest.fixture(scope="session", params=["C2", "C3", "C5-coarse", "C3-few"])
def any_mesh(request, c2_mesh, c3_mesh):
    """Meshes of different shapes and cell counts (down to a few cells across)."""
    if request.param == "C2":
        return c2_mesh
    if request.param == "C3":
        return c3_mesh
    if request.param == "C5-coarse":
        return build_mesh(preset("C5", cell_size_mm=6.0, seed=3))
    return build_mesh(preset("C3", n_cells=10, seed=5))
