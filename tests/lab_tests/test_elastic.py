"""Each lab test's boundary conditions are exact: in the elastic range both solution
methods give the sparse direct solution of the same network, plates and supports as the
test defines them (issue 15)."""

from __future__ import annotations

import numpy as np
import pytest

from mesocrete.geometry import build_mesh
from mesocrete.mechanics.explicit import ExplicitMethod
from mesocrete.mechanics.implicit import ImplicitMethod
from mesocrete.mechanics.network import build_network
from mesocrete.mechanics.state import SolverState
from mesocrete.mechanics.stiffness import free_dofs

from .conftest import exact_elastic, normal_deformation, small_spec

#: Control displacement as a fraction of the one at which the first spring cracks.
ELASTIC_FRACTION = 0.3

CASES = [("tension", "explicit"), ("tension", "implicit"),
         ("splitting", "explicit"), ("splitting", "implicit"),
         ("bending", "explicit"), ("bending", "implicit"),
         ("biaxial", "explicit"), ("compression", "implicit")]


def _elastic_control(network):
    """A control displacement at which every spring stays well within its strength: the
    largest normal force per unit control (either sign, from the exact solve) against
    the tensile strength."""
    exact, _, _ = exact_elastic(network, 1.0)
    points = slice(0, 2 * network.n_facets)
    per_unit = np.max(np.abs(normal_deformation(network, exact)[points])
                      * network.per_spring(network.kn)[points]
                      / network.per_spring(network.tensile_force)[points])
    return ELASTIC_FRACTION / per_unit


#: Plates whose elastic answer is one linear solve: no-slip (bonded) strips and plates,
#: and for bending a frictionless loading head and roller beside the bonded pin (a
#: friction contact that slips is not linear).
PLATES = {"splitting": {"restraint": "bonded"}, "biaxial": {"restraint": "bonded"},
          "bending": {"friction_coefficient": 0.0}, "compression": {"restraint": "bonded"},
          "tension": {}}


@pytest.mark.parametrize("test, method", CASES)
def test_elastic_response_is_the_sparse_direct_solution(test, method):
    spec = small_spec(test, solver={"method": method, "tolerance": 1e-9,
                                    "max_iterations": 400_000, "residual_tolerance": 1e-10},
                      plates=PLATES[test])
    mesh = build_mesh(spec)
    network = build_network(mesh, spec)
    control = _elastic_control(network)
    exact, exact_reaction, exact_pushed = exact_elastic(network, control)
    state = SolverState.zeros(network)
    solver = (ImplicitMethod if method == "implicit" else ExplicitMethod)(network, spec, state)
    outcome = solver.advance(control, 0.0)
    assert outcome.converged
    assert not state.failed.any(), "the check must stay elastic"
    reaction = network.control_reaction(state.body_force)
    free = free_dofs(network)
    field = state.displacement.reshape(-1)[free]
    reaction_error = abs(reaction / exact_reaction - 1)
    field_error = np.linalg.norm(field - exact[free]) / np.linalg.norm(exact[free])
    print(f"{test}/{method}: {mesh.n_cells} cells, reaction error {reaction_error:.1e}, "
          f"field error {field_error:.1e}")
    assert reaction > 0, "the control reaction resists the loading"
    assert reaction_error < 1e-7
    assert field_error < 1e-6
    if network.servo_body >= 0:
        pushed = -float(np.dot(network.servo_direction, state.body_force[network.servo_body]))
        assert pushed == pytest.approx(exact_pushed, rel=1e-4)
        assert pushed == pytest.approx(network.servo_ratio * reaction, rel=1e-5)
