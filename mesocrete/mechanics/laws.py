"""Constitutive laws of one spring (paper §3.1, Fig. 10), each a pure scalar function.

A spring here is one integration point of a facet: a normal and a shear spring acting on
the relative displacement (δn, δs) of the two bodies at that point (δn > 0 opens).
Forces are the spring's own: Fn > 0 is tension. The kernels in `kernels.py` own the loop
over springs; these functions own the physics of one of them.

History variables (per spring, updated in place by the kernels from the returned values):
  opening   κ  — largest elastic opening reached in tension (mm), drives softening
  plastic_n δp — plastic normal deformation from compressive yield (mm, ≤ 0)
  plastic_s    — plastic shear slip (mm)
  failed       — bit flags: FAILED_TENSION (past the tensile peak), FAILED_SHEAR
                 (cohesion exhausted in shear)

Rules (each tested on a single spring in tests/mechanics/test_laws.py):
  * Tension: linear (kn) to F_tmax, then linear softening to zero at δ = w_max. Unloading
    and reloading of a cracked spring follow the secant to the origin (damage), so a crack
    closes without residual force; no tension beyond w_max.
  * Compression: linear to δ_cmax, perfectly plastic beyond; unloading is elastic (kn)
    from the plastic offset δp. A closed crack carries compression with the full kn.
  * Shear: elastic ks; capacity (Mohr–Coulomb) c_eff + tan φ · max(−Fn, 0). The cohesion
    decays with the tensile damage (c_eff = c·F_env(κ)/F_tmax) and linearly with the
    plastic slip (to zero at slip_max); then the spring has failed in shear: only residual
    friction (φ_res) remains and it carries no tension. Slip beyond the capacity is
    plastic (friction work is dissipated).
  * Elastic springs (inside aggregates) never crack or yield.
  * Plate contact: compression only; shear bonded (elastic) or Coulomb friction μ·|Fn|.
"""

from __future__ import annotations

import math

from numba import njit

LAW_ELASTIC, LAW_SOFTENING, LAW_CONTACT_BONDED, LAW_CONTACT_FRICTION = 0, 1, 2, 3
FAILED_TENSION, FAILED_SHEAR = 1, 2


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
def softening_normal(delta_n, kn, tensile_force, yield_deformation, crack_width_max,
                     opening, plastic_n, failed):
    """Normal force of a mortar/interface spring.

    Returns (Fn, opening, plastic_n, failed) with the updated history.
    """
    elastic = delta_n - plastic_n
    if elastic <= 0.0:
        # Compression (also a closed crack): elastic to δ_cmax, plastic beyond.
        force = kn * elastic
        if elastic < -yield_deformation:
            plastic_n = delta_n + yield_deformation
            force = -kn * yield_deformation
        return force, opening, plastic_n, failed
    if failed & FAILED_SHEAR:
        return 0.0, max(opening, elastic), plastic_n, failed
    if elastic > opening:
        opening = elastic
    envelope = tension_envelope(opening, kn, tensile_force, crack_width_max)
    if opening * kn > tensile_force:
        failed |= FAILED_TENSION
    # Secant to the origin: on the envelope when elastic == opening, below it otherwise.
    force = envelope * (elastic / opening)
    return force, opening, plastic_n, failed


@njit(cache=True, inline="always")
def mohr_coulomb_shear(delta_s, ks, normal_force, cohesion, tan_friction, tan_residual,
                       tension_ratio, slip_max, plastic_s, failed):
    """Shear force with a Mohr–Coulomb cap and slip-softening cohesion.

    The cohesion scales with the tensile damage (tension_ratio = F_env(κ)/F_tmax in [0, 1])
    and decays linearly with the plastic slip, to zero at |slip| = slip_max; then the
    spring is failed in shear and keeps only residual friction. Returns
    (Fs, plastic_s, failed).
    """
    compression = -normal_force if normal_force < 0.0 else 0.0
    force = ks * (delta_s - plastic_s)
    if failed & FAILED_SHEAR:
        capacity = tan_residual * compression
    else:
        slip_left = 1.0 - abs(plastic_s) / slip_max
        if slip_left < 0.0:
            slip_left = 0.0
        tan_phi = tan_friction if tension_ratio > 0.0 else tan_residual
        capacity = cohesion * tension_ratio * slip_left + tan_phi * compression
    if abs(force) > capacity:
        sign = 1.0 if force > 0.0 else -1.0
        plastic_s = delta_s - sign * capacity / ks
        force = sign * capacity
        if not (failed & FAILED_SHEAR) and abs(plastic_s) >= slip_max:
            # Cohesion is exhausted: from now on only residual friction.
            failed |= FAILED_SHEAR
    return force, plastic_s, failed


@njit(cache=True, inline="always")
def contact_normal(delta_n, kn):
    """Plate contact: compression only (the plate may lift off)."""
    return kn * delta_n if delta_n < 0.0 else 0.0


@njit(cache=True, inline="always")
def friction_shear(delta_s, ks, normal_force, friction, plastic_s):
    """Coulomb friction without cohesion. Returns (Fs, plastic_s)."""
    compression = -normal_force if normal_force < 0.0 else 0.0
    capacity = friction * compression
    force = ks * (delta_s - plastic_s)
    if abs(force) > capacity:
        sign = 1.0 if force > 0.0 else -1.0
        plastic_s = delta_s - sign * capacity / ks
        force = sign * capacity
    return force, plastic_s


@njit(cache=True, inline="always")
def spring_law(dn, ds, kind, kn, ks, tensile_force, yield_deformation, cohesion,
               tan_friction, tan_residual, crack_width_max, slip_max, opening, plastic_n,
               plastic_s, failed):
    """Forces of one integration point at deformation (δn, δs) from its history.

    The one dispatch over the laws that both solution methods call. Pure: returns
    (Fn, Fs, opening, plastic_n, plastic_s, failed), the history after this deformation.
    """
    if kind == LAW_ELASTIC:
        return kn * dn, ks * ds, opening, plastic_n, plastic_s, failed
    if kind == LAW_CONTACT_BONDED:
        return contact_normal(dn, kn), ks * ds, opening, plastic_n, plastic_s, failed
    if kind == LAW_CONTACT_FRICTION:
        fn = contact_normal(dn, kn)
        fs, plastic_s = friction_shear(ds, ks, fn, tan_friction, plastic_s)
        return fn, fs, opening, plastic_n, plastic_s, failed
    fn, opening, plastic_n, failed = softening_normal(
        dn, kn, tensile_force, yield_deformation, crack_width_max, opening, plastic_n, failed)
    ratio = 1.0
    if opening * kn > tensile_force:
        ratio = tension_envelope(opening, kn, tensile_force, crack_width_max) / tensile_force
    fs, plastic_s, failed = mohr_coulomb_shear(
        ds, ks, fn, cohesion, tan_friction, tan_residual, ratio, slip_max, plastic_s, failed)
    return fn, fs, opening, plastic_n, plastic_s, failed


@njit(cache=True, inline="always")
def tension_fracture_energy(tensile_force, kn, crack_width_max):
    """Energy one softening spring dissipates when fully opened: ½·F_tmax·w_max (N·mm)."""
    peak_opening = tensile_force / kn
    return 0.5 * tensile_force * max(crack_width_max, peak_opening)


def tan_deg(angle_deg: float) -> float:
    return math.tan(math.radians(angle_deg))
