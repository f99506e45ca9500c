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
    (The coupled law may instead soften in compression: compressive_yield.)
  * Shear: elastic ks; capacity (Mohr–Coulomb) c_eff + tan φ · max(−Fn, 0). The cohesion
    decays with the tensile damage (c_eff = c·F_env(κ)/F_tmax) and linearly with the
    accumulated slip (to zero at slip_total = slip_max), so slip back and forth wears the
    cohesion as slip one way does; then the spring has failed in shear: only residual
    friction (φ_res) remains. Slip beyond the capacity is plastic (its work dissipated).
  * Shear damage weakens tension too: the tension envelope (and the secant of a cracked
    spring) is scaled by the cohesion left, g = 1 − slip_total/slip_max, so a spring whose
    cohesion is exhausted carries no tension. Together with the first rule each damage
    weakens the other mode.
  * Elastic springs (inside aggregates, unless materials gives them a strength: then they
    follow the cracking law with their own constants) never crack or yield.
  * Plate contact: compression only; shear bonded (elastic) or Coulomb friction μ·|Fn|.

Dissipation by mechanism (N·mm, per spring, returned as increments ≥ 0 by `spring_law`, so
each spring's dissipation never decreases):
  tension         g·ΔD_t(κ), D_t(κ) = ∫₀^κ F_env − ½F_env(κ)·κ: the envelope's work less the
                  energy the secant still stores; ½F_tmax·w_max once fully open.
  shear_cohesion  c_eff·|Δ plastic_s|, and the stored tensile energy an open spring loses
                  when shear damage lowers its envelope.
  shear_friction  tan φ·(compression)·|Δ plastic_s|.
  compression     F_y·|Δδp| with F_y = kn·δ_cmax (perfect plasticity; the coupled law's
                  optional softening cap: ∫F_y(c) dc).
  plate_friction  μ·|Fn|·|Δ plastic_s| of a plate contact that slides (the specimen–platen
                  interface, not the concrete).
Their sum is the springs' work less their stored energy, up to the O(Δ²) difference
between the trapezoidal work and the return mapping (tested).
"""

from __future__ import annotations

import math

from numba import njit

LAW_ELASTIC, LAW_SOFTENING, LAW_CONTACT_BONDED, LAW_CONTACT_FRICTION, LAW_COUPLED = range(5)
#: The laws of springs that crack (materials.model "paper": LAW_SOFTENING, "coupled":
#: LAW_COUPLED).
CRACKING_LAWS = (LAW_SOFTENING, LAW_COUPLED)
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
    if slip_total == 0.0 and slip_max > 0.0:
        return 1.0    # what the expression below gives then, without its division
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
    # (elastic / opening is 1 exactly when the two are equal and finite: no division then)
    if elastic == opening and opening < math.inf:
        force = envelope
    else:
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


# --- the coupled law (materials.model = "coupled") --------------------------------------
#
# One failure surface and one damage variable for tension and shear (after the elliptic
# envelope of Grassl's lattice damage models, OOFEM "latticedamage"; docs/SPRING_LAWS.md):
#   * Surface: the ellipse in (Fn, Fs) through the tensile strength F_t (Fs = 0), the shear
#     strength F_s = q·F_t at Fn = 0 and the compressive yield force F_c = kn·δ_cmax
#     (Fs = 0), symmetric in Fs.
#   * Loading: ρ = |F_e| / |the surface's point on the ray of F_e|, F_e = (kn·δn_e, ks·δs)
#     the undamaged force (δn_e = δn − δp); κ = the largest ρ reached (stored as the
#     equivalent opening κ·F_t/kn in `opening`, mm: in pure tension, the opening itself),
#     tracked from the surface on: below it (κ ≤ 1) κ changes nothing, so a force inside
#     the surface leaves `opening` as it was, without computing ρ.
#   * Damage: linear softening in κ, 1 − D = s(κ)/κ with s = (κ_f − κ)/(κ_f − 1), κ_f =
#     w_max·kn/F_t: in pure tension exactly the paper's law (F_t to zero at w_max, secant
#     unloading). The same softening in every direction ties the energies of the modes:
#     G_II/G_I = q²·kn/ks (the energy ½·F0²·κ_f/k of each direction).
#   * Forces: Fn = (1 − D)·kn·δn_e when open, kn·δn_e when closed (a crack carries
#     compression; plastic at F_c as the paper's law); Fs = (1 − D)·ks·δs + (1 − s)·F_f,
#     where F_f is a Coulomb slider (ks, capacity tan φ·max(−Fn, 0)) weighted by the
#     share of the strength lost, 1 − s(κ): the shear force goes from the surface to
#     friction, never above the larger of the two, and a crushed or sheared spring keeps
#     only friction. (Weighted by D instead, the sum overshoots both by up to half.)
# Dissipation: what the damage releases (exact along a fixed direction), to tension and to
# shear (cohesion) by the shares of the elastic energy, less what the slider takes up;
# (1 − s)·tan φ·|Fn|·|Δslip| to friction; F_c·|Δδp| to compression.


#: The coupled law's constants of one spring that follow from its others, per edge
#: (kernel_state.Springs.coupled, computed once by coupled_constants when the Springs are
#: made), so that no step recomputes them: F_t/kn, κ_f; the ellipse's reciprocal half
#: axes along Fn and Fs, its centre over the first half axis squared, (centre/half)² − 1
#: (half: the half axis along Fn); and three rounded ones that only coupled_loading's
#: screening reads: (F_t/kn)²/half², (F_t/kn)²/axis_s², 2·centre·(F_t/kn)/half².
COUPLED_CONSTANTS = ("peak_opening", "kappa_failure", "inverse_half", "inverse_axis_s",
                     "centre_over_half_squared", "constant", "screen_normal",
                     "screen_shear", "screen_linear")
N_COUPLED_CONSTANTS = len(COUPLED_CONSTANTS)

#: coupled_loading's screening margins (relative): far above the rounding of the
#: expressions they stand in for (tens of ulps, 1e-14), so that a screened answer is
#: always the one the exact expressions give (the module's tests check it on random
#: forces and histories).
INSIDE_MARGIN = 1e-9
ABOVE_MARGIN = 1e-12


@njit(cache=True, inline="always")
def coupled_constants(kn, tensile_force, yield_deformation, shear_strength, crack_width_max):
    """The COUPLED_CONSTANTS of one coupled spring: the ellipse through F_t, (0, ±F_s) and
    −F_c, F_c = kn·δ_cmax, and the softening's κ_f = w_max·kn/F_t."""
    peak_opening = tensile_force / kn
    compressive_force = kn * yield_deformation
    half = 0.5 * (tensile_force + compressive_force)
    centre = 0.5 * (tensile_force - compressive_force)
    axis_s = shear_strength * half / math.sqrt(tensile_force * compressive_force)
    half_squared = half * half
    peak_squared = peak_opening * peak_opening
    return (peak_opening, crack_width_max / peak_opening, 1.0 / half, 1.0 / axis_s,
            centre / half_squared, (centre / half) ** 2 - 1.0, peak_squared / half_squared,
            peak_squared / (axis_s * axis_s), 2.0 * centre * peak_opening / half_squared)


@njit(cache=True, inline="always")
def ellipse_ratio(fn, fs, inverse_half, inverse_axis_s, centre_over_half_squared, constant):
    """ρ ≥ 0: the force (fn, fs) as a fraction of the point where its ray from the
    origin meets the ellipse (1 on the surface), given its coupled_constants: 1/t for the
    positive root t of quadratic·t² − 2·linear·t + constant = 0 on the ray t·(fn, fs),
    written as quadratic/(linear + √(linear² − quadratic·constant)) for one division
    (constant < 0: the root exceeds |linear|, so the denominator is positive)."""
    quadratic = (fn * inverse_half) ** 2 + (fs * inverse_axis_s) ** 2
    if quadratic == 0.0:
        return 0.0
    linear = fn * centre_over_half_squared
    return quadratic / (linear + math.sqrt(linear * linear - quadratic * constant))


@njit(cache=True, inline="always")
def inside_surface(fn, fs, constants):
    """Whether the force (fn, fs) lies inside the ellipse or on it (ρ ≤ 1), without ρ's
    root and division: the ray's quadratic (ellipse_ratio) at t = 1 is not positive."""
    quadratic = (fn * constants[2]) ** 2 + (fs * constants[3]) ** 2
    return quadratic - 2.0 * fn * constants[4] + constants[5] <= 0.0


@njit(cache=True, inline="always")
def coupled_loading(fn, fs, opening, constants):
    """κ = max(κ_before, ρ) of the undamaged force (fn, fs) from the stored opening
    (κ_before = opening/peak_opening, ρ = ellipse_ratio), to the last bit, computing only
    what decides it:
      * the force scaled by 1/κ_before clearly inside the ellipse (its quadratic form
        times opening², from the rounded screening constants, below −INSIDE_MARGIN times
        the form's terms): ρ < κ_before by far more than rounding, so κ is κ_before and ρ
        is not computed (a spring unloading from its largest load);
      * else ρ, and ρ·peak_opening clearly above the opening: κ is ρ and κ_before is not
        computed (a spring loaded further, most springs under a steady loading);
      * else both, and their max, as the expression reads."""
    peak_opening, _, inverse_half, inverse_axis_s, centre_over_half_squared, constant, \
        screen_normal, screen_shear, screen_linear = constants
    quadratic = fn * fn * screen_normal + fs * fs * screen_shear
    linear = fn * opening * screen_linear
    closing = constant * (opening * opening)    # constant < 0
    if quadratic - linear + closing < -INSIDE_MARGIN * (quadratic + abs(linear) - closing):
        return opening / peak_opening
    ratio = ellipse_ratio(fn, fs, inverse_half, inverse_axis_s, centre_over_half_squared,
                          constant)
    if ratio * peak_opening > opening * (1.0 + ABOVE_MARGIN):
        return ratio
    return max(opening / peak_opening, ratio)


@njit(cache=True, inline="always")
def coupled_strength_left(kappa, kappa_failure):
    """s(κ): the share of the strength left, 1 up to the surface, linear to 0 at κ_f."""
    if kappa <= 1.0:
        return 1.0
    if kappa_failure <= 1.0 or kappa >= kappa_failure:
        return 0.0
    return (kappa_failure - kappa) / (kappa_failure - 1.0)


@njit(cache=True, inline="always")
def coupled_dissipated(kappa, kappa_failure, left):
    """g(κ): what a spring loaded along one direction to κ has dissipated, in units of
    twice its elastic energy at the surface (κ = 1): the work ½ + ∫₁^κ s less the stored
    ½·s(κ)·κ (in pure tension g·kn·(F_t/kn)² is the paper law's D_t); left: s(κ)."""
    if kappa <= 1.0:
        return 0.0
    if kappa_failure <= 1.0:
        return 0.5
    if kappa >= kappa_failure:
        return 0.5 * kappa_failure
    excess = kappa - 1.0
    work = 0.5 + excess - 0.5 * excess * excess / (kappa_failure - 1.0)
    return work - 0.5 * left * kappa


@njit(cache=True, inline="always")
def coupled_damage(kappa, left):
    """D(κ) = 1 − s(κ)/κ: the secant of linear softening in the normalized loading κ;
    left: s(κ) (coupled_strength_left)."""
    if kappa <= 1.0:
        return 0.0
    return 1.0 - left / kappa


#: The compressive cap's softening (coupled law, optional): the yield force falls linearly
#: with the compressive plastic deformation c = −δp to this share of F_c, which remains
#: (assumed, not fitted: a crushed spring keeps some strength, so that cells never pass
#: through one another freely; docs/SPRING_LAWS.md).
COMPRESSIVE_RESIDUAL = 0.2


@njit(cache=True, inline="always")
def compressive_yield(crushed, yield_deformation, softening):
    """δ_y(c): the elastic compression a spring yields at after a compressive plastic
    deformation c (mm). softening r > 1: linear from δ_cmax to COMPRESSIVE_RESIDUAL·δ_cmax
    over c = r·δ_cmax; r = 0: perfectly plastic."""
    if softening <= 0.0:
        return yield_deformation
    falling = yield_deformation - (1.0 - COMPRESSIVE_RESIDUAL) * crushed / softening
    return max(falling, COMPRESSIVE_RESIDUAL * yield_deformation)


@njit(cache=True, inline="always")
def softening_cap(dn, plastic_n, yield_deformation, softening):
    """Return mapping of a spring compressed past its softening cap. Returns (plastic_n
    after, ∫δ_y dc in mm²: the plastic work over kn). On the falling branch
    dn + c = −δ_y(c) is linear in c (slope 1 − (1 − R)/r > 0 for r > 1), then the plateau."""
    crushed_before = -plastic_n
    rate = (1.0 - COMPRESSIVE_RESIDUAL) / softening
    end = softening * yield_deformation       # c where the residual plateau begins
    crushed = (-dn - yield_deformation) / (1.0 - rate)
    if crushed > end:
        crushed = -dn - COMPRESSIVE_RESIDUAL * yield_deformation
    # ∫ δ_y dc from crushed_before to crushed: trapezoids on the falling piece and plateau
    split = min(max(end, crushed_before), crushed)
    falling = 0.5 * (compressive_yield(crushed_before, yield_deformation, softening)
                     + compressive_yield(split, yield_deformation, softening)) * \
        (split - crushed_before)
    plateau = COMPRESSIVE_RESIDUAL * yield_deformation * (crushed - split)
    return -crushed, falling + plateau


@njit(cache=True, inline="always")
def coupled_compression(dn, kn, yield_deformation, softening, plastic_n):
    """The coupled law's compressive cap: (elastic part of dn, plastic_n after, its
    dissipation); perfectly plastic at softening 0, else softening_cap's."""
    elastic = dn - plastic_n
    d_compression = 0.0
    if softening <= 0.0:
        if elastic < -yield_deformation:
            plastic_before = plastic_n
            plastic_n = dn + yield_deformation
            elastic = -yield_deformation
            d_compression = kn * yield_deformation * (plastic_before - plastic_n)
    elif elastic < -compressive_yield(-plastic_n, yield_deformation, softening):
        plastic_n, plastic_work = softening_cap(dn, plastic_n, yield_deformation, softening)
        elastic = dn - plastic_n
        d_compression = kn * plastic_work
    return elastic, plastic_n, d_compression


@njit(cache=True, inline="always")
def coupled_law(dn, ds, kn, ks, yield_deformation, tan_friction, softening, constants,
                opening, plastic_n, plastic_s, slip_total, failed):
    """Forces of a coupled-law spring; returns spring_law's tuple. softening: the
    compressive cap's (compressive_yield; 0: perfectly plastic); constants: the spring's
    coupled_constants."""
    peak_opening, kappa_failure = constants[0], constants[1]
    elastic, plastic_n, d_compression = coupled_compression(dn, kn, yield_deformation,
                                                            softening, plastic_n)
    # A force inside the surface of a spring never beyond it: κ ≤ 1, not tracked (most
    # springs, most of a run: no root, no division)
    kappa, opening_after = 1.0, opening
    if opening > peak_opening or not inside_surface(kn * elastic, ks * ds, constants):
        kappa = coupled_loading(kn * elastic, ks * ds, opening, constants)
        opening_after = kappa * peak_opening
    if kappa <= 1.0:
        # Inside the surface and never beyond it (most springs, most of a run): no damage,
        # so the general expressions below reduce to these, to the last bit; the slider
        # still follows its slip, which counts once the spring is damaged.
        fn = kn * elastic
        _, plastic_after, _ = friction_shear(ds, ks, fn, tan_friction, plastic_s)
        return fn, ks * ds, opening_after, plastic_n, plastic_after, \
            slip_total + abs(plastic_after - plastic_s), failed, 0.0, 0.0, 0.0, \
            d_compression, 0.0
    kappa_before = opening / peak_opening
    left_before = coupled_strength_left(kappa_before, kappa_failure)
    left = left_before    # κ = κ_before: no new damage
    if kappa > kappa_before:
        left = coupled_strength_left(kappa, kappa_failure)
    damage = coupled_damage(kappa, left)
    lost_before = 1.0 - left_before
    lost = 1.0 - left
    fn = (1.0 - damage) * kn * elastic if elastic > 0.0 else kn * elastic
    slider, plastic_after, _ = friction_shear(ds, ks, fn, tan_friction, plastic_s)
    slip = abs(plastic_after - plastic_s)
    fs = (1.0 - damage) * ks * ds + lost * slider
    # What the damage released, exact along a fixed direction (coupled_dissipated), split
    # between the modes by their shares of the elastic energy
    d_tension = 0.0
    d_cohesion = 0.0
    normal_energy = 0.5 * kn * elastic * elastic if elastic > 0.0 else 0.0
    shear_energy = 0.5 * ks * ds * ds
    if kappa > kappa_before and normal_energy + shear_energy > 0.0:
        energy = normal_energy + shear_energy
        released = 2.0 * energy / (kappa * kappa) * (
            coupled_dissipated(kappa, kappa_failure, left)
            - coupled_dissipated(kappa_before, kappa_failure, left_before))
        d_tension = released * normal_energy / energy
        d_cohesion = (released * shear_energy / energy
                      - 0.5 * (lost - lost_before) * slider * slider / ks)
        if d_cohesion < 0.0:
            d_cohesion = 0.0   # the slider took more than the spring released: not booked
    d_friction = lost * abs(slider) * slip if slip > 0.0 else 0.0
    if kappa > 1.0:
        failed |= FAILED_TENSION
    if damage >= 1.0:
        failed |= FAILED_SHEAR
    return fn, fs, kappa * peak_opening, plastic_n, plastic_after, slip_total + slip, failed, \
        d_tension, d_cohesion, d_friction, d_compression, 0.0


@njit(cache=True, inline="always")
def stored_energy(kind, dn, ds, fn, fs, kn, ks, tensile_force, crack_width_max, opening,
                  plastic_n, plastic_s):
    """Elastic energy a spring holds (N·mm): ½Fn·δn_e + ½Fs·δs_e for the laws with one
    shear offset; the coupled law's shear is two springs in parallel, the undamaged share
    (1 − D)·ks·δs and the slider's (1 − s)·ks·(δs − slip)."""
    normal = 0.5 * fn * (dn - plastic_n)
    if kind != LAW_COUPLED:
        return normal + 0.5 * fs * (ds - plastic_s)
    peak_opening = tensile_force / kn
    kappa, kappa_failure = opening / peak_opening, crack_width_max / peak_opening
    left = coupled_strength_left(kappa, kappa_failure)
    damage = coupled_damage(kappa, left)
    lost = 1.0 - left
    slider = ds - plastic_s
    return normal + 0.5 * ks * ((1.0 - damage) * ds * ds + lost * slider * slider)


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
    if capacity == 0.0:
        # no compression (a spring in tension): the slider follows the deformation; the
        # expression below without its division, which gives ±0 here (ks > 0)
        return sign * capacity, delta_s - sign * capacity, 0.0
    plastic_after = delta_s - sign * capacity / ks
    return sign * capacity, plastic_after, capacity * abs(plastic_after - plastic_s)


@njit(cache=True, inline="always")
def keeps_history(kind):
    """Whether a spring of this law can change its history or dissipate (elastic springs
    and bonded plate contacts never do: spring_law returns their history as it got it,
    and no dissipation), so that a kernel need not store either for them."""
    return kind != LAW_ELASTIC and kind != LAW_CONTACT_BONDED


@njit(cache=True, inline="always")
def spring_law(dn, ds, springs, e, history, coupled=True):
    """Forces of one integration point of edge e at deformation (δn, δs) from its history.

    The one dispatch over the laws that both solution methods call; each law reads its
    own columns of `springs` (kernel_state.Springs). history: the point's (opening,
    plastic_n, plastic_s, slip_total, failed). Pure: returns (Fn, Fs, opening, plastic_n,
    plastic_s, slip_total, failed, and the dissipation increments of MECHANISMS: tension,
    shear_cohesion, shear_friction, compression, plate_friction), the history after this
    deformation and what reaching it dissipated.

    coupled=False leaves the coupled law out (a LAW_COUPLED spring would be treated as a
    LAW_SOFTENING one): for kernels specialised on a network without coupled springs,
    where it is a compile-time constant and numba drops the coupled law's code.
    """
    opening, plastic_n, plastic_s, slip_total, failed = history
    kind = springs.law[e]
    kn = springs.kn[e]
    ks = springs.ks[e]
    if kind == LAW_ELASTIC:
        return kn * dn, ks * ds, opening, plastic_n, plastic_s, slip_total, failed, \
            0.0, 0.0, 0.0, 0.0, 0.0
    if kind == LAW_CONTACT_BONDED:
        return contact_normal(dn, kn), ks * ds, opening, plastic_n, plastic_s, slip_total, \
            failed, 0.0, 0.0, 0.0, 0.0, 0.0
    if coupled and kind == LAW_COUPLED:
        c = springs.coupled   # indexed in place: a row view would count references
        return coupled_law(dn, ds, kn, ks, springs.yield_deformation[e],
                           springs.tan_friction[e], springs.compressive_softening[e],
                           (c[e, 0], c[e, 1], c[e, 2], c[e, 3], c[e, 4], c[e, 5], c[e, 6],
                            c[e, 7], c[e, 8]),
                           opening, plastic_n, plastic_s, slip_total, failed)
    if kind == LAW_CONTACT_FRICTION:
        fn = contact_normal(dn, kn)
        fs, plastic_s, d_plate = friction_shear(ds, ks, fn, springs.tan_friction[e],
                                                plastic_s)
        return fn, fs, opening, plastic_n, plastic_s, slip_total, failed, 0.0, 0.0, 0.0, \
            0.0, d_plate
    return softening_law(dn, ds, kn, ks, springs.tensile_force[e],
                         springs.yield_deformation[e], springs.crack_width_max[e],
                         springs.cohesion[e], springs.tan_friction[e],
                         springs.tan_residual[e], springs.slip_max, history)


@njit(cache=True, inline="always")
def softening_law(dn, ds, kn, ks, tensile_force, yield_deformation, crack_width_max,
                  cohesion, tan_friction, tan_residual, slip_max, history):
    """Forces of a LAW_SOFTENING spring (the paper's law); returns spring_law's tuple."""
    opening, plastic_n, plastic_s, slip_total, failed = history
    intact_before = cohesion_left(slip_total, slip_max)
    fn, opening, plastic_n, failed, d_tension, d_compression = softening_normal(
        dn, kn, tensile_force, yield_deformation, crack_width_max, opening, plastic_n, failed,
        intact_before)
    ratio = 1.0
    if opening * kn > tensile_force:
        ratio = tension_envelope(opening, kn, tensile_force, crack_width_max) / tensile_force
    slip_before = slip_total
    fs, plastic_s, slip_total, failed, d_cohesion, d_friction = mohr_coulomb_shear(
        ds, ks, fn, cohesion, tan_friction, tan_residual, ratio, slip_max, plastic_s,
        slip_total, failed)
    if fn > 0.0 and (slip_total != slip_before or failed & FAILED_SHEAR):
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
