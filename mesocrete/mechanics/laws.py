"""Constitutive laws of one spring (paper §3.1, Fig. 10), each a pure scalar function.

A spring here is one integration point of a facet: a normal and a shear spring acting on
the relative displacement (δn, δs) of the two bodies at that point (δn > 0 opens).
Forces are the spring's own: Fn > 0 is tension. The kernels in `kernels.py` own the loop
over springs; these functions own the physics of one of them.

History variables (per spring, updated in place by the kernels from the returned values):
  opening    κ  — largest elastic opening reached in tension (mm), drives softening
  plastic_n  δp — plastic normal deformation from compressive yield (mm, ≤ 0)
  plastic_s     — plastic shear slip (mm), signed: the offset of the elastic shear force
  slip_total    — plastic shear slip accumulated over the whole path, Σ|Δ plastic_s| (mm)
  failed        — bit flags: FAILED_TENSION (past the tensile peak), FAILED_SHEAR
                  (cohesion exhausted in shear)

Rules (each tested on a single spring in tests/mechanics/test_laws.py):
  * Tension: linear (kn) to F_tmax, then linear softening to zero at δ = w_max. Unloading
    and reloading of a cracked spring follow the secant to the origin (damage), so a crack
    closes without residual force; no tension beyond w_max.
  * Compression: linear to δ_cmax, perfectly plastic beyond; unloading is elastic (kn)
    from the plastic offset δp. A closed crack carries compression with the full kn.
  * Shear: elastic ks; capacity (Mohr–Coulomb) c_eff + tan φ · max(−Fn, 0). The cohesion
    decays with the tensile damage (c_eff = c·F_env(κ)/F_tmax) and linearly with the
    accumulated slip (to zero at slip_total = slip_max), so slip back and forth wears the
    cohesion as slip one way does; then the spring has failed in shear: only residual
    friction (φ_res) remains. Slip beyond the capacity is plastic (its work dissipated).
  * Shear damage weakens tension too: the tension envelope (and the secant of a cracked
    spring) is scaled by the cohesion left, g = 1 − slip_total/slip_max, so a spring whose
    cohesion is exhausted carries no tension. Together with the first rule each damage
    weakens the other mode.
  * Elastic springs (inside aggregates) never crack or yield.
  * Plate contact: compression only; shear bonded (elastic) or Coulomb friction μ·|Fn|.

Dissipation by mechanism (N·mm, per spring, returned as increments ≥ 0 by `spring_law`, so
each spring's dissipation never decreases):
  tension         g·ΔD_t(κ), D_t(κ) = ∫₀^κ F_env − ½F_env(κ)·κ: the envelope's work less the
                  energy the secant still stores; ½F_tmax·w_max once fully open.
  shear_cohesion  c_eff·|Δ plastic_s|, and the stored tensile energy an open spring loses
                  when shear damage lowers its envelope.
  shear_friction  tan φ·(compression)·|Δ plastic_s|.
  compression     F_y·|Δδp| with F_y = kn·δ_cmax (perfect plasticity).
  plate_friction  μ·|Fn|·|Δ plastic_s| of a plate contact that slides (the specimen–platen
                  interface, not the concrete).
Their sum is the springs' work less their stored energy, up to the O(Δ²) difference
between the trapezoidal work and the return mapping (tested).
"""

from __future__ import annotations

import math

from numba import njit

LAW_ELASTIC, LAW_SOFTENING, LAW_CONTACT_BONDED, LAW_CONTACT_FRICTION = 0, 1, 2, 3
FAILED_TENSION, FAILED_SHEAR = 1, 2

#: Columns of the per-spring dissipation array, one per mechanism.
MECHANISMS = ("tension", "shear_cohesion", "shear_friction", "compression", "plate_friction")
TENSION, SHEAR_COHESION, SHEAR_FRICTION, COMPRESSION, PLATE_FRICTION = range(5)


@njit(cache=True, inline="always")
def tension_envelope(opening, kn, tensile_force, crack_width_max):
    """Force on the tension envelope at opening κ ≥ 0 (N)."""
    peak_opening = tensile_force / kn
    if opening <= peak_opening:
        return kn * opening
    if peak_opening >= crack_width_max or opening >= crack_width_max:
        return 0.0
    return tensile_force * (crack_width_max - opening) / (crack_width_max - peak_opening)


@njit(cache=True, inline="always")
def tension_dissipated(opening, kn, tensile_force, crack_width_max):
    """D_t(κ): energy a spring opened to κ has dissipated in tension (N·mm), the work
    along the envelope less what the secant stores: 0 before the peak, ½F_tmax·w_max at
    w_max and beyond (nondecreasing in κ)."""
    peak_opening = tensile_force / kn
    if opening <= peak_opening:
        return 0.0
    if peak_opening >= crack_width_max or opening >= crack_width_max:
        return 0.5 * tensile_force * max(crack_width_max, peak_opening)
    force = tension_envelope(opening, kn, tensile_force, crack_width_max)
    work = 0.5 * tensile_force * peak_opening \
        + 0.5 * (tensile_force + force) * (opening - peak_opening)
    return work - 0.5 * force * opening


@njit(cache=True, inline="always")
def cohesion_left(slip_total, slip_max):
    """g = 1 − slip_total/slip_max, clipped to [0, 1]: the share of the cohesion (and of
    the tension envelope) that shear damage has left."""
    left = 1.0 - slip_total / slip_max
    return left if left > 0.0 else 0.0


@njit(cache=True, inline="always")
def softening_normal(delta_n, kn, tensile_force, yield_deformation, crack_width_max,
                     opening, plastic_n, failed, intact):
    """Normal force of a mortar/interface spring; `intact` is the cohesion left g.

    Returns (Fn, opening, plastic_n, failed, tension dissipated, compression dissipated)
    with the updated history and this deformation's dissipation increments.
    """
    elastic = delta_n - plastic_n
    if elastic <= 0.0:
        # Compression (also a closed crack): elastic to δ_cmax, plastic beyond.
        force = kn * elastic
        dissipated = 0.0
        if elastic < -yield_deformation:
            plastic_before = plastic_n
            plastic_n = delta_n + yield_deformation
            force = -kn * yield_deformation
            dissipated = kn * yield_deformation * (plastic_before - plastic_n)
        return force, opening, plastic_n, failed, 0.0, dissipated
    if failed & FAILED_SHEAR:
        return 0.0, max(opening, elastic), plastic_n, failed, 0.0, 0.0
    dissipated = 0.0
    if elastic > opening:
        dissipated = intact * (tension_dissipated(elastic, kn, tensile_force, crack_width_max)
                               - tension_dissipated(opening, kn, tensile_force,
                                                    crack_width_max))
        opening = elastic
    envelope = intact * tension_envelope(opening, kn, tensile_force, crack_width_max)
    if opening * kn > tensile_force:
        failed |= FAILED_TENSION
    # Secant to the origin: on the envelope when elastic == opening, below it otherwise.
    force = envelope * (elastic / opening)
    return force, opening, plastic_n, failed, dissipated, 0.0


@njit(cache=True, inline="always")
def mohr_coulomb_shear(delta_s, ks, normal_force, cohesion, tan_friction, tan_residual,
                       tension_ratio, slip_max, plastic_s, slip_total, failed):
    """Shear force with a Mohr–Coulomb cap and slip-softening cohesion.

    The cohesion scales with the tensile damage (tension_ratio = F_env(κ)/F_tmax in [0, 1])
    and decays linearly with the accumulated plastic slip, to zero at slip_total =
    slip_max; then the spring is failed in shear and keeps only residual friction.
    Returns (Fs, plastic_s, slip_total, failed, cohesion dissipated, friction dissipated).
    """
    compression = -normal_force if normal_force < 0.0 else 0.0
    force = ks * (delta_s - plastic_s)
    if failed & FAILED_SHEAR:
        cohesive = 0.0
        frictional = tan_residual * compression
    else:
        cohesive = cohesion * tension_ratio * cohesion_left(slip_total, slip_max)
        frictional = (tan_friction if tension_ratio > 0.0 else tan_residual) * compression
    capacity = cohesive + frictional
    if abs(force) <= capacity:
        return force, plastic_s, slip_total, failed, 0.0, 0.0
    sign = 1.0 if force > 0.0 else -1.0
    plastic_after = delta_s - sign * capacity / ks
    slip = abs(plastic_after - plastic_s)
    slip_total += slip
    if not (failed & FAILED_SHEAR) and slip_total >= slip_max:
        # Cohesion is exhausted: from now on only residual friction.
        failed |= FAILED_SHEAR
    return sign * capacity, plastic_after, slip_total, failed, cohesive * slip, \
        frictional * slip


@njit(cache=True, inline="always")
def contact_normal(delta_n, kn):
    """Plate contact: compression only (the plate may lift off)."""
    return kn * delta_n if delta_n < 0.0 else 0.0


@njit(cache=True, inline="always")
def friction_shear(delta_s, ks, normal_force, friction, plastic_s):
    """Coulomb friction without cohesion. Returns (Fs, plastic_s, dissipated)."""
    compression = -normal_force if normal_force < 0.0 else 0.0
    capacity = friction * compression
    force = ks * (delta_s - plastic_s)
    if abs(force) <= capacity:
        return force, plastic_s, 0.0
    sign = 1.0 if force > 0.0 else -1.0
    plastic_after = delta_s - sign * capacity / ks
    return sign * capacity, plastic_after, capacity * abs(plastic_after - plastic_s)


@njit(cache=True, inline="always")
def spring_law(dn, ds, kind, kn, ks, tensile_force, yield_deformation, cohesion,
               tan_friction, tan_residual, crack_width_max, slip_max, opening, plastic_n,
               plastic_s, slip_total, failed):
    """Forces of one integration point at deformation (δn, δs) from its history.

    The one dispatch over the laws that both solution methods call. Pure: returns
    (Fn, Fs, opening, plastic_n, plastic_s, slip_total, failed, and the dissipation
    increments of MECHANISMS: tension, shear_cohesion, shear_friction, compression,
    plate_friction), the history after this deformation and what reaching it dissipated.
    """
    if kind == LAW_ELASTIC:
        return kn * dn, ks * ds, opening, plastic_n, plastic_s, slip_total, failed, \
            0.0, 0.0, 0.0, 0.0, 0.0
    if kind == LAW_CONTACT_BONDED:
        return contact_normal(dn, kn), ks * ds, opening, plastic_n, plastic_s, slip_total, \
            failed, 0.0, 0.0, 0.0, 0.0, 0.0
    if kind == LAW_CONTACT_FRICTION:
        fn = contact_normal(dn, kn)
        fs, plastic_s, d_plate = friction_shear(ds, ks, fn, tan_friction, plastic_s)
        return fn, fs, opening, plastic_n, plastic_s, slip_total, failed, 0.0, 0.0, 0.0, \
            0.0, d_plate
    intact_before = cohesion_left(slip_total, slip_max)
    fn, opening, plastic_n, failed, d_tension, d_compression = softening_normal(
        dn, kn, tensile_force, yield_deformation, crack_width_max, opening, plastic_n, failed,
        intact_before)
    ratio = 1.0
    if opening * kn > tensile_force:
        ratio = tension_envelope(opening, kn, tensile_force, crack_width_max) / tensile_force
    fs, plastic_s, slip_total, failed, d_cohesion, d_friction = mohr_coulomb_shear(
        ds, ks, fn, cohesion, tan_friction, tan_residual, ratio, slip_max, plastic_s,
        slip_total, failed)
    if fn > 0.0:
        # The slip of this step lowered the open spring's envelope: it loses that share of
        # its stored energy (½·Fn·δe), to shear. (Friction needs compression, so the
        # shear force above does not depend on a tensile Fn.)
        intact_after = cohesion_left(slip_total, slip_max) if not (failed & FAILED_SHEAR) \
            else 0.0
        if intact_after < intact_before:
            share = 1.0 - intact_after / intact_before
            d_cohesion += 0.5 * fn * (dn - plastic_n) * share
            fn -= fn * share
    return fn, fs, opening, plastic_n, plastic_s, slip_total, failed, d_tension, \
        d_cohesion, d_friction, d_compression, 0.0


@njit(cache=True, inline="always")
def tension_fracture_energy(tensile_force, kn, crack_width_max):
    """Energy one softening spring dissipates when fully opened: ½·F_tmax·w_max (N·mm)."""
    peak_opening = tensile_force / kn
    return 0.5 * tensile_force * max(crack_width_max, peak_opening)


def tan_deg(angle_deg: float) -> float:
    return math.tan(math.radians(angle_deg))
