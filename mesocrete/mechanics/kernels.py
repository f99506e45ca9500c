"""numba kernels of the explicit solver: pure functions of plain arrays, no I/O.

Their arguments are the named tuples of arrays of kernel_state.py (Topology, Springs,
History, Response, Bodies, Motion, Energy, Loading, Control), each field defined there.

One step (central differences with local non-viscous damping):
  1. `spring_forces` (parallel over edges, two integration points each): relative
     displacement at each point → force from the spring's law, history update,
     trapezoidal spring work; the edge's net force and its moments about both bodies.
  2. `gather_and_integrate` (parallel over bodies): each body sums its edges in a fixed
     (CSR) order — so results are bitwise identical on any thread count — then damps,
     updates velocity and displacement, and writes its own energy and residual terms.
  3. `relax` (serial driver) moves the driven plates, calls 1 and 2, moves the servo
     plate (biaxial), accumulates the plates' work and checks convergence, NaN and energy
     blow-up every few steps. Sums over bodies are serial loops in index order
     (deterministic).

Specialisations: the spring kernel and the driver are compiled once per (kinematics, law
family) that a network can need, `large` and `coupled` being compile-time constants in
each, so that a run pays only for what it uses: small kinematics compiles no rotations or
turned frames, a network without coupled springs (materials.model 'paper') no coupled law,
and a process compiles only the specialisations it runs. `relax_of` and `spring_forces_of`
pick them (`has_coupled` from the network's laws); `relax` is the paper/small driver and
`spring_forces` picks from its arguments. Every specialisation is the same source (one
factory over the shared inline helpers and laws.spring_law) and the same arithmetic for
every spring: results are bitwise those of any other specialisation that covers the
network.

Sign conventions: a spring's force F (tension > 0 along its normal a→b) pulls body a by
+F and body b by −F. Energies in N·mm.

Kinematics (`large`, the last argument of spring_forces, Control.large of relax;
solver.kinematics):
  small (0): the point's relative displacement from linearised rotations (u + θ×l), in the
    facet's reference normal and tangent; forces act there at the reference levers.
  large (1): each point as carried by each body, x + u + R(θ)·l, so a rigid motion of
    any size deforms no spring; the facet's normal and tangent turn with the mean
    rotation of its two bodies, n = R((θa + θb)/2)·n0 (the one frame that treats both
    bodies alike and that a rigid rotation of both turns with them); the force acts along
    the current n, t at the current levers R(θ)·l, and each body also gets the couple
    −(Fn·δs − Fs·δn)/2 that the turning of the frame does work against. With it the
    forces are the exact derivatives of the springs' energy in (δn, δs): the trapezoidal
    spring work balances the plates' work and the spring forces have no net moment.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .laws import (
    LAW_COUPLED,
    N_COUPLED_CONSTANTS,
    coupled_constants,
    keeps_history,
    spring_law,
    stored_energy,
)

STATUS_CONVERGED, STATUS_MAX_ITERATIONS, STATUS_NOT_FINITE, STATUS_ENERGY_GROWTH = 0, 1, 2, 3
#: relax was called on a specialisation that does not cover the network (relax_of).
STATUS_WRONG_SPECIALISATION = 4


@njit(cache=True, inline="always")
def point_deformation(displacement, a, b, lever_a, lever_b, p, nx, ny):
    """(δn, δs) of integration point p: the relative displacement of the point as carried
    by body b and by body a, in the edge's normal and tangent t = (−ny, nx)."""
    ax = displacement[a, 0] - displacement[a, 2] * lever_a[p, 1]
    ay = displacement[a, 1] + displacement[a, 2] * lever_a[p, 0]
    bx = displacement[b, 0] - displacement[b, 2] * lever_b[p, 1]
    by = displacement[b, 1] + displacement[b, 2] * lever_b[p, 0]
    dx = bx - ax
    dy = by - ay
    return dx * nx + dy * ny, -dx * ny + dy * nx


@njit(cache=True, inline="always")
def point_load(fn, fs, nx, ny, lever_a, lever_b, p):
    """The point's force (fx, fy) on body a and its moments about a's and b's centroids
    (b gets −(fx, fy))."""
    fx = fn * nx - fs * ny
    fy = fn * ny + fs * nx
    return fx, fy, lever_a[p, 0] * fy - lever_a[p, 1] * fx, \
        -(lever_b[p, 0] * fy - lever_b[p, 1] * fx)


#: Below this half-angle (rad) sin and cos are Taylor polynomials (to x⁷ and x⁸: the next
#: terms are below 1e-17 relative), several times cheaper than the library's functions.
TAYLOR_HALF_ANGLE = 0.03125


@njit(cache=True, inline="always")
def rotation_of(angle):
    """(sin θ, cos θ − 1, sin θ/2, cos θ/2) of a body's rotation θ, from the half angle:
    cos θ − 1 = −2 sin²(θ/2) stays accurate to rounding however small θ is."""
    x = 0.5 * angle
    if abs(x) <= TAYLOR_HALF_ANGLE:
        x2 = x * x
        half_sin = x * (1.0 - x2 * (1.0 / 6.0) * (1.0 - x2 * (1.0 / 20.0)
                                                   * (1.0 - x2 * (1.0 / 42.0))))
        half_cos = 1.0 - x2 * 0.5 * (1.0 - x2 * (1.0 / 12.0) * (
            1.0 - x2 * (1.0 / 30.0) * (1.0 - x2 * (1.0 / 56.0))))
    else:
        half_sin = np.sin(x)
        half_cos = np.cos(x)
    return 2.0 * half_sin * half_cos, -2.0 * half_sin * half_sin, half_sin, half_cos


@njit(cache=True, inline="always")
def turned(x, y, rotation):
    """R(θ)·(x, y) − (x, y), with rotation = rotation_of(θ)."""
    sine = rotation[0]
    cos_minus_one = rotation[1]
    return cos_minus_one * x - sine * y, sine * x + cos_minus_one * y


@njit(cache=True, inline="always")
def current_normal(normal, e, rotation_a, rotation_b):
    """The edge's normal turned by the mean rotation (θa + θb)/2 of its two bodies, the
    product of the two half-angle rotations (large kinematics)."""
    c = rotation_a[3] * rotation_b[3] - rotation_a[2] * rotation_b[2]
    s = rotation_a[2] * rotation_b[3] + rotation_a[3] * rotation_b[2]
    return c * normal[e, 0] - s * normal[e, 1], s * normal[e, 0] + c * normal[e, 1]


@njit(cache=True, inline="always")
def point_deformation_large(displacement, a, b, lever_a, lever_b, p, rotation_a,
                            rotation_b, nx, ny):
    """(δn, δs) of integration point p under large kinematics: d = (x_b + u_b + R_b·l_b)
    − (x_a + u_a + R_a·l_a), and x + l is the point itself for both bodies, so
    d = u_b − u_a + (R_b − I)·l_b − (R_a − I)·l_a; in the current normal (nx, ny) and
    tangent (−ny, nx)."""
    ax, ay = turned(lever_a[p, 0], lever_a[p, 1], rotation_a)
    bx, by = turned(lever_b[p, 0], lever_b[p, 1], rotation_b)
    dx = (displacement[b, 0] + bx) - (displacement[a, 0] + ax)
    dy = (displacement[b, 1] + by) - (displacement[a, 1] + ay)
    return dx * nx + dy * ny, -dx * ny + dy * nx


@njit(cache=True, inline="always")
def point_load_large(fn, fs, dn, ds, nx, ny, lever_a, lever_b, p, rotation_a, rotation_b):
    """point_load under large kinematics: the force along the current normal and tangent,
    moments at the current levers R(θ)·l, each body with the couple −(Fn·δs − Fs·δn)/2
    of the turning frame (see the module docstring)."""
    fx = fn * nx - fs * ny
    fy = fn * ny + fs * nx
    ax, ay = turned(lever_a[p, 0], lever_a[p, 1], rotation_a)
    bx, by = turned(lever_b[p, 0], lever_b[p, 1], rotation_b)
    ax += lever_a[p, 0]
    ay += lever_a[p, 1]
    bx += lever_b[p, 0]
    by += lever_b[p, 1]
    frame = 0.5 * (fn * ds - fs * dn)
    return fx, fy, ax * fy - ay * fx - frame, -(bx * fy - by * fx) - frame


@njit(cache=True, inline="always")
def work_increment(dn0, ds0, fn0, fs0, offset0, dn1, ds1, fn1, fs1, offset1):
    """Trapezoidal work of a point from state 0 to 1, split where the normal force changes
    slope at zero elastic deformation (contact lift-off, crack closure): exact for
    piecewise-linear laws, so chatter of a contact does not pollute the energy balance."""
    if (dn0 - offset0) * (dn1 - offset1) < 0.0:
        work_n = 0.5 * fn0 * (offset0 - dn0) + 0.5 * fn1 * (dn1 - offset0)
    else:
        work_n = 0.5 * (fn0 + fn1) * (dn1 - dn0)
    return work_n + 0.5 * (fs0 + fs1) * (ds1 - ds0)


@njit(cache=True, inline="always")
def gather_body(edge_force, offsets, edge_index, is_b, body):
    """Force and moment of all edges on one body, summed in the fixed CSR order."""
    fx = 0.0
    fy = 0.0
    moment = 0.0
    for k in range(np.uint64(offsets[body]), np.uint64(offsets[body + 1])):
        e = np.uint64(edge_index[k])
        side = np.uint64(is_b[k])
        sign = 1.0 - 2.0 * side    # x − y is x + (−y), to the bit
        fx += sign * edge_force[e, 0]
        fy += sign * edge_force[e, 1]
        moment += edge_force[e, np.uint64(2) + side]
    return fx, fy, moment


@njit(cache=True, inline="always")
def record_point(force_n, force_s, delta_n, delta_s, p, dn, ds, fn, fs):
    """Store point p's deformation and forces (the arrays of a kernel_state.Response)."""
    force_n[p] = fn
    force_s[p] = fs
    delta_n[p] = dn
    delta_s[p] = ds


@njit(cache=True, inline="always")
def record_edge(edge_force, e, fx, fy, moment_a, moment_b):
    """Store edge e's force on body a and its moments on both bodies."""
    edge_force[e, 0] = fx
    edge_force[e, 1] = fy
    edge_force[e, 2] = moment_a
    edge_force[e, 3] = moment_b


def _spring_forces_kernel(large, coupled):
    """The spring kernel specialised on the kinematics (large) and on whether the network
    has coupled springs (coupled), both compile-time constants of the closure: numba
    prunes the branches of the other value before it compiles (numba caches a closure
    under a hash of its cell contents, here two bools, so each specialisation has its
    own cache entry and loads from the cache in a new process).

    Inside a prange loop numba drops the writes made through a named tuple's field
    (numba issue 7135, open: https://github.com/numba/numba/issues/7135), and a read
    through a field need not see a write made through another name: every array a
    parallel kernel writes is taken out of its tuple before the loop, and the loop reads
    through the tuples only arrays that it does not write."""

    @njit(parallel=True, cache=True)
    def spring_forces_specialised(displacement, topology, springs, history, response,
                                  energy):
        body_a, body_b, normal = topology.body_a, topology.body_b, topology.normal
        lever_a, lever_b = topology.lever_a, topology.lever_b
        opening, plastic_n, plastic_s = history.opening, history.plastic_n, history.plastic_s
        slip_total, failed = history.slip_total, history.failed
        force_n, force_s = response.force_n, response.force_s
        delta_n, delta_s, edge_force = response.delta_n, response.delta_s, \
            response.edge_force
        spring_work, dissipation = energy.spring_work, energy.dissipation
        for e_signed in prange(len(springs.kn)):
            e = np.uint64(e_signed)
            a = np.uint64(body_a[e])
            b = np.uint64(body_b[e])
            nx = normal[e, 0]
            ny = normal[e, 1]
            rotation_a = (0.0, 0.0, 0.0, 1.0)
            rotation_b = (0.0, 0.0, 0.0, 1.0)
            if large:
                rotation_a = rotation_of(displacement[a, 2])
                rotation_b = rotation_of(displacement[b, 2])
                nx, ny = current_normal(normal, e, rotation_a, rotation_b)
            keeps = keeps_history(springs.law[e])
            fx_total = 0.0
            fy_total = 0.0
            moment_a = 0.0
            moment_b = 0.0
            for j in range(2):
                p = np.uint64(2) * e + np.uint64(j)
                if large:
                    dn, ds = point_deformation_large(displacement, a, b, lever_a, lever_b,
                                                     p, rotation_a, rotation_b, nx, ny)
                else:
                    dn, ds = point_deformation(displacement, a, b, lever_a, lever_b, p, nx,
                                               ny)
                offset_before = plastic_n[p]
                if keeps:
                    point_history = (opening[p], offset_before, plastic_s[p], slip_total[p],
                                     failed[p])
                else:
                    # the law returns these as it got them and they are not stored: not read
                    point_history = (0.0, offset_before, 0.0, 0.0, np.int8(0))
                fn, fs, opening_after, plastic_n_after, plastic_s_after, slip_after, \
                    failed_after, d_tension, d_cohesion, d_friction, d_compression, \
                    d_plate = spring_law(dn, ds, springs, e, point_history, coupled)
                if keeps:
                    # the others return their history unchanged and dissipate nothing:
                    # no stores for them (a third of the springs, those in aggregates)
                    opening[p] = opening_after
                    plastic_n[p] = plastic_n_after
                    plastic_s[p] = plastic_s_after
                    slip_total[p] = slip_after
                    failed[p] = failed_after
                    if d_tension + d_cohesion + d_friction + d_compression + d_plate > 0.0:
                        # most steps of most springs dissipate nothing: no stores then
                        dissipation[p, 0] += d_tension
                        dissipation[p, 1] += d_cohesion
                        dissipation[p, 2] += d_friction
                        dissipation[p, 3] += d_compression
                        dissipation[p, 4] += d_plate
                spring_work[p] += work_increment(delta_n[p], delta_s[p], force_n[p],
                                                 force_s[p], offset_before, dn, ds, fn, fs,
                                                 plastic_n_after)
                record_point(force_n, force_s, delta_n, delta_s, p, dn, ds, fn, fs)
                if large:
                    fx, fy, on_a, on_b = point_load_large(fn, fs, dn, ds, nx, ny, lever_a,
                                                          lever_b, p, rotation_a,
                                                          rotation_b)
                else:
                    fx, fy, on_a, on_b = point_load(fn, fs, nx, ny, lever_a, lever_b, p)
                fx_total += fx
                fy_total += fy
                moment_a += on_a
                moment_b += on_b
            record_edge(edge_force, e, fx_total, fy_total, moment_a, moment_b)

    return spring_forces_specialised


# The specialisations, as module globals that relax (compiled code) can call by name.
# numba compiles each on its first call (or loads it from the cache).
_spring_forces_small_paper = _spring_forces_kernel(False, False)
_spring_forces_small_coupled = _spring_forces_kernel(False, True)
_spring_forces_large_paper = _spring_forces_kernel(True, False)
_spring_forces_large_coupled = _spring_forces_kernel(True, True)
#: (large, coupled) -> the spring kernel specialised on them (spring_forces_of).
SPRING_FORCES = {(False, False): _spring_forces_small_paper,
                 (False, True): _spring_forces_small_coupled,
                 (True, False): _spring_forces_large_paper,
                 (True, True): _spring_forces_large_coupled}


@njit(cache=True)
def coupled_constants_of(law, kn, tensile_force, yield_deformation, shear_strength,
                         crack_width_max):
    """(n_edges, N_COUPLED_CONSTANTS): laws.coupled_constants of every coupled edge, 0 on
    the others (kernel_state.Springs.coupled)."""
    out = np.zeros((len(law), N_COUPLED_CONSTANTS))
    for e in range(len(law)):
        if law[e] == LAW_COUPLED:
            constants = coupled_constants(kn[e], tensile_force[e], yield_deformation[e],
                                          shear_strength[e], crack_width_max[e])
            for k in range(N_COUPLED_CONSTANTS):
                out[e, k] = constants[k]
    return out


def has_coupled(law) -> bool:
    """Whether a network's laws (n_edges,) need the kernels' coupled specialisation."""
    return bool((law == LAW_COUPLED).any())


def spring_forces_of(large, coupled):
    """The spring kernel for these kinematics (large) and law family (coupled: the network
    has coupled springs, has_coupled); its arguments are spring_forces' without large."""
    return SPRING_FORCES[(bool(large), bool(coupled))]


def spring_forces(displacement, topology, springs, history, response, energy, large):
    """Update every edge's two integration points from the body displacements (n_bodies, 3).

    large (0/1): the kinematics (module docstring). Runs the specialisation for large and
    for the laws present in springs.law (spring_forces_of).

    In/out (kernel_state): the points' history, their response (forces, deformations:
    the last deformation is the start of this step's work) and, in energy, spring_work
    and dissipation accumulated; out: response.edge_force.
    """
    spring_forces_of(large, has_coupled(springs.law))(
        displacement, topology, springs, history, response, energy)


@njit(parallel=True, cache=True)
def gather_and_integrate(edge_force, topology, bodies, damping, dt, motion, energy,
                         sums=True):
    """Sum edge forces on every body; integrate the free ones.

    motion.body_force (n_bodies, 3) receives fx, fy, moment; for kinematic bodies
    (plates) it is the reaction the springs exert on them. motion.residual_sq: |f|² +
    (M/lever)²; energy.damping_work accumulates; energy.kinetic is the half-step kinetic
    energy. sums=False leaves residual_sq and kinetic as they were (relax's steps
    between checks, which do not read them: each is written anew at every step that
    computes it, so the last step, always a check, leaves them as every step would).
    """
    free, mass, lever = bodies.free, bodies.mass, bodies.lever
    # the arrays the loop writes, out of their tuples (_spring_forces_kernel)
    displacement, velocity, body_force = motion.displacement, motion.velocity, \
        motion.body_force
    residual_sq, damping_work, kinetic_energy = motion.residual_sq, energy.damping_work, \
        energy.kinetic
    for body in prange(len(free)):
        fx, fy, moment = gather_body(edge_force, topology.body_edge_offsets,
                                     topology.body_edge_index, topology.body_edge_is_b, body)
        body_force[body, 0] = fx
        body_force[body, 1] = fy
        body_force[body, 2] = moment
        if not free[body]:
            continue
        if sums:
            scaled_moment = moment / lever[body]
            residual_sq[body] = fx * fx + fy * fy + scaled_moment * scaled_moment
        kinetic = 0.0
        dissipated = 0.0
        for c in range(3):
            f = body_force[body, c]
            v_old = velocity[body, c]
            # Local non-viscous damping (Cundall): opposes the motion with α|f|: −α|f|
            # for v > 0, α|f| for v < 0, 0 at rest, without a branch (±1·x and −α·x are
            # −(α·x) and α·x to the bit)
            opposing = (1.0 if v_old < 0.0 else 0.0) - (1.0 if v_old > 0.0 else 0.0)
            f_damp = opposing * (damping * abs(f))
            v_new = v_old + dt * (f + f_damp) / mass[body, c]
            velocity[body, c] = v_new
            displacement[body, c] += v_new * dt
            dissipated -= f_damp * 0.5 * (v_old + v_new) * dt
            if sums:
                kinetic += 0.5 * mass[body, c] * v_new * v_new
        damping_work[body] += dissipated
        if sums:
            kinetic_energy[body] = kinetic


@njit(parallel=True, cache=True)
def stored_energies(springs, history, response, out):
    """out[p] = the elastic energy spring p holds (laws.stored_energy)."""
    for p in prange(len(response.delta_n)):
        e = p // 2
        out[p] = stored_energy(springs.law[e], response.delta_n[p], response.delta_s[p],
                               response.force_n[p], response.force_s[p], springs.kn[e],
                               springs.ks[e], springs.tensile_force[e],
                               springs.crack_width_max[e], history.opening[p],
                               history.plastic_n[p], history.plastic_s[p])


@njit(cache=True)
def column_sums(values):
    """(n, m) -> (m,): each column summed row by row, as numpy's axis-0 sum of a C-order
    array adds its rows (the same bits), without its overhead for a few columns (C2's
    dissipation by mechanism: 60 µs against 250)."""
    out = np.zeros(values.shape[1])
    for i in range(values.shape[0]):
        for j in range(values.shape[1]):
            out[j] += values[i, j]
    return out


@njit(cache=True)
def _serial_sum(values, free):
    total = 0.0
    for i in range(len(values)):
        if free[i]:
            total += values[i]
    return total


@njit(cache=True, inline="always")
def control_reaction(body_force, driven, drive):
    """R = −Σ drive·(force of the springs on each driven plate): the force that does work
    on the control displacement (compression: the top plate's reaction, exactly)."""
    total = 0.0
    for k in range(len(driven)):
        b = driven[k]
        total -= (drive[k, 0] * body_force[b, 0] + drive[k, 1] * body_force[b, 1]
                  + drive[k, 2] * body_force[b, 2])
    return total


@njit(cache=True, inline="always")
def servo_step(loading, reaction, mass, damping, dt, motion, energy):
    """Move the force-controlled plate along its direction under servo_ratio·R plus the
    springs' force on it, damped like a cell (its velocity along the direction in
    motion.velocity[servo, 0]); mass: its mass."""
    body = loading.servo
    direction = loading.servo_direction
    displacement, velocity, body_force = motion.displacement, motion.velocity, \
        motion.body_force
    applied = loading.servo_ratio * reaction
    f = (direction[0] * body_force[body, 0] + direction[1] * body_force[body, 1]
         + direction[2] * body_force[body, 2]) + applied
    motion.residual_sq[body] = f * f
    v_old = velocity[body, 0]
    f_damp = 0.0
    if v_old > 0.0:
        f_damp = -damping * abs(f)
    elif v_old < 0.0:
        f_damp = damping * abs(f)
    v_new = v_old + dt * (f + f_damp) / mass
    velocity[body, 0] = v_new
    for c in range(3):
        displacement[body, c] += v_new * dt * direction[c]
    energy.external_work[0] += applied * v_new * dt
    energy.damping_work[body] -= f_damp * 0.5 * (v_old + v_new) * dt
    energy.kinetic[body] = 0.5 * mass * v_new * v_new


@njit(cache=True, inline="always")
def crack_mouth(displacement, cells, heights):
    """CMOD of the bending beam: the x-displacement of the right cell's point on the
    bottom face minus the left one's (u + θ·y_c for a rigid body at height y_c)."""
    a = cells[0]
    b = cells[1]
    return ((displacement[b, 0] + displacement[b, 2] * heights[1])
            - (displacement[a, 0] + displacement[a, 2] * heights[0]))


def _relax_kernel(large_kinematics, coupled):
    """The relaxation driver of one specialisation (large kinematics, coupled springs
    present), calling that specialisation's spring kernel (_spring_forces_kernel)."""

    @njit(cache=True)
    def relax_specialised(control, loading, topology, springs, bodies, motion, history,
                          response, energy):
        """Move the driven plates by plate_step·drive per step (control.plate_steps[step]
        where given) for ramp_steps steps, then
        hold them and relax until the out-of-balance norm ≤ tolerance · max(|control
        reaction|, reaction_floor) (the solver passes the peak reaction reached so far as
        the floor); control, loading, ...: kernel_state's tuples. A servo plate
        (loading.servo ≥ 0) is pushed along servo_direction with servo_ratio·R and moves
        as a free body (its mass bodies.mass[servo, 0]); its out-of-balance force counts.

        CMOD control (control.cmod_gain > 0): plate_step raises the CMOD target
        control.cmod_target[0] (in/out) instead of moving the plates; every step the
        driven plates move by cmod_gain × (target − CMOD), at most move_max, backwards
        too (an integral servo, as a testing machine's closed loop); converged also needs
        |target − CMOD| ≤ tolerance × |target|.

        energy.external_work accumulates the plates' work. control.large: the springs'
        kinematics (spring_forces). Returns (steps, status, residual ratio);
        STATUS_WRONG_SPECIALISATION at once, nothing moved, if this specialisation does
        not cover the call: other kinematics, or coupled springs in a network of a paper
        specialisation (relax_of picks the one that does).
        """
        if (control.large != 0) != large_kinematics:
            return 0, STATUS_WRONG_SPECIALISATION, np.inf
        if not coupled:
            for e in range(len(springs.law)):
                if springs.law[e] == LAW_COUPLED:
                    return 0, STATUS_WRONG_SPECIALISATION, np.inf
        max_steps, ramp_steps, plate_step = control.max_steps, control.ramp_steps, \
            control.plate_step
        tolerance, check_every = control.tolerance, control.check_every
        cmod_gain, move_max, cmod_target = control.cmod_gain, control.move_max, \
            control.cmod_target
        schedule = control.plate_steps
        scheduled = len(schedule) > 0
        driven, drive, servo = loading.driven, loading.drive, loading.servo
        displacement, body_force = motion.displacement, motion.body_force
        free = bodies.free
        status = STATUS_MAX_ITERATIONS
        ratio = np.inf
        steps = 0
        cmod_error = 0.0
        for step in range(max_steps):
            moving = step < ramp_steps
            reaction_before = control_reaction(body_force, driven, drive)
            step_control = schedule[step] if scheduled and moving else plate_step
            move = step_control if moving else 0.0
            if cmod_gain > 0.0:
                if moving:
                    cmod_target[0] += step_control
                cmod_error = cmod_target[0] - crack_mouth(displacement, loading.cmod_cells,
                                                          loading.cmod_heights)
                move = min(max(cmod_gain * cmod_error, -move_max), move_max)
            if move != 0.0:
                for k in range(len(driven)):
                    for c in range(3):
                        displacement[driven[k], c] += move * drive[k, c]
            # constants of the closure: numba prunes the other three calls before typing,
            # so a specialisation compiles only its own spring kernel
            # (short names: the four calls below, one per specialisation, take the same six)
            u, top, spr, hist, resp, ener = (displacement, topology, springs, history,
                                             response, energy)
            if large_kinematics:
                if coupled:
                    _spring_forces_large_coupled(u, top, spr, hist, resp, ener)
                else:
                    _spring_forces_large_paper(u, top, spr, hist, resp, ener)
            elif coupled:
                _spring_forces_small_coupled(u, top, spr, hist, resp, ener)
            else:
                _spring_forces_small_paper(u, top, spr, hist, resp, ener)
            steps = step + 1
            check = steps % check_every == 0 or steps == ramp_steps or steps == max_steps
            # the residual and kinetic sums only where a check reads them
            gather_and_integrate(response.edge_force, topology, bodies, control.damping,
                                 control.dt, motion, energy, check)
            reaction = control_reaction(body_force, driven, drive)
            if move != 0.0:
                # The loading agent holds the plates against the springs' reaction R: its
                # work is R·Δc.
                energy.external_work[0] += 0.5 * (reaction_before + reaction) * move
            if servo >= 0:
                servo_step(loading, reaction, bodies.mass[servo, 0], control.damping,
                           control.dt, motion, energy)
            if check:
                residual_total = _serial_sum(motion.residual_sq, free)
                kinetic = _serial_sum(energy.kinetic, free)
                if servo >= 0:
                    residual_total += motion.residual_sq[servo]
                    kinetic += energy.kinetic[servo]
                residual = np.sqrt(residual_total)
                if not (np.isfinite(residual) and np.isfinite(kinetic)):
                    return steps, STATUS_NOT_FINITE, ratio
                if kinetic > control.energy_limit_factor * energy.external_work[0] + 1e-300 \
                        and steps > 2 * check_every:
                    return steps, STATUS_ENERGY_GROWTH, ratio
                scale = max(abs(reaction), control.reaction_floor)
                ratio = residual / scale if scale > 0.0 else residual
                mouth_settled = (cmod_gain <= 0.0
                                 or abs(cmod_error) <= tolerance * abs(cmod_target[0]))
                if steps >= ramp_steps and ratio <= tolerance and mouth_settled:
                    status = STATUS_CONVERGED
                    break
        return steps, status, ratio

    return relax_specialised


#: (large, coupled) -> the relaxation driver specialised on them (relax_of).
RELAX = {key: _relax_kernel(*key) for key in SPRING_FORCES}
#: The driver of a paper-law network under small kinematics (the presets' runs); the
#: others through relax_of.
relax = RELAX[(False, False)]


def relax_of(large, coupled):
    """The relaxation driver for these kinematics and law family (has_coupled)."""
    return RELAX[(bool(large), bool(coupled))]
