"""The explicit solver against exact answers in the elastic range (issue 3)."""

from __future__ import annotations

import numpy as np
import pytest

from mesocrete.mechanics import kernels
from mesocrete.mechanics.explicit import check_status, relax, spring_pass
from mesocrete.mechanics.state import SolverError, SolverState
from mesocrete.mechanics.stiffness import TimeStep, free_dofs, stable_time_step

from .conftest import exact_elastic

STRAIN = 1e-4  # far below cracking (f_t/E ≈ 1.6e-4 for the springs, stress ≈ 2 MPa)


def relax_to(network, spec, plate_displacement, tolerance=1e-9, ramp_steps=200,
             reaction_floor=0.0):
    """Relax from rest to convergence; returns (state, steps, residual ratio)."""
    timestep = stable_time_step(network, spec)
    state = SolverState.zeros(network)
    steps, status, ratio = relax(
        network, state, timestep, max_steps=ramp_steps + 200_000, ramp_steps=ramp_steps,
        plate_step=plate_displacement / ramp_steps, tolerance=tolerance,
        reaction_floor=reaction_floor, check_every=20, damping=spec.solver.damping)
    check_status(status, steps, timestep)
    assert status == kernels.STATUS_CONVERGED, f"not converged after {steps} steps ({ratio:.2e})"
    return state, steps, ratio


@pytest.mark.parametrize("which", ["mortar_network", "aggregate_network"])
def test_matches_sparse_direct_solution(which, request):
    spec, mesh, network = request.getfixturevalue(which)
    plate_displacement = STRAIN * mesh.height
    exact, exact_reaction, _ = exact_elastic(network, plate_displacement)
    state, steps, _ = relax_to(network, spec, plate_displacement)
    reaction = state.body_force[network.top_plate, 1]
    free = free_dofs(network)
    field = state.displacement.reshape(-1)[free]
    reaction_error = abs(reaction / exact_reaction - 1)
    field_error = np.linalg.norm(field - exact[free]) / np.linalg.norm(exact[free])
    print(f"{which}: {mesh.n_cells} cells, {steps} steps, reaction error {reaction_error:.2e}, "
          f"displacement error {field_error:.2e}")
    assert reaction_error < 1e-4
    assert field_error < 1e-3


def test_reaction_floor_sets_the_criterion_scale(mortar_network):
    """After the peak the solver passes the peak reaction as the floor of the criterion's
    scale: relaxation stops once the out-of-balance norm is below tolerance × the floor,
    sooner than with the (smaller) present reaction."""
    spec, mesh, network = mortar_network
    plate_displacement = STRAIN * mesh.height
    _, exact_reaction, _ = exact_elastic(network, plate_displacement)
    tolerance = 1e-6
    outcomes = {}
    for floor in (0.0, 10.0 * abs(exact_reaction)):
        state, steps, ratio = relax_to(network, spec, plate_displacement, tolerance=tolerance,
                                       reaction_floor=floor)
        residual = float(np.sqrt(np.sum(state.residual_sq[network.free])))
        scale = max(abs(state.body_force[network.top_plate, 1]), floor)
        assert ratio == pytest.approx(residual / scale, rel=1e-12)
        assert ratio <= tolerance
        outcomes[floor] = (steps, residual)
    (steps_plain, residual_plain), (steps_floor, residual_floor) = outcomes.values()
    assert steps_floor < steps_plain
    # Stopped on the floor's scale: looser than the present reaction's, within the floor's.
    assert tolerance * abs(exact_reaction) < residual_floor <= tolerance * 10 * abs(exact_reaction)
    assert residual_plain <= tolerance * abs(exact_reaction) * (1 + 1e-3)


def test_energy_balance_over_a_loading_run(aggregate_network):
    spec, mesh, network = aggregate_network
    state, _, _ = relax_to(network, spec, STRAIN * mesh.height, tolerance=1e-6, ramp_steps=500)
    energy = state.energies(network)
    accounted = (energy["elastic_energy"] + energy["damping_energy"]
                 + energy["kinetic_energy"] + energy["dissipated_energy"])
    assert energy["external_work"] > 0
    assert abs(energy["external_work"] - accounted) / energy["external_work"] < 0.01
    # Elastic springs: nothing is dissipated by the springs themselves.
    assert abs(energy["dissipated_energy"]) < 1e-9 * energy["external_work"]


def _spring_forces_for(network, displacement):
    state = SolverState.zeros(network)
    state.displacement[:] = displacement
    spring_pass(network, state)
    return state


def test_rigid_motions_strain_no_spring(aggregate_network):
    _, mesh, network = aggregate_network
    centre = np.array([mesh.width / 2, mesh.height / 2])
    typical = np.abs(network.kn).max() * 1e-3  # force of a 1 µm stretch
    translation = np.tile([1e-3, -2e-3, 0.0], (network.n_bodies, 1))
    state = _spring_forces_for(network, translation)
    assert np.abs(state.edge_force).max() < 1e-9 * typical
    angle = 1e-5
    relative = network.centroid - centre
    rotation = np.column_stack([-angle * relative[:, 1], angle * relative[:, 0],
                                np.full(network.n_bodies, angle)])
    state = _spring_forces_for(network, rotation)
    assert np.abs(state.edge_force).max() < 1e-9 * typical


def test_time_step_above_the_stable_limit_is_refused(mortar_network):
    spec, mesh, network = mortar_network
    unstable = spec.with_values({"solver.time_step_safety": 1.5})
    from mesocrete.mechanics.solver import solve
    with pytest.raises(SolverError, match="stable limit"):
        solve(mesh, network, unstable)


def test_instability_is_detected_not_returned(mortar_network):
    """Bypass the a-priori check: a step well above the true limit must be caught by the
    kinetic-energy criterion, not returned as a result."""
    spec, mesh, network = mortar_network
    safe = stable_time_step(network, spec)
    too_large = TimeStep(dt=3.0 * safe.stable_limit, stable_limit=safe.stable_limit,
                         mass=safe.mass, mass_scaled=True)
    state = SolverState.zeros(network)
    steps, status, _ = relax(network, state, too_large, max_steps=5000, ramp_steps=200,
                             plate_step=1e-5, tolerance=1e-9, check_every=20,
                             damping=spec.solver.damping)
    assert status in (kernels.STATUS_ENERGY_GROWTH, kernels.STATUS_NOT_FINITE)
    with pytest.raises(SolverError, match="time step|non-finite"):
        check_status(status, steps, too_large)
