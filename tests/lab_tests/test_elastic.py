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
from mesocrete.mechanics.rate import first_cracking_control
from mesocrete.mechanics.state import SolverState
from mesocrete.mechanics.stiffness import assemble_stiffness, first_load_stiffness, free_dofs
from mesocrete.simulation import simulate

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


def test_the_rate_methods_first_cracking_lets_the_beams_roller_and_head_slide():
    """The rate method's speed comes from the control at which the elastic beam first
    cracks (rate.first_cracking_control). With the frictionless roller and head held
    sideways (assemble_stiffness) the beam is an arch whose thrust compresses the notch:
    it cracked there at 2.4× the exact contact solution's control. first_load_stiffness
    lets them slide; what is left is the contact points that lift off under the load
    (4 of this beam's 8), which the exact solution takes out and it keeps."""
    spec = small_spec("bending")
    network = build_network(build_mesh(spec), spec)
    stiffness = first_load_stiffness(network)
    exact, _, _ = exact_elastic(network, 1.0)
    exact_control = first_cracking_control(network, stiffness, unit_field=exact.reshape(-1, 3))
    control = first_cracking_control(network, stiffness)
    held = first_cracking_control(network, assemble_stiffness(network))
    print(f"first cracking: exact {exact_control:.4g} mm, first_load_stiffness "
          f"{control:.4g}, every contact held {held:.4g}")
    assert control == pytest.approx(exact_control, rel=0.05)
    assert held > 2 * exact_control    # the arch: what the check above tells apart


def test_a_specimen_between_frictionless_plates_keeps_its_contacts_shear_for_the_analysis():
    """Between two frictionless plates a compression specimen may slide sideways as a
    whole: without the contacts' shear its stiffness would be singular. Then the rate
    method's elastic analysis keeps the shear (as before), and the run goes on; where a
    plate still holds it (the biaxial test's four, at μ = 0) the shear goes."""
    loose = small_spec("compression", plates={"friction_coefficient": 0.0},
                       solver={"method": "rate"}, loading={"deliver": "peak"})
    network = build_network(build_mesh(loose), loose)
    assert (first_load_stiffness(network) != assemble_stiffness(network)).nnz == 0
    assert simulate(loose).summary["peak_stress_mpa"] > 0
    square = small_spec("biaxial", plates={"friction_coefficient": 0.0})
    boxed = build_network(build_mesh(square), square)
    assert (first_load_stiffness(boxed) != assemble_stiffness(boxed)).nnz > 0


def test_an_elastic_biaxial_rate_run_is_its_static_solution_at_every_point():
    """While nothing cracks, the rate method's bodies follow the elastic field at the
    plates' speed, the biaxial servo plate with them (rate.unit_control_field with the
    servo's push): every curve point, from the first on, is the sparse direct solution
    with σ2 = stress_ratio × σ1, up to the 7 of 110 contact points that lift off in the
    exact solution and stay in the field (measured: the secant 9e-5 from it at the
    first point, 8e-6 from the tenth; the plates' imbalance at most 2.4e-4). Started
    from rest without the servo in the field (before 0.13.0): 6.5e-4 and 2.2e-3."""
    spec = small_spec("biaxial", plates=PLATES["biaxial"], solver={"method": "rate"},
                      materials={"mortar": {"tensile_strength_mpa": 50.0}},
                      loading={"deliver": "peak", "max_strain": 0.001, "n_frames": 0})
    network = build_network(build_mesh(spec), spec)
    result = simulate(spec)
    curve = result.curve
    assert curve["n_cracked"][-1] == 0 and len(curve["strain"]) > 40
    _, exact_reaction, _ = exact_elastic(network, 1.0)
    secant = curve["force_n"] / curve["displacement_mm"] / exact_reaction - 1.0
    print(f"secant from the exact one: at most {np.abs(secant).max():.1e}; imbalance at "
          f"most {curve['reaction_imbalance'].max():.1e}")
    assert np.abs(secant).max() < 2e-4
    assert np.abs(curve["lateral_stress_mpa"] / curve["stress_mpa"] - 1.0).max() < 2e-4
    assert curve["reaction_imbalance"].max() < 1e-3
    assert result.summary["quasi_static"]["flagged_points"] == 0
