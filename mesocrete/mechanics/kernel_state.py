"""The named inputs of the solver kernels: a few tuples of plain arrays, each field defined
here once with its shape and unit.

numba takes a typing.NamedTuple of arrays as one argument (typed by its fields' types, and
cached so), and inlines the field access: a kernel reads `springs.kn[e]` as it read a `kn`
argument. Network and SolverState keep the arrays and hand out these views of them
(Network.topology, Network.springs, Network.loading; SolverState.history, .response,
.motion, .energy): no copies, a kernel's writes land in the state.

Per edge e: integration points ("springs") 2e and 2e+1, a normal and a shear spring each.
The spring constants are one point's share (both points carry half of the edge's).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Topology(NamedTuple):
    """Which bodies each edge joins, where its points sit, and each body's edges."""

    body_a: np.ndarray             # (n_edges,) int64: the body on the normal's tail
    body_b: np.ndarray             # (n_edges,) int64: the body it points to
    normal: np.ndarray             # (n_edges, 2) unit normal from a to b (reference), -
    lever_a: np.ndarray            # (n_springs, 2) point − centroid of body a, mm
    lever_b: np.ndarray            # (n_springs, 2) point − centroid of body b, mm
    body_edge_offsets: np.ndarray  # (n_bodies + 1,) int64: CSR rows of body → edges
    body_edge_index: np.ndarray    # (n_refs,) int64: the edges of each body, increasing
    body_edge_is_b: np.ndarray     # (n_refs,) bool: the body is side b of that edge


class _SpringFields(NamedTuple):
    """The constants of every edge's springs (laws.py), per edge (n_edges,) unless
    stated; each law reads its own columns and ignores the others (0 there)."""

    law: np.ndarray                # int8: LAW_* of laws.py
    kn: np.ndarray                 # normal stiffness of one point, N/mm
    ks: np.ndarray                 # shear stiffness of one point, N/mm
    # the cracking laws (LAW_SOFTENING, LAW_COUPLED)
    tensile_force: np.ndarray      # F_tmax, tensile strength of one point, N
    yield_deformation: np.ndarray  # δ_cmax, elastic compression at yield, mm
    crack_width_max: np.ndarray    # w_max, opening at zero tension, mm
    # Coulomb friction: LAW_SOFTENING's tan φ, LAW_COUPLED's slider, a plate contact's μ
    tan_friction: np.ndarray       # -
    # LAW_SOFTENING (the paper's law) only
    cohesion: np.ndarray           # c, shear strength at zero normal force of one point, N
    tan_residual: np.ndarray       # tan φ_res, friction once the cohesion is gone, -
    slip_max: float                # accumulated slip that exhausts the cohesion, mm
    # LAW_COUPLED only
    shear_strength: np.ndarray     # F_s, the ellipse's shear strength at Fn = 0, N
    compressive_softening: np.ndarray  # r of laws.compressive_yield, - (0: perfectly plastic)
    #: (n_edges, laws.N_COUPLED_CONSTANTS) float64: laws.COUPLED_CONSTANTS, derived from
    #: the columns above (kernels.coupled_constants_of) when the Springs are made; 0 on
    #: the other laws
    coupled: np.ndarray


class Springs(_SpringFields):
    __doc__ = _SpringFields.__doc__
    __slots__ = ()

    def __new__(cls, law, kn, ks, tensile_force, yield_deformation, crack_width_max,
                tan_friction, cohesion, tan_residual, slip_max, shear_strength,
                compressive_softening, coupled=None):
        """The derived `coupled` columns are computed here from the others unless given
        (a Network gives its own, derived once: Network.coupled_constants)."""
        if coupled is None:
            from .kernels import coupled_constants_of

            coupled = coupled_constants_of(law, kn, tensile_force, yield_deformation,
                                           shear_strength, crack_width_max)
        return tuple.__new__(cls, (law, kn, ks, tensile_force, yield_deformation,
                                   crack_width_max, tan_friction, cohesion, tan_residual,
                                   slip_max, shear_strength, compressive_softening, coupled))


class History(NamedTuple):
    """What each spring remembers of its path (laws.py), per point (n_springs,)."""

    opening: np.ndarray            # κ, largest elastic opening reached, mm
    plastic_n: np.ndarray          # δp, plastic normal deformation (≤ 0), mm
    plastic_s: np.ndarray          # plastic shear slip, signed, mm
    slip_total: np.ndarray         # Σ|Δ plastic_s| over the whole path, mm
    failed: np.ndarray             # int8 bit flags FAILED_TENSION, FAILED_SHEAR


class Response(NamedTuple):
    """The springs at their last evaluation."""

    force_n: np.ndarray            # (n_springs,) Fn, tension > 0, N
    force_s: np.ndarray            # (n_springs,) Fs, N
    delta_n: np.ndarray            # (n_springs,) δn, opening > 0, mm
    delta_s: np.ndarray            # (n_springs,) δs, mm
    #: (n_edges, 4): (fx, fy) on body a in N (b gets the opposite), the moments on a and
    #: on b about their centroids in N·mm
    edge_force: np.ndarray


class Bodies(NamedTuple):
    """The constants of the bodies the integrator moves."""

    free: np.ndarray               # (n_bodies,) bool: integrated (cells), else kinematic
    mass: np.ndarray               # (n_bodies, 3) the integrator's mass for u, v (t), θ (t·mm²)
    lever: np.ndarray              # (n_bodies,) length comparing moments with forces, mm


class Motion(NamedTuple):
    """Where the bodies are and what acts on them, per body."""

    displacement: np.ndarray       # (n_bodies, 3) u, v in mm, θ in rad
    velocity: np.ndarray           # (n_bodies, 3) per unit (pseudo-)time
    body_force: np.ndarray         # (n_bodies, 3) the springs' fx, fy (N), moment (N·mm)
    residual_sq: np.ndarray        # (n_bodies,) |f|² + (M/lever)², N²


class Energy(NamedTuple):
    """Energies the kernels accumulate, N·mm."""

    spring_work: np.ndarray        # (n_springs,) work done on each spring
    dissipation: np.ndarray        # (n_springs, 5) by mechanism, columns laws.MECHANISMS
    damping_work: np.ndarray       # (n_bodies,) what local damping took
    kinetic: np.ndarray            # (n_bodies,) kinetic energy at the last half step
    external_work: np.ndarray      # (1,) the loading's work on the plates


class Loading(NamedTuple):
    """How the test's plates are driven (its mesocrete.labtests module), constants of a network."""

    driven: np.ndarray             # (n_driven,) int64: the plates the control moves
    drive: np.ndarray              # (n_driven, 3) their (u, v, θ) per mm of control
    servo: int                     # the force-controlled plate (biaxial), −1 for none
    servo_direction: np.ndarray    # (3,) the direction it is pushed in
    servo_ratio: float             # its force over the control reaction, -
    cmod_cells: np.ndarray         # (2,) int64: the cells beside the notch mouth, or −1
    cmod_heights: np.ndarray       # (2,) their centroids' heights above the mouth, mm


class Control(NamedTuple):
    """The settings of one relaxation call (kernels.relax), scalars but cmod_target and
    plate_steps."""

    max_steps: int                 # steps at most
    ramp_steps: int                # steps over which the plates (or the target) move
    plate_step: float              # control per ramp step, mm (CMOD control: of the target)
    tolerance: float               # out-of-balance norm / reaction that converges, -
    reaction_floor: float          # the reaction's floor in that ratio, N
    check_every: int               # steps between checks of balance, NaN and energy
    energy_limit_factor: float     # kinetic energy above this × the work put in: unstable
    damping: float                 # local non-viscous damping α, -
    dt: float                      # time step, (pseudo-)time
    cmod_gain: float               # CMOD control's servo gain, mm of head per mm; 0: off
    move_max: float                # CMOD control's largest head move per step, mm
    cmod_target: np.ndarray        # (1,) CMOD target, mm, in/out
    large: bool                    # large kinematics (kernels' module docstring)
    #: (ramp_steps,) the control of each ramp step, mm, in place of plate_step (the rate
    #: method's speed changes within one call); empty: plate_step at every ramp step
    plate_steps: np.ndarray
