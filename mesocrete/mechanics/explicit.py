"""Explicit solution of one load increment: dynamic relaxation (paper §4 step 7).

The driven plates are ramped (compression: the top plate down) over enough central-difference steps that the loading stays
quasi-static, then held while the bodies relax (local damping) until the out-of-balance
forces and moments fall below solver.tolerance × the plate reaction (after the peak, the
peak reaction). The arithmetic is in kernels.py; this module decides and checks.

Raises SolverError (with a specific cause) on NaN/Inf, on growth of the kinetic energy
beyond the work put in (the signature of an unstable time step), or on a time step
above the stable limit.
"""

from __future__ import annotations

import math
import os

import numba
import numpy as np

from ..spec import Solver, SpecimenSpec
from . import kernels
from .kernel_state import Bodies, Control
from .laws import CRACKING_LAWS
from .network import Network
from .state import IncrementOutcome, SolverError, SolverState
from .stiffness import (TimeStep, UnstableTimeStepError, first_load_stiffness, free_dofs,
                        stable_time_step)

DEFAULT_TIME_STEP_SAFETY = Solver.model_fields["time_step_safety"].default

#: Kinetic energy may never exceed this multiple of the work put in (energy balance says
#: it is at most 1×); beyond it the integration is unstable.
ENERGY_LIMIT_FACTOR = 2.0


#: Networks with fewer edges than this (about 700 cells) are solved on one thread, where
#: a second one costs more in scheduling than it gains (docs/BENCHMARKS.md, "Threading").
#: The environment variable MESOCRETE_PARALLEL_MIN_EDGES overrides it (0: always parallel).
PARALLEL_MIN_EDGES = int(os.environ.get("MESOCRETE_PARALLEL_MIN_EDGES", "2000"))


#: relax's plate_steps when every ramp step moves by plate_step
NO_SCHEDULE = np.zeros(0)


def solver_threads(network: Network, available: int) -> int:
    """Threads the relaxation of this network uses (1 below PARALLEL_MIN_EDGES)."""
    return available if network.n_edges >= PARALLEL_MIN_EDGES else 1


def relax(network: Network, state: SolverState, timestep: TimeStep, *, max_steps: int,
          ramp_steps: int = 0, plate_step: float = 0.0, tolerance: float,
          reaction_floor: float = 0.0, check_every: int, damping: float,
          energy_limit_factor: float = ENERGY_LIMIT_FACTOR,
          cmod_gain: float = 0.0, cmod_target: np.ndarray | None = None,
          move_max: float = 0.0, large: bool = False,
          plate_steps: np.ndarray | None = None) -> tuple[int, int, float]:
    """One call of the relaxation kernel; returns (steps, status, residual ratio).

    Converged: out-of-balance norm ≤ tolerance · max(|plate reaction|, reaction_floor).
    cmod_gain > 0: CMOD control (kernels.relax), plate_step then raises the CMOD target.
    large: large kinematics (solver.kinematics, kernels.spring_forces).
    plate_steps: the control of each of the ramp_steps steps, in place of plate_step.
    """
    if cmod_target is None:
        cmod_target = np.zeros(1)
    if plate_steps is None:
        plate_steps = NO_SCHEDULE
    control = Control(
        max_steps=int(max_steps), ramp_steps=int(ramp_steps), plate_step=float(plate_step),
        tolerance=float(tolerance), reaction_floor=float(reaction_floor),
        check_every=int(check_every), energy_limit_factor=float(energy_limit_factor),
        damping=float(damping), dt=float(timestep.dt), cmod_gain=float(cmod_gain),
        move_max=float(move_max), cmod_target=cmod_target, large=bool(large),
        plate_steps=plate_steps)
    bodies = Bodies(network.free, timestep.mass, network.lever)
    kernel = kernels.relax_of(large, network.has_coupled)
    arguments = (control, network.loading, network.topology, network.springs, bodies,
                 state.motion, state.history, state.response, state.energy)
    threads = numba.get_num_threads()
    wanted = solver_threads(network, threads)
    if wanted == threads:
        # (a solve sets its threads once: the rate method calls this every few steps,
        # and each change of numba's thread count costs tens of µs)
        return kernel(*arguments)
    numba.set_num_threads(wanted)
    try:
        return kernel(*arguments)
    finally:
        numba.set_num_threads(threads)


def spring_pass(network: Network, state: SolverState, large: bool = False) -> None:
    """One pass of the spring kernel at the state's displacements: forces, history, work
    and dissipation of every spring, and edge_force. For tests and studies that look at
    the springs without stepping the bodies."""
    kernels.spring_forces(state.displacement, network.topology, network.springs,
                          state.history, state.response, state.energy, large)


def check_status(status: int, steps: int, timestep: TimeStep) -> None:
    if status == kernels.STATUS_WRONG_SPECIALISATION:
        raise SolverError(
            "the relaxation kernel was called on a network it was not specialised for "
            "(kinematics or coupled springs): call it through kernels.relax_of")
    if status == kernels.STATUS_NOT_FINITE:
        raise SolverError(
            f"non-finite forces or velocities after {steps} steps (time step {timestep.dt:.4g}, "
            f"stable limit {timestep.stable_limit:.4g}): the run is numerically unstable")
    if status == kernels.STATUS_ENERGY_GROWTH:
        raise SolverError(
            f"kinetic energy grew beyond {ENERGY_LIMIT_FACTOR:g}× the work put in after "
            f"{steps} steps: the time step ({timestep.dt:.4g}) is above the stable limit "
            f"of this network (computed bound {timestep.stable_limit:.4g})")


#: CMOD control: fraction of the CMOD error (as head displacement, by the elastic ratio)
#: the loading head moves per step (docs/LAB_TESTS.md), at most one over the beam's
#: loading period in steps: a servo faster than the beam's own response rings and never
#: settles (the TPB preset, a 737-step period, did not settle in 20 000 steps at 0.01).
CMOD_SERVO_GAIN = 0.01


def cmod_servo_gain(period_steps: float) -> float:
    """The CMOD servo's share of the error per step for a beam of this loading period."""
    return min(CMOD_SERVO_GAIN, 1.0 / period_steps)


def elastic_cmod_ratio(network: Network, stiffness=None) -> float:
    """CMOD per unit control displacement of the uncracked beam, its roller and head
    sliding (first_load_stiffness, when the caller has it; sparse direct solve)."""
    import scipy.sparse.linalg as spla

    if stiffness is None:
        stiffness = first_load_stiffness(network)
    size = 3 * network.n_bodies
    u = np.zeros(size)
    u[3 * network.driven[:, None] + np.arange(3)] = network.drive
    free = free_dofs(network)
    fixed = np.setdiff1d(np.arange(size), free)
    u[free] = spla.spsolve(stiffness[free][:, free].tocsc(), -stiffness[free][:, fixed] @ u[fixed])
    ratio = network.cmod(u.reshape(-1, 3))
    if not ratio > 0:
        raise SolverError(f"the notch mouth does not open under the load (CMOD per unit "
                          f"deflection {ratio:.3g}): CMOD control needs a notched beam")
    return ratio


class ExplicitMethod:
    """Settles load increments by dynamic relaxation, in place on the state."""

    name = "explicit"

    def __init__(self, network: Network, spec: SpecimenSpec, state: SolverState):
        try:
            self.timestep = stable_time_step(network, spec)
        except UnstableTimeStepError as error:
            raise SolverError(str(error)) from None
        self.network, self.state, self.solver = network, state, spec.solver
        self.large = spec.solver.kinematics == "large"
        materials = spec.materials
        # Per-step plate movement: a small fraction of a typical spring's cracking
        # deformation ...
        softening = np.isin(network.law, CRACKING_LAWS)
        cracking = (network.tensile_force[softening] / network.kn[softening]
                    if softening.any() else
                    np.array([materials.mortar.tensile_strength_mpa
                              / materials.mortar.elastic_modulus_mpa
                              * 2 * spec.geometry.height_mm]))
        # ... at the default time step, and in proportion to the step otherwise, so that
        # the loading rate per unit of (pseudo-)time, and with it the answer, does not
        # depend on time_step_safety.
        step_ratio = (self.timestep.dt / self.timestep.stable_limit) / DEFAULT_TIME_STEP_SAFETY
        self.plate_step_max = (self.solver.plate_step_fraction * float(np.median(cracking))
                               * step_ratio)
        self.total_steps = 0
        # CMOD control: the head moves CMOD_SERVO_GAIN of the CMOD error per step, turned
        # into head displacement by the beam's elastic ratio
        self.cmod_gain = 0.0
        self.cmod_target = np.zeros(1)
        if spec.loading.control == "cmod":
            from .rate import loading_mode   # (rate builds on this module)

            stiffness = first_load_stiffness(network)
            period = loading_mode(network, self.timestep, stiffness).period_steps
            self.cmod_gain = cmod_servo_gain(period) / elastic_cmod_ratio(network, stiffness)

    def advance(self, plate_step: float, reaction_floor: float) -> IncrementOutcome:
        """Ramp the driven plates by plate_step (mm) of control, then relax."""
        ramp_steps = max(1, math.ceil(plate_step / self.plate_step_max))
        # The criterion is relative to the peak reaction reached so far (the floor), not
        # the present one: every point of the curve then settles to the same absolute
        # stress error (tolerance × peak).
        steps, status, ratio = relax(
            self.network, self.state, self.timestep,
            max_steps=ramp_steps + self.solver.max_iterations, ramp_steps=ramp_steps,
            plate_step=plate_step / ramp_steps, tolerance=self.solver.tolerance,
            reaction_floor=reaction_floor, check_every=self.solver.check_every,
            damping=self.solver.damping, cmod_gain=self.cmod_gain, cmod_target=self.cmod_target,
            move_max=self.plate_step_max, large=self.large)
        self.total_steps += steps
        check_status(status, self.total_steps, self.timestep)
        return IncrementOutcome(converged=status == kernels.STATUS_CONVERGED, advanced=True,
                                iterations=steps, evaluations=steps, residual_ratio=ratio)

    def settle_from(self, displacement: np.ndarray, plate_step: float, reaction: float,
                    reaction_floor: float, tolerance: float) -> IncrementOutcome:
        """Relax from a given position of all bodies (the plate already at the increment's
        end), the springs' history starting from the state's: for an increment the
        implicit method brought close to balance but could not finish (dynamic relaxation
        follows the springs through the kinks where Newton cycles).

        reaction: the plate reaction at `displacement` with the state's history; the plate
        work of the jump is booked trapezoidally, as the springs' work of the first step.
        """
        s = self.state
        s.external_work[0] += 0.5 * (self.network.control_reaction(s.body_force)
                                     + reaction) * plate_step
        s.displacement[:] = displacement
        s.velocity[:] = 0.0
        s.kinetic[:] = 0.0
        steps, status, ratio = relax(
            self.network, s, self.timestep, max_steps=self.solver.max_iterations,
            tolerance=tolerance, reaction_floor=reaction_floor,
            check_every=self.solver.check_every, damping=self.solver.damping,
            large=self.large)
        self.total_steps += steps
        check_status(status, self.total_steps, self.timestep)
        return IncrementOutcome(converged=status == kernels.STATUS_CONVERGED, advanced=True,
                                iterations=steps, evaluations=steps, residual_ratio=ratio)
