"""The coupled law's shortcuts (laws.coupled_loading's screening, the per-edge constants of
kernel_state.Springs.coupled, s(κ) once per κ, the slider without a division) give the
law as its expressions read, to the last bit: `_as_written` below is the coupled law
before them (mesocrete 0.8.0, with 0.12.0's ellipse ratio ρ in its one-division form and
κ not tracked below the surface), and both are driven along the same random paths of one
spring, compared bit for bit at every step; then a coupled specimen on one thread and on
two."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from numba import njit

from mesocrete.mechanics.kernel_state import Springs
from mesocrete.mechanics.laws import (
    FAILED_SHEAR,
    FAILED_TENSION,
    LAW_COUPLED,
    coupled_compression,
    spring_law,
)

from .conftest import small_spec
from .test_solver_properties import _run_with_threads


@njit(cache=True)
def _ellipse_ratio(fn, fs, tensile_force, shear_force, compressive_force):
    half = 0.5 * (tensile_force + compressive_force)
    centre = 0.5 * (tensile_force - compressive_force)
    axis_s = shear_force * half / math.sqrt(tensile_force * compressive_force)
    quadratic = (fn * (1.0 / half)) ** 2 + (fs * (1.0 / axis_s)) ** 2
    if quadratic == 0.0:
        return 0.0
    linear = fn * (centre / (half * half))
    constant = (centre / half) ** 2 - 1.0
    return quadratic / (linear + math.sqrt(linear * linear - quadratic * constant))


@njit(cache=True)
def _strength_left(kappa, kappa_failure):
    if kappa <= 1.0:
        return 1.0
    if kappa_failure <= 1.0 or kappa >= kappa_failure:
        return 0.0
    return (kappa_failure - kappa) / (kappa_failure - 1.0)


@njit(cache=True)
def _dissipated(kappa, kappa_failure):
    if kappa <= 1.0:
        return 0.0
    if kappa_failure <= 1.0:
        return 0.5
    if kappa >= kappa_failure:
        return 0.5 * kappa_failure
    excess = kappa - 1.0
    work = 0.5 + excess - 0.5 * excess * excess / (kappa_failure - 1.0)
    return work - 0.5 * _strength_left(kappa, kappa_failure) * kappa


@njit(cache=True)
def _damage(kappa, kappa_failure):
    if kappa <= 1.0:
        return 0.0
    return 1.0 - _strength_left(kappa, kappa_failure) / kappa


@njit(cache=True)
def _friction(delta_s, ks, normal_force, friction, plastic_s):
    compression = -normal_force if normal_force < 0.0 else 0.0
    capacity = friction * compression
    force = ks * (delta_s - plastic_s)
    if abs(force) <= capacity:
        return force, plastic_s
    sign = 1.0 if force > 0.0 else -1.0
    return sign * capacity, delta_s - sign * capacity / ks


@njit(cache=True)
def _as_written(dn, ds, kn, ks, tensile_force, yield_deformation, shear_strength,
                tan_friction, crack_width_max, softening, opening, plastic_n, plastic_s,
                slip_total, failed):
    elastic, plastic_n, d_compression = coupled_compression(dn, kn, yield_deformation,
                                                            softening, plastic_n)
    peak_opening = tensile_force / kn
    kappa_before = opening / peak_opening
    ratio = _ellipse_ratio(kn * elastic, ks * ds, tensile_force, shear_strength,
                           kn * yield_deformation)
    kappa = max(kappa_before, ratio)
    if kappa <= 1.0:    # below the surface κ is not tracked (0.12.0): the history stays
        fn = kn * elastic
        _, plastic_after = _friction(ds, ks, fn, tan_friction, plastic_s)
        return fn, ks * ds, opening, plastic_n, plastic_after, \
            slip_total + abs(plastic_after - plastic_s), failed, 0.0, 0.0, 0.0, \
            d_compression, 0.0
    kappa_failure = crack_width_max / peak_opening
    damage = _damage(kappa, kappa_failure)
    lost_before = 1.0 - _strength_left(kappa_before, kappa_failure)
    lost = 1.0 - _strength_left(kappa, kappa_failure)
    fn = (1.0 - damage) * kn * elastic if elastic > 0.0 else kn * elastic
    slider, plastic_after = _friction(ds, ks, fn, tan_friction, plastic_s)
    slip = abs(plastic_after - plastic_s)
    fs = (1.0 - damage) * ks * ds + lost * slider
    d_tension = 0.0
    d_cohesion = 0.0
    normal_energy = 0.5 * kn * elastic * elastic if elastic > 0.0 else 0.0
    shear_energy = 0.5 * ks * ds * ds
    if kappa > kappa_before and normal_energy + shear_energy > 0.0:
        energy = normal_energy + shear_energy
        released = 2.0 * energy / (kappa * kappa) * (
            _dissipated(kappa, kappa_failure) - _dissipated(kappa_before, kappa_failure))
        d_tension = released * normal_energy / energy
        d_cohesion = (released * shear_energy / energy
                      - 0.5 * (lost - lost_before) * slider * slider / ks)
        if d_cohesion < 0.0:
            d_cohesion = 0.0
    d_friction = lost * abs(slider) * slip if slip > 0.0 else 0.0
    if kappa > 1.0:
        failed |= FAILED_TENSION
    if damage >= 1.0:
        failed |= FAILED_SHEAR
    return fn, fs, kappa * peak_opening, plastic_n, plastic_after, slip_total + slip, failed, \
        d_tension, d_cohesion, d_friction, d_compression, 0.0


@njit(cache=True)
def _walk_both(path, springs, constants):
    """Drive the law (spring_law) and _as_written along path ((n, 2) δn, δs), each from
    its own history; the index of the first step whose 12 outputs differ in a bit, or −1."""
    kn, ks, tensile_force, yield_deformation, shear_strength, tan_friction, \
        crack_width_max, softening = constants
    mine = (0.0, 0.0, 0.0, 0.0, np.int8(0))
    theirs = (0.0, 0.0, 0.0, 0.0, np.int8(0))
    for k in range(len(path)):
        dn, ds = path[k, 0], path[k, 1]
        got = spring_law(dn, ds, springs, 0, mine)
        want = _as_written(dn, ds, kn, ks, tensile_force, yield_deformation, shear_strength,
                           tan_friction, crack_width_max, softening, theirs[0], theirs[1],
                           theirs[2], theirs[3], theirs[4])
        same = got[6] == want[6]
        for a, b in ((got[0], want[0]), (got[1], want[1]), (got[2], want[2]),
                     (got[3], want[3]), (got[4], want[4]), (got[5], want[5]),
                     (got[7], want[7]), (got[8], want[8]), (got[9], want[9]),
                     (got[10], want[10]), (got[11], want[11])):
            # the same bits: equal and of the same sign (±0), or both NaN
            same = same and ((a == b and math.copysign(1.0, a) == math.copysign(1.0, b))
                             or (math.isnan(a) and math.isnan(b)))
        if not same:
            return k
        mine = (got[2], got[3], got[4], got[5], got[6])
        theirs = (want[2], want[3], want[4], want[5], want[6])
    return -1


def _random_path(generator, peak, reach, n_legs=40, steps=60):
    """Legs between random points within reach × (−30 to 8) peak openings in δn and
    reach × ±12 in δs, walked in equal steps: reach 0.02 stays inside the surface, 0.1
    reaches it now and then, 1 cracks, crushes and shears through."""
    corners = np.column_stack([generator.uniform(-30.0, 8.0, n_legs),
                               generator.uniform(-12.0, 12.0, n_legs)]) * (reach * peak)
    corners[0] = 0.0
    legs = [np.linspace(a, b, steps) for a, b in itertools.pairwise(corners)]
    return np.ascontiguousarray(np.concatenate(legs))


# (kn, ks, F_t, δ_cmax, F_s, tan φ, w_max, softening r): the presets' mortar-like spring, a
# brittle one (w_max near F_t/kn), a low compressive apex with the softening cap
SPRINGS = [(1.0e4, 7.0e3, 3.0, 0.004, 6.0, 0.6, 0.03, 0.0),
           (2.5e4, 2.0e4, 2.0, 0.001, 4.0, 0.6, 0.0001, 0.0),
           (1.0e4, 8.0e3, 3.0, 0.0009, 6.0, 0.3, 0.01, 3.0)]


@pytest.mark.parametrize("constants", SPRINGS, ids=["mortar", "brittle", "low-apex-capped"])
def test_the_coupled_law_is_the_law_as_written_to_the_last_bit(constants):
    kn, ks, tensile_force, yield_deformation, shear_strength, tan_friction, \
        crack_width_max, softening = constants
    one = lambda value: np.array([value], dtype=float)
    springs = Springs(law=np.array([LAW_COUPLED], np.int8), kn=one(kn), ks=one(ks),
                      tensile_force=one(tensile_force),
                      yield_deformation=one(yield_deformation),
                      crack_width_max=one(crack_width_max), tan_friction=one(tan_friction),
                      cohesion=one(0.0), tan_residual=one(0.0), slip_max=1.0,
                      shear_strength=one(shear_strength),
                      compressive_softening=one(softening))
    generator = np.random.default_rng(11)
    for reach in (0.02, 0.1, 0.3, 1.0):
        for _ in range(8):
            path = _random_path(generator, tensile_force / kn, reach)
            assert _walk_both(path, springs, constants) == -1, reach


@pytest.mark.slow   # three runs, each in a new process
def test_coupled_results_are_bitwise_identical_on_one_and_two_threads():
    spec = small_spec(aggregates=True, materials={"model": "coupled"},
                      loading={"deliver": "peak", "n_frames": 4},
                      plates={"restraint": "friction"})
    one, two = _run_with_threads(spec, 1), _run_with_threads(spec, 2)
    by_size = _run_with_threads(spec, 2, parallel_min_edges=10**9)
    assert (one["threads"], two["threads"]) == (1, 2)
    assert one["peak"] > 0
    assert one["digest"] == two["digest"] == by_size["digest"]
