"""numba kernels of the explicit solver: pure functions of plain arrays, no I/O.

One step (central differences with local non-viscous damping):
  1. `spring_forces` (parallel over springs): relative displacement at each integration
     point → force from the spring's law, history update, trapezoidal spring work.
  2. `gather_and_integrate` (parallel over bodies): each body sums its springs in a fixed
     (CSR) order — so results are bitwise identical on any thread count — then damps,
     updates velocity and displacement, and writes its own energy and residual terms.
  3. `relax` (serial driver) moves the top plate, calls 1 and 2, accumulates the plate's
     work and checks convergence, NaN and energy blow-up every few steps. Sums over
     bodies are serial loops in index order (deterministic).

Sign conventions: a spring's force F (tension > 0 along its normal a→b) pulls body a by
+F and body b by −F. Energies in N·mm.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .laws import (
    LAW_CONTACT_BONDED,
    LAW_CONTACT_FRICTION,
    LAW_ELASTIC,
    contact_normal,
    friction_shear,
    mohr_coulomb_shear,
    softening_normal,
    tension_envelope,
)

STATUS_CONVERGED, STATUS_MAX_ITERATIONS, STATUS_NOT_FINITE, STATUS_ENERGY_GROWTH = 0, 1, 2, 3


@njit(parallel=True, cache=True)
def spring_forces(displacement, body_a, body_b, lever_a, lever_b, normal, kn, ks, law,
                  tensile_force, yield_deformation, cohesion, tan_friction, tan_residual,
                  crack_width_max, opening, plastic_n, plastic_s, failed,
                  force_n, force_s, delta_n, delta_s, force_xy, spring_work):
    """Update every spring from the current body displacements (n_bodies, 3).

    In/out per spring: history (opening, plastic_n, plastic_s, failed), forces
    (force_n, force_s, force_xy (n, 2)), last deformation (delta_n, delta_s) and the
    accumulated work done on the spring (spring_work).
    """
    for i in prange(len(kn)):
        a = body_a[i]
        b = body_b[i]
        # displacement of the integration point as carried by each rigid body
        ax = displacement[a, 0] - displacement[a, 2] * lever_a[i, 1]
        ay = displacement[a, 1] + displacement[a, 2] * lever_a[i, 0]
        bx = displacement[b, 0] - displacement[b, 2] * lever_b[i, 1]
        by = displacement[b, 1] + displacement[b, 2] * lever_b[i, 0]
        nx = normal[i, 0]
        ny = normal[i, 1]
        dx = bx - ax
        dy = by - ay
        dn = dx * nx + dy * ny
        ds = -dx * ny + dy * nx  # tangent t = (−ny, nx)
        kind = law[i]
        offset_before = plastic_n[i]
        if kind == LAW_ELASTIC:
            fn = kn[i] * dn
            fs = ks[i] * ds
        elif kind == LAW_CONTACT_BONDED:
            fn = contact_normal(dn, kn[i])
            fs = ks[i] * ds
        elif kind == LAW_CONTACT_FRICTION:
            fn = contact_normal(dn, kn[i])
            fs, plastic_s[i] = friction_shear(ds, ks[i], fn, tan_friction[i], plastic_s[i])
        else:
            fn, opening[i], plastic_n[i], failed[i] = softening_normal(
                dn, kn[i], tensile_force[i], yield_deformation[i], crack_width_max,
                opening[i], plastic_n[i], failed[i])
            ratio = 1.0
            if opening[i] * kn[i] > tensile_force[i]:
                ratio = tension_envelope(opening[i], kn[i], tensile_force[i],
                                         crack_width_max) / tensile_force[i]
            fs, plastic_s[i], failed[i] = mohr_coulomb_shear(
                ds, ks[i], fn, cohesion[i], tan_friction[i], tan_residual[i], ratio,
                plastic_s[i], failed[i])
        # Trapezoidal work, split where the normal force changes slope at zero elastic
        # deformation (contact lift-off, crack closure): exact for piecewise-linear laws,
        # so chatter of a contact does not pollute the energy balance.
        before = delta_n[i] - offset_before
        if before * (dn - plastic_n[i]) < 0.0:
            work_n = 0.5 * force_n[i] * (offset_before - delta_n[i]) \
                + 0.5 * fn * (dn - offset_before)
        else:
            work_n = 0.5 * (force_n[i] + fn) * (dn - delta_n[i])
        spring_work[i] += work_n + 0.5 * (force_s[i] + fs) * (ds - delta_s[i])
        force_n[i] = fn
        force_s[i] = fs
        delta_n[i] = dn
        delta_s[i] = ds
        force_xy[i, 0] = fn * nx - fs * ny
        force_xy[i, 1] = fn * ny + fs * nx


@njit(parallel=True, cache=True)
def gather_and_integrate(force_xy, lever_a, lever_b, offsets, spring_index, is_b, free,
                         mass, lever, damping, dt, displacement, velocity, body_force,
                         residual_sq, damping_work, kinetic):
    """Sum spring forces on every body; integrate the free ones.

    body_force (n_bodies, 3) receives fx, fy, moment; for kinematic bodies (plates) it is
    the reaction the springs exert on them. residual_sq: |f|² + (M/lever)²; damping_work
    accumulates; kinetic is the half-step kinetic energy.
    """
    for body in prange(len(free)):
        fx = 0.0
        fy = 0.0
        moment = 0.0
        for k in range(offsets[body], offsets[body + 1]):
            s = spring_index[k]
            if is_b[k]:
                px = -force_xy[s, 0]
                py = -force_xy[s, 1]
                rx = lever_b[s, 0]
                ry = lever_b[s, 1]
            else:
                px = force_xy[s, 0]
                py = force_xy[s, 1]
                rx = lever_a[s, 0]
                ry = lever_a[s, 1]
            fx += px
            fy += py
            moment += rx * py - ry * px
        body_force[body, 0] = fx
        body_force[body, 1] = fy
        body_force[body, 2] = moment
        if not free[body]:
            continue
        scaled_moment = moment / lever[body]
        residual_sq[body] = fx * fx + fy * fy + scaled_moment * scaled_moment
        energy = 0.0
        dissipated = 0.0
        for c in range(3):
            f = body_force[body, c]
            v_old = velocity[body, c]
            # Local non-viscous damping (Cundall): opposes the motion with α|f|.
            f_damp = 0.0
            if v_old > 0.0:
                f_damp = -damping * abs(f)
            elif v_old < 0.0:
                f_damp = damping * abs(f)
            v_new = v_old + dt * (f + f_damp) / mass[body, c]
            velocity[body, c] = v_new
            displacement[body, c] += v_new * dt
            dissipated -= f_damp * 0.5 * (v_old + v_new) * dt
            energy += 0.5 * mass[body, c] * v_new * v_new
        damping_work[body] += dissipated
        kinetic[body] = energy


@njit(cache=True)
def _serial_sum(values, free):
    total = 0.0
    for i in range(len(values)):
        if free[i]:
            total += values[i]
    return total


@njit(cache=True)
def relax(max_steps, ramp_steps, plate_step, top, tolerance, check_every,
          energy_limit_factor,
          # network
          body_a, body_b, lever_a, lever_b, normal, kn, ks, law, tensile_force,
          yield_deformation, cohesion, tan_friction, tan_residual, crack_width_max,
          offsets, spring_index, is_b, free, mass, lever, damping, dt,
          # state (in/out)
          displacement, velocity, body_force, opening, plastic_n, plastic_s, failed,
          force_n, force_s, delta_n, delta_s, force_xy, spring_work,
          residual_sq, damping_work, kinetic, external_work):
    """Move the top plate down by plate_step per step for ramp_steps steps, then hold it
    and relax until the out-of-balance norm ≤ tolerance · |plate reaction|.

    external_work: 1-element array, accumulated. Returns (steps, status, residual ratio).
    """
    status = STATUS_MAX_ITERATIONS
    ratio = np.inf
    steps = 0
    for step in range(max_steps):
        moving = step < ramp_steps
        reaction_before = body_force[top, 1]
        if moving:
            displacement[top, 1] -= plate_step
        spring_forces(displacement, body_a, body_b, lever_a, lever_b, normal, kn, ks, law,
                      tensile_force, yield_deformation, cohesion, tan_friction,
                      tan_residual, crack_width_max, opening, plastic_n, plastic_s, failed,
                      force_n, force_s, delta_n, delta_s, force_xy, spring_work)
        gather_and_integrate(force_xy, lever_a, lever_b, offsets, spring_index, is_b, free,
                             mass, lever, damping, dt, displacement, velocity, body_force,
                             residual_sq, damping_work, kinetic)
        if moving:
            # The loading agent holds the plate against the springs' reaction R:
            # its work is −R·Δu, with Δu = −plate_step (downwards).
            external_work[0] += 0.5 * (reaction_before + body_force[top, 1]) * plate_step
        steps = step + 1
        if steps % check_every == 0 or steps == ramp_steps or steps == max_steps:
            residual = np.sqrt(_serial_sum(residual_sq, free))
            energy = _serial_sum(kinetic, free)
            if not (np.isfinite(residual) and np.isfinite(energy)):
                return steps, STATUS_NOT_FINITE, ratio
            if energy > energy_limit_factor * external_work[0] + 1e-300 and steps > 2 * check_every:
                return steps, STATUS_ENERGY_GROWTH, ratio
            scale = abs(body_force[top, 1])
            ratio = residual / scale if scale > 0.0 else residual
            if steps >= ramp_steps and ratio <= tolerance:
                status = STATUS_CONVERGED
                break
    return steps, status, ratio
