"""The rate method (`solver.method: "rate"`): the driven plates move at every
central-difference step, as the paper's own loading (< 0.002 mm/s) and YADE's concrete
model do, and the specimen is never settled between curve points.

The speed is set from the specimen itself, not from one spring's size: the control
advances by `solver.rate_speed` × c₁ per period T of the mode the loading excites, c₁
being the control at which the elastic network first reaches a spring's strength
(`first_cracking_control`) — where each test's nonlinearity begins — so the same setting
means the same quasi-static quality on 1 000 and on 50 000 cells and in every lab test.
c₁ is that of the network with the aggregates' elastic constants set to the mortar's
(`speed_network`): grains stiffer than the mortar concentrate the stress at their
interfaces, which then reach their strength long before the specimen's nonlinearity
begins (at 0.053 cracking strains with aggregates 100 × as stiff, 0.35 at 10 ×, 2.6 on
HSC's 60/35 GPa, against 3.6–3.7 without the contrast); those few cracks' dissipation
slows the loading where it matters (the dissipated share's rule below). The paper's
specimens, whose aggregates are the mortar's E, are their own speed network. Every
elastic solve here is on `first_load_stiffness`: the frictionless plate contacts slide
(the notched beam's roller and head, plates at μ = 0). Held, they made the beam an arch
whose first crack came at 2.2× the control it comes at (TPB at 6 mm cells), and the
biaxial square crack at its corners at a twentieth of it (BX): the beam ran too fast,
the square 15× too slowly.
T is Rayleigh's quotient of the deflection under a uniform acceleration along the drive
(`loading_mode`): the period of the shape the plates' motion imposes. It is not the
specimen's lowest period: that mode (a lateral sway of the specimen between its plates)
takes no part in the drive's load (its participation is 0.000 on C2, C3 and C5, against
0.81 for the mode T measures) and is 1.8 (C2, C3) to 4.2 (C5, H/D = 8) times slower.

While nothing has cracked or yielded, every change of the plates' speed changes each
body's velocity, and its one-step lead on the plates, by that of the elastic network's
static field (`unit_control_field`): a constant-speed motion along that field is balanced
at every step, so the start from rest excites no transient (an elastic run is the static
solution to 1e-10; from rest the first curve points' reaction imbalance was 3–7 % on C2
and C3). The biaxial servo plate follows too, along the field that holds its push at the
ratio (since 0.13.0; from rest BX's first points were 2–8 % out of balance); under CMOD
control the bodies start from rest.

Every quarter period the speed is set again (and changed smoothly over the next quarter):
it falls with the share of the plates' work the springs dissipate before the peak (the
peak's rate bias grows with the speed there), runs at POST_PEAK_FACTOR on the softening
branch, is cut wherever the kinetic energy exceeds KINETIC_TARGET of the stored one, and
never exceeds the control reached so far per KINETIC_PERIODS periods (the start, where K/U
is the steady motion's (v / u ω)²; from rest under CMOD control KINETIC_PERIODS_FROM_REST).

Each curve point records what says the path was quasi-static (`quasi_static_measures`):
kinetic over stored energy, the out-of-balance ratio, and the plates' reactions' imbalance
along the load (the specimen's own inertia force over the control reaction); a point
beyond the limits is flagged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..spec import SpecimenSpec
from . import kernels
from .explicit import check_status, cmod_servo_gain, elastic_cmod_ratio, relax
from .laws import CRACKING_LAWS, LAW_COUPLED
from .linear import Factorization
from ..geometry.mesh import Mesh
from .network import Network, build_network
from .state import IncrementOutcome, SolverError, SolverState
from .stiffness import (TimeStep, UnstableTimeStepError, assemble_stiffness, free_dofs,
                        first_load_stiffness, stable_time_step)

#: Before the peak the speed falls with the share φ of the plates' work that the springs
#: dissipate (0 while elastic, about 0.5 at the peak): ELASTIC_FACTOR × base /
#: (1 + PHI_GAIN·φ̄), φ̄ smoothed over PHI_SMOOTHING_PERIODS. The peak's rate bias grows
#: with the speed there (C3: +0.5 % at 0.4 without it), the elastic stage's accuracy does
#: not: it runs at twice the base speed, and the approach to the peak (φ̄ ≈ 0.5) at a
#: third of it, as with 1 / (1 + 4φ̄) before 0.10.0 (C3 seed 0: 7 % fewer steps, the peak
#: 0.02 % higher).
ELASTIC_FACTOR = 2.0
PHI_GAIN = 10.0
PHI_SMOOTHING_PERIODS = 1.0
#: Once the stress is POST_PEAK_DROP below the peak the softening branch runs at this
#: multiple of the base speed (C3 seeds 0–2 at 2×: the curve 1.1–2.5 % from the unbiased
#: reference, against 0.9–2.1 % at 1×; at 3× seed 0 found a spurious later peak) ...
POST_PEAK_FACTOR = 2.0
POST_PEAK_DROP = 0.02
#: ... and, everywhere, the speed is cut in proportion to sqrt(KINETIC_TARGET / (K/U))
#: where the kinetic energy K exceeds KINETIC_TARGET of the stored one U (K grows as v²).
KINETIC_TARGET = 5e-3
#: The slowest speed any rule may ask for, as a multiple of the base speed.
RATE_MIN_FACTOR = 0.05
#: Adaptation and energy checks every this fraction of the loading period; a change of
#: speed is spread over the next such chunk in this many equal pieces.
CHUNK_PERIODS = 0.25
SMOOTH_PIECES = 4
#: The plates never move faster than the control reached so far (at least the first
#: increment's) per this many loading periods. While the network is elastic the bodies
#: follow each change of the plates' speed (RateMethod._follow_speed), so the start
#: excites no transient; what K/U is left is the steady motion's own kinetic energy,
#: K/U ≈ (v / u ω)², which 4 periods keep below 0.6 % (C2, C3, DT, BR: 0.24–0.63 % at
#: the most before the peak; at 3 periods 1.1 %; BX and BX05, their servo plate
#: following too: 0.52 %). A start from rest without the following (under CMOD control)
#: rings, and keeps 6 periods (its K/U near 0.5 %).
KINETIC_PERIODS = 4.0
KINETIC_PERIODS_FROM_REST = 6.0

#: A curve point is flagged (not quasi-static) beyond any of these.
KINETIC_LIMIT = 1e-2        # kinetic / stored energy
IMBALANCE_LIMIT = 2e-2      # |Σ plate forces along the load| / max(|R|, peak R so far)

#: The base speed is rounded to this many significant digits, and the elastic field the
#: bodies follow (_follow_speed) to a grid of 10^-FIELD_DIGITS of its largest entry, so
#: that the last digits of the sparse factorization (which may depend on its threads)
#: cannot change the run.
SPEED_DIGITS = 4
FIELD_DIGITS = 9


@dataclass(frozen=True)
class LoadingMode:
    period: float           # T in the integrator's (pseudo-)time
    period_steps: float     # T / dt


def _free_stiffness(network: Network, stiffness):
    dofs = free_dofs(network)
    matrix = stiffness[dofs][:, dofs].tocsr()
    try:
        return dofs, matrix, Factorization(matrix)
    except Exception as error:  # a mechanism: the specimen can move as a rigid body
        raise SolverError(f"the specimen is not held by its plates (its stiffness matrix "
                          f"is singular: {error}); the rate method needs its loading "
                          "period") from None


def loading_mode(network: Network, timestep: TimeStep, stiffness=None,
                 factored=None) -> LoadingMode:
    """The period of the mode the loading excites, with the masses the integrator uses
    (mass-scaled or real): Rayleigh's quotient ω² = xᵀKx / xᵀMx of the static deflection
    x = K⁻¹Ma under a uniform acceleration a along the drive's translation (plates held).
    Rayleigh's static-deflection method: x is close to that mode's shape (its quotient is
    within 1 % of the eigenvalue on C2, C3 and C5), and it leaves out the modes the drive
    does not load. Refining x by inverse iteration would not: asymmetries of the mesh
    draw it, over the iterations, into the lowest mode of all, a sway that the loading
    does not excite. factored: `_free_stiffness`'s (dofs, matrix, factor), when the
    caller has it."""
    if stiffness is None:
        stiffness = first_load_stiffness(network)
    dofs, matrix, factor = factored or _free_stiffness(network, stiffness)
    mass = timestep.mass.reshape(-1)[dofs]
    direction = np.asarray(network.drive[0], dtype=float).copy()
    direction[2] = 0.0
    if not np.any(direction):
        direction[1] = 1.0
    x = factor.solve(mass * np.tile(direction, len(dofs) // 3))
    eigenvalue = float(x @ (matrix @ x)) / float(x @ (mass * x))
    if not (eigenvalue > 0 and math.isfinite(eigenvalue)):
        raise SolverError(f"the loading mode's eigenvalue is {eigenvalue!r}: the specimen "
                          "is not held by its plates")
    period = 2.0 * math.pi / math.sqrt(eigenvalue)
    return LoadingMode(period=period, period_steps=period / timestep.dt)


def _plates_solved(network: Network, stiffness, factored, prescribed: np.ndarray
                   ) -> np.ndarray:
    """(3·n_bodies,) the elastic displacement with the plates' DOFs prescribed as given
    (the cells' found by one static solve)."""
    dofs, _, factor = factored or _free_stiffness(network, stiffness)
    held = np.setdiff1d(np.arange(3 * network.n_bodies), dofs)
    u = prescribed.copy()
    u[dofs] = factor.solve(-(stiffness[dofs][:, held] @ prescribed[held]))
    return u


def unit_control_field(network: Network, stiffness, factored=None) -> np.ndarray:
    """(n_bodies, 3) the elastic network's displacement for a unit control (the driven
    plates moved by their drive, the other plates held): one static solve."""
    prescribed = np.zeros(3 * network.n_bodies)
    prescribed[3 * network.driven[:, None] + np.arange(3)] = network.drive
    return _plates_solved(network, stiffness, factored, prescribed).reshape(-1, 3)


def with_servo_push(network: Network, stiffness, factored, field: np.ndarray) -> np.ndarray:
    """unit_control_field's field with the force-controlled plate (the biaxial servo)
    moving as the kernel's servo holds it: combined with a second solve, that plate
    moved along its direction, so that its push is servo_ratio × the control reaction
    (held, the state is the uniaxial-strain one, σ2 = ν/(1 − ν)·σ1 elastically, whatever
    the ratio)."""
    moved = np.zeros(3 * network.n_bodies)
    moved[3 * network.servo_body + np.arange(3)] = network.servo_direction
    u, w = field.reshape(-1), _plates_solved(network, stiffness, factored, moved)
    (r1, p1), (r2, p2) = _plate_loads(network, stiffness, u), _plate_loads(network, stiffness, w)
    return (u + (network.servo_ratio * r1 - p1) / (p2 - network.servo_ratio * r2) * w
            ).reshape(-1, 3)


def _plate_loads(network: Network, stiffness, u: np.ndarray) -> tuple[float, float]:
    """(control reaction, the servo plate's push along its direction) of the elastic
    displacement u (3·n_bodies): what the plates apply to the springs."""
    force = (stiffness @ u).reshape(-1, 3)
    reaction = float(np.sum(network.drive * force[network.driven]))
    return reaction, float(np.dot(network.servo_direction, force[network.servo_body]))


def first_cracking_control(network: Network, stiffness, factored=None,
                           unit_field: np.ndarray | None = None) -> float:
    """The control displacement (mm) at which the elastic network first reaches a
    spring's strength: in tension (F_t/kn of opening) or in Mohr–Coulomb shear (cohesion
    plus friction on the compressive normal force), from one static solve for a unit
    control (unit_control_field, when the caller has it). Where the loading's own
    nonlinearity starts, whatever the test."""
    u = unit_control_field(network, stiffness, factored) if unit_field is None else unit_field
    cracking = np.flatnonzero(np.isin(network.law, CRACKING_LAWS))
    if not len(cracking):
        return math.inf
    points = (2 * cracking[:, None] + np.arange(2)).ravel()
    edges = points // 2
    a, b = network.body_a[edges], network.body_b[edges]
    la, lb = network.lever_a[points], network.lever_b[points]
    dx = (u[b, 0] - u[b, 2] * lb[:, 1]) - (u[a, 0] - u[a, 2] * la[:, 1])
    dy = (u[b, 1] + u[b, 2] * lb[:, 0]) - (u[a, 1] + u[a, 2] * la[:, 0])
    nx, ny = network.normal[edges, 0], network.normal[edges, 1]
    normal, shear = dx * nx + dy * ny, -dx * ny + dy * nx
    kn, ks = network.kn[edges], network.ks[edges]
    with np.errstate(divide="ignore", invalid="ignore"):
        tension = np.where(normal > 0, network.tensile_force[edges] / (kn * normal), np.inf)
        demand = ks * np.abs(shear) - network.tan_friction[edges] * np.maximum(-kn * normal, 0)
        # the shear strength at zero normal force: the paper law's cohesion, the coupled
        # law's F_s
        strength = np.where(network.law[edges] == LAW_COUPLED, network.shear_strength[edges],
                            network.cohesion[edges])
        sliding = np.where(demand > 0, strength / demand, np.inf)
    return float(min(tension.min(), sliding.min()))


def speed_network(mesh: Mesh, network: Network, spec: SpecimenSpec) -> Network:
    """The network whose first cracking sets the speed (module docstring): the spec's
    own where the aggregates' elastic constants are the mortar's, else the same mesh
    with them set to the mortar's (strengths, laws and plates as they are)."""
    m = spec.materials
    if (m.aggregate_elastic_modulus_mpa == m.mortar.elastic_modulus_mpa
            and m.aggregate_poisson_ratio == m.mortar.poisson_ratio):
        return network
    return build_network(mesh, spec.with_values({
        "materials.aggregate_elastic_modulus_mpa": m.mortar.elastic_modulus_mpa,
        "materials.aggregate_poisson_ratio": m.mortar.poisson_ratio}))


def _rounded(value: float, digits: int = SPEED_DIGITS) -> float:
    return float(f"{value:.{digits - 1}e}")


def _on_grid(field: np.ndarray, digits: int = FIELD_DIGITS) -> np.ndarray:
    """field rounded to a grid of 10^-digits of its largest entry (as the base speed is
    rounded: the bodies' velocities are set from it)."""
    scale = float(np.max(np.abs(field)))
    if scale == 0.0:
        return field
    return np.round(field / scale, digits) * scale


def plate_forces(network: Network, state: SolverState) -> tuple[float, float]:
    """(R, I): the control reaction and the sum of all plates' forces along the load,
    which is zero in equilibrium: the specimen's own inertia and damping force. −Σ
    drive·F over the driven plates is R; the other plates hold R − I. The biaxial
    servo plate counts: it moves across the load, and the friction it carries along it
    is part of what holds R (before 0.13.0 it was left out, and a biaxial run at μ 0.1
    reported half that friction, 4.5 % of σ1, on top of its axial stress)."""
    reaction = network.control_reaction(state.body_force)
    direction = network.drive[0, :2]
    norm = float(np.hypot(*direction))
    plates = network.plates
    if norm == 0:
        return reaction, 0.0
    along = -(state.body_force[plates, :2] @ (direction / norm))
    return reaction, float(np.sum(along)) * norm


def quasi_static_measures(network: Network, state: SolverState, out_of_balance: float,
                          kinetic: float, stored: float, reaction_floor: float) -> dict:
    """What says a curve point was reached quasi-statically: kinetic over stored energy,
    the out-of-balance ratio (relaxation's criterion), and the imbalance of the plates'
    forces along the load (plate_forces) over the larger of the control reaction and
    reaction_floor (the peak reaction so far, as the out-of-balance ratio is); `flagged`
    1 where a limit is exceeded."""
    reaction, imbalance_force = plate_forces(network, state)
    imbalance = abs(imbalance_force) / max(abs(reaction), reaction_floor, 1e-300)
    kinetic_ratio = kinetic / stored if stored > 0 else 0.0
    flagged = kinetic_ratio > KINETIC_LIMIT or imbalance > IMBALANCE_LIMIT
    return {"kinetic_ratio": kinetic_ratio, "out_of_balance": out_of_balance,
            "reaction_imbalance": imbalance, "flagged": int(flagged)}


def balanced_reaction(network: Network, state: SolverState) -> float:
    """The mean of the load on the driven side (R) and on the held side (R − I): the
    reaction a rate run reports, free of the specimen's inertia and damping force to
    first order (the top plate alone leads the bottom one by the time a wave takes to
    cross the specimen)."""
    reaction, imbalance_force = plate_forces(network, state)
    return reaction - 0.5 * imbalance_force


class RateMethod:
    """Moves the driven plates at an adapted speed through each load increment, in
    place on the state; never settles."""

    name = "rate"

    def __init__(self, network: Network, spec: SpecimenSpec, state: SolverState,
                 speed_reference: Network | None = None):
        """speed_reference: `speed_network`'s answer (None: this network)."""
        solver = spec.solver
        every_contact = assemble_stiffness(network)
        try:
            # (the masses and the stable bound from every contact's stiffness: a bound
            # from more stiffness is still a bound)
            self.timestep = stable_time_step(network, spec, every_contact,
                                             damping=solver.rate_damping)
        except UnstableTimeStepError as error:
            raise SolverError(str(error)) from None
        self.network, self.state, self.solver = network, state, solver
        self.damping = solver.rate_damping
        self.large = solver.kinematics == "large"
        stiffness = first_load_stiffness(network, every_contact)
        factored = _free_stiffness(network, stiffness)
        self.mode = loading_mode(network, self.timestep, stiffness, factored)
        # c₁ from the state with a force-controlled plate held: with its push the first
        # nonlinearity of equal biaxial compression is the springs' compressive yield,
        # which c₁ does not look for (measured: BX then ran 29× faster, K/U 11 %)
        field = unit_control_field(network, stiffness, factored)
        held = _on_grid(field)
        self.unit_field = (held if network.servo_body < 0 else
                           _on_grid(with_servo_push(network, stiffness, factored, field)))
        # the free bodies' (the cells') share of it and their masses, for _follow_speed
        self.free_field = self.unit_field[network.cells]
        self.free_mass = self.timestep.mass[network.cells]
        if speed_reference is None or speed_reference is network:
            self.first_cracking = first_cracking_control(network, stiffness, factored, held)
        else:
            self.first_cracking = first_cracking_control(
                speed_reference, first_load_stiffness(speed_reference))
        # control displacement per step at the base speed
        self.base_speed = _rounded(solver.rate_speed * self.first_cracking
                                   / self.mode.period_steps)
        self.speed = self.base_speed
        self.chunk_steps = max(1, round(CHUNK_PERIODS * self.mode.period_steps))
        self.first_step = 0.0
        self.applied_speed = 0.0
        self.total_steps = 0
        self.cmod_gain = 0.0
        self.cmod_target = np.zeros(1)
        self.cmod_ratio = 1.0
        if spec.loading.control == "cmod":
            # the target rises at the mouth's rate; the head follows as a servo, at most
            # a few times the head speed that gives this rate elastically
            self.cmod_ratio = elastic_cmod_ratio(network, stiffness)
            self.cmod_gain = cmod_servo_gain(self.mode.period_steps) / self.cmod_ratio
            self.base_speed = _rounded(self.base_speed * self.cmod_ratio)
            self.speed = self.base_speed
        # the bodies follow the elastic network's field while nothing has cracked
        # (_follow_speed), the force-controlled plate among them (its speed along its
        # direction per unit of control: servo_lead); not under CMOD control, whose
        # head's speed the unit field does not give
        self.follows_elastic = self.cmod_gain == 0.0
        self.servo_lead = (float(np.dot(self.unit_field[network.servo_body],
                                        network.servo_direction))
                           if network.servo_body >= 0 else 0.0)
        self.start_periods = (KINETIC_PERIODS if self.follows_elastic
                              else KINETIC_PERIODS_FROM_REST)
        self.post_peak = False
        self.share = 0.0            # φ̄, the smoothed dissipated share of the work
        self.last_work = 0.0
        self.last_dissipated = 0.0

    def _control(self) -> float:
        """The control reached so far (mm; CMOD control: the mouth's target)."""
        if self.cmod_gain > 0.0:
            return abs(float(self.cmod_target[0]))
        network = self.network
        return abs(float(np.dot(network.drive[0],
                                self.state.displacement[network.driven[0]])))

    def advance(self, plate_step: float, reaction_floor: float) -> IncrementOutcome:
        """Move the control by about plate_step (mm: up to one step more, so that the
        speed never jumps to land on it), adapting the speed every chunk of steps and
        changing it linearly over the next chunk, in SMOOTH_PIECES pieces (a jump of
        the plates' speed rings the loading mode)."""
        network, state = self.network, self.state
        remaining = plate_step
        steps_done = 0
        ratio = 0.0
        if self.first_step == 0.0:
            self.first_step = plate_step
        piece = max(1, self.chunk_steps // SMOOTH_PIECES)
        move_max = 4.0 * self.base_speed / self.cmod_ratio
        while remaining > 0.0:
            target = min(self.speed, max(self._control(), self.first_step)
                         / (self.start_periods * self.mode.period_steps))
            if self.follows_elastic:
                self.follows_elastic = self._elastic()
            start = self.applied_speed      # 0 at the start: from rest
            pieces, remaining = self._pieces(start, target, piece, remaining)
            for speed, steps, schedule in self._calls(pieces):
                if self.follows_elastic:
                    self._follow_speed(speed)
                steps, status, ratio = relax(
                    network, state, self.timestep, max_steps=steps, ramp_steps=steps,
                    plate_step=speed, tolerance=0.0, reaction_floor=reaction_floor,
                    check_every=self.solver.check_every, damping=self.damping,
                    cmod_gain=self.cmod_gain, cmod_target=self.cmod_target,
                    move_max=move_max, large=self.large, plate_steps=schedule)
                self.total_steps += steps
                steps_done += steps
                self.applied_speed = speed
                if status not in (kernels.STATUS_MAX_ITERATIONS, kernels.STATUS_CONVERGED):
                    check_status(status, self.total_steps, self.timestep)
            self._adapt(reaction_floor)
        return IncrementOutcome(converged=True, advanced=True, iterations=steps_done,
                                evaluations=steps_done, residual_ratio=ratio)

    def _calls(self, pieces: list[tuple[float, int]]
               ) -> list[tuple[float, int, np.ndarray | None]]:
        """(speed, steps, each step's control or None) of the kernel calls for a chunk's
        pieces: one per piece while the bodies follow the elastic field (their velocities
        change between pieces), else one for the chunk, each step's control given (at
        tolerance 0 the state does not depend on where a call ends: the same run in
        fewer calls)."""
        if self.follows_elastic or len(pieces) == 1:
            return [(speed, steps, None) for speed, steps in pieces]
        speeds, counts = zip(*pieces)
        return [(speeds[-1], sum(counts), np.repeat(speeds, counts))]

    def _elastic(self) -> bool:
        """No spring has cracked, slid to failure or yielded in compression yet (a plate
        contact's sliding aside: the platens slide from the first step)."""
        state = self.state
        return not (state.failed.any() or state.plastic_n.any())

    def _follow_speed(self, speed: float) -> None:
        """Change every free body's velocity, and its lead on the plates, by that of the
        elastic network under the plates' change of speed (unit_field per unit of
        control): a constant-speed motion of an elastic network along its static field
        is balanced at every step, so the start from rest and each change of speed load
        it without a transient (an elastic run is the static solution to 1e-10). The
        change of kinetic energy is booked as the loading agent's work; the lead's
        (second order in a step's move) is in the springs' work."""
        if speed == self.applied_speed:
            return
        state, free, mass = self.state, self.network.cells, self.free_mass
        before = 0.5 * float(np.sum(mass * state.velocity[free] ** 2))
        # the steady motion of the central differences: the bodies a step's move ahead
        # of the plates (the step moves the plates first, then balances the bodies)
        change = (speed - self.applied_speed) * self.free_field
        state.velocity[free] += change / self.timestep.dt
        state.displacement[free] += change
        after = 0.5 * float(np.sum(mass * state.velocity[free] ** 2))
        servo = self.network.servo_body
        if servo >= 0:
            # the force-controlled plate: a body along its direction (kernels.servo_step)
            servo_mass = self.timestep.mass[servo, 0]
            before += 0.5 * servo_mass * state.velocity[servo, 0] ** 2
            lead = (speed - self.applied_speed) * self.servo_lead
            state.velocity[servo, 0] += lead / self.timestep.dt
            state.displacement[servo] += lead * self.network.servo_direction
            after += 0.5 * servo_mass * state.velocity[servo, 0] ** 2
        state.external_work[0] += after - before
        self.applied_speed = speed

    @staticmethod
    def _pieces(start: float, target: float, piece: int,
                remaining: float) -> tuple[list[tuple[float, int]], float]:
        """(speed, steps) of the kernel calls of one chunk, SMOOTH_PIECES pieces from
        start to target up to where the control has moved by remaining, and what remains
        after them. Pieces at one speed are one call: at tolerance 0 the kernel's state
        does not depend on where a call ends (the plates move by a step's speed at each
        step), so this is the same run in fewer calls (most chunks after the peak keep
        their speed); what remains is subtracted piece by piece, as the calls were."""
        pieces: list[tuple[float, int]] = []
        for k in range(SMOOTH_PIECES):
            speed = start + (target - start) * (k + 1) / SMOOTH_PIECES
            steps = min(piece, math.ceil(remaining / speed))
            if pieces and pieces[-1][0] == speed:
                pieces[-1] = (speed, pieces[-1][1] + steps)
            else:
                pieces.append((speed, steps))
            remaining -= steps * speed
            if remaining <= 0.0:
                break
        return pieces, remaining

    def _adapt(self, reaction_floor: float) -> None:
        """The next chunk's speed, from the state after this one (module docstring)."""
        network, state = self.network, self.state
        kinetic = float(np.sum(state.kinetic))
        stored = state.stored_energy(network)
        work = float(state.external_work[0])
        dissipated = float(np.sum(state.spring_work)) - stored
        if work > self.last_work:
            share = (dissipated - self.last_dissipated) / (work - self.last_work)
            weight = min(1.0, CHUNK_PERIODS / PHI_SMOOTHING_PERIODS)
            self.share += weight * (min(max(share, 0.0), 1.0) - self.share)
        self.last_work, self.last_dissipated = work, dissipated
        reaction = network.control_reaction(state.body_force)
        if reaction_floor > 0 and reaction < (1.0 - POST_PEAK_DROP) * reaction_floor:
            self.post_peak = True
        factor = (POST_PEAK_FACTOR if self.post_peak
                  else ELASTIC_FACTOR / (1.0 + PHI_GAIN * self.share))
        ratio = kinetic / stored if stored > 0 else 0.0
        if ratio > KINETIC_TARGET:
            factor = min(factor, math.sqrt(KINETIC_TARGET / ratio) * self.speed / self.base_speed)
        self.speed = max(factor, RATE_MIN_FACTOR) * self.base_speed

    def forget_predictor(self) -> None:
        """(The driver's hook for the implicit method; nothing to forget here.)"""

    def stats(self) -> dict:
        return {"loading_period_steps": self.mode.period_steps,
                "first_cracking_control_mm": self.first_cracking,
                "base_plate_speed_mm_per_step": self.base_speed}


def quasi_static_summary(curve: dict[str, np.ndarray]) -> dict:
    """The quasi-static quality of a rate run: flagged points (all, up to the peak), the
    largest kinetic ratio up to the peak and after it, the measures at the peak, and the
    share of the plates' work the local damping took."""
    stress = curve["stress_mpa"]
    peak = int(np.argmax(stress)) if len(stress) else -1
    flagged = curve["flagged"].astype(bool)
    kinetic = curve["kinetic_ratio"]
    return {
        "kinetic_limit": KINETIC_LIMIT,
        "imbalance_limit": IMBALANCE_LIMIT,
        "flagged_points": int(np.count_nonzero(flagged)),
        "flagged_points_to_peak": int(np.count_nonzero(flagged[: peak + 1])),
        "peak_flagged": bool(flagged[peak]) if peak >= 0 else False,
        "max_kinetic_ratio_to_peak": float(kinetic[: peak + 1].max()) if peak >= 0 else 0.0,
        "max_kinetic_ratio_after_peak": (float(kinetic[peak + 1:].max())
                                         if 0 <= peak < len(kinetic) - 1 else 0.0),
        "kinetic_ratio_at_peak": float(kinetic[peak]) if peak >= 0 else 0.0,
        "imbalance_at_peak": (float(curve["reaction_imbalance"][peak]) if peak >= 0
                              else 0.0),
        # what the numerical damping took of the plates' work, to the end of the run
        "damping_share_of_work": (float(curve["damping_energy"][-1] / curve["external_work"][-1])
                                  if len(stress) and curve["external_work"][-1] > 0 else 0.0),
    }
