"""Each constitutive rule of laws.py on a single spring (paper §3.1, Fig. 10)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mesocrete.mechanics.laws import (
    FAILED_SHEAR,
    FAILED_TENSION,
    contact_normal,
    friction_shear,
    mohr_coulomb_shear,
    softening_normal,
    tension_envelope,
    tension_fracture_energy,
)

KN = 1.0e4          # N/mm
FT = 3.0            # N  -> peak opening 3e-4 mm
W_MAX = 0.003       # mm
YIELD = 0.004       # mm (δ_cmax)
PEAK = FT / KN


class NormalSpring:
    """Drives softening_normal through a deformation history, like the kernel does."""

    def __init__(self):
        self.opening, self.plastic, self.failed = 0.0, 0.0, 0

    def force(self, delta):
        f, self.opening, self.plastic, self.failed = softening_normal(
            delta, KN, FT, YIELD, W_MAX, self.opening, self.plastic, self.failed)
        return f

    def work_along(self, path):
        """Trapezoidal work of the spring force along a deformation path (N·mm)."""
        forces = np.array([self.force(d) for d in path])
        return float(np.sum(0.5 * (forces[1:] + forces[:-1]) * np.diff(path))), forces


def test_tension_is_linear_to_the_tensile_strength():
    spring = NormalSpring()
    assert spring.force(0.5 * PEAK) == pytest.approx(0.5 * FT)
    assert spring.force(PEAK) == pytest.approx(FT)
    assert spring.failed == 0


def test_tension_softens_linearly_to_zero_at_w_max():
    spring = NormalSpring()
    for delta in np.linspace(0, PEAK, 10):
        spring.force(delta)
    middle = 0.5 * (PEAK + W_MAX)
    assert spring.force(middle) == pytest.approx(0.5 * FT)
    assert spring.failed & FAILED_TENSION
    slope = (spring.force(middle + 1e-4) - 0.5 * FT) / 1e-4
    assert slope == pytest.approx(-FT / (W_MAX - PEAK), rel=1e-6)  # paper eq. 1, k−n
    assert spring.force(W_MAX) == 0.0
    assert spring.force(2 * W_MAX) == 0.0  # no tension beyond w_max


def test_cracked_spring_unloads_and_reloads_along_the_secant():
    spring = NormalSpring()
    spring.force(PEAK)
    kappa = 0.6 * W_MAX
    on_envelope = spring.force(kappa)
    assert on_envelope == pytest.approx(tension_envelope(kappa, KN, FT, W_MAX))
    assert spring.force(0.5 * kappa) == pytest.approx(0.5 * on_envelope)  # secant
    assert spring.force(0.0) == 0.0                                          # closes without residual force
    assert spring.force(0.5 * kappa) == pytest.approx(0.5 * on_envelope)  # reload on the secant
    assert spring.force(kappa) == pytest.approx(on_envelope)               # back on the envelope


def test_closed_crack_carries_compression_with_full_stiffness():
    spring = NormalSpring()
    spring.force(PEAK)
    spring.force(0.9 * W_MAX)
    assert spring.force(-1e-4) == pytest.approx(-KN * 1e-4)


def test_compression_is_elastic_perfectly_plastic_and_unloads_elastically():
    spring = NormalSpring()
    assert spring.force(-0.5 * YIELD) == pytest.approx(-0.5 * KN * YIELD)
    assert spring.force(-YIELD) == pytest.approx(-KN * YIELD)
    assert spring.force(-2 * YIELD) == pytest.approx(-KN * YIELD)     # plastic plateau
    assert spring.plastic == pytest.approx(-YIELD)
    assert spring.force(-1.5 * YIELD) == pytest.approx(-0.5 * KN * YIELD)  # elastic unloading
    assert spring.force(-YIELD) == pytest.approx(0.0, abs=1e-12)        # force-free at the offset


def test_full_opening_dissipates_the_fracture_energy():
    spring = NormalSpring()
    path = np.linspace(0.0, 1.2 * W_MAX, 20001)
    work, forces = spring.work_along(path)
    assert forces[-1] == 0.0
    assert work == pytest.approx(tension_fracture_energy(FT, KN, W_MAX), rel=1e-3)
    assert work == pytest.approx(0.5 * FT * W_MAX, rel=1e-3)


def test_brittle_limit_when_w_max_is_below_the_elastic_opening():
    # w_max below the elastic opening: elastic to F_tmax, then the force drops at once.
    assert tension_envelope(0.9 * PEAK, KN, FT, 0.5 * PEAK) == pytest.approx(0.9 * FT)
    assert tension_envelope(1.01 * PEAK, KN, FT, 0.5 * PEAK) == 0.0


KS = 8.0e3
COHESION = 5.0
TAN_PHI = math.tan(math.radians(37.0))
TAN_RES = math.tan(math.radians(30.0))
SLIP_MAX = 0.01


def shear(delta, normal_force, plastic=0.0, failed=0, ratio=1.0):
    return mohr_coulomb_shear(delta, KS, normal_force, COHESION, TAN_PHI, TAN_RES, ratio,
                              SLIP_MAX, plastic, failed)


def test_shear_is_elastic_below_the_capacity():
    force, plastic, failed = shear(1e-4, -10.0)
    assert force == pytest.approx(KS * 1e-4)
    assert plastic == 0.0 and failed == 0


@pytest.mark.parametrize("compression", [0.0, 10.0, 40.0])
def test_shear_capacity_grows_with_normal_compression(compression):
    force, plastic, _ = shear(1.0, -compression)  # far beyond any capacity
    assert force == pytest.approx(COHESION + TAN_PHI * compression)
    assert plastic > 0


def test_shear_cohesion_softens_with_slip_then_only_residual_friction_remains():
    compression = 10.0
    # half the slip budget used: half the cohesion left
    capacity = 0.5 * COHESION + TAN_PHI * compression
    force, _, failed = shear(0.5 * SLIP_MAX + 1.01 * capacity / KS, -compression,
                             plastic=0.5 * SLIP_MAX)
    assert force == pytest.approx(0.5 * COHESION + TAN_PHI * compression)
    assert failed == 0
    force, plastic, failed = shear(1.0, -compression, plastic=SLIP_MAX)
    assert failed & FAILED_SHEAR
    force, _, failed = shear(plastic + 1.0, -compression, plastic=plastic, failed=failed)
    assert force == pytest.approx(TAN_RES * compression)


def test_shear_failed_spring_carries_no_tension():
    force, *_ = softening_normal(1e-4, KN, FT, YIELD, W_MAX, 0.0, 0.0, FAILED_SHEAR)
    assert force == 0.0


def test_tensile_damage_removes_cohesion():
    force, _, _ = shear(1.0, 0.0, ratio=0.25)
    assert force == pytest.approx(0.25 * COHESION)


def test_plate_contact_is_compression_only_with_coulomb_friction():
    assert contact_normal(1e-3, KN) == 0.0
    assert contact_normal(-1e-3, KN) == pytest.approx(-10.0)
    force, plastic = friction_shear(1.0, KS, -10.0, 0.1, 0.0)
    assert force == pytest.approx(1.0)
    assert plastic == pytest.approx(1.0 - 1.0 / KS)
    force, _ = friction_shear(1e-5, KS, -10.0, 0.1, 0.0)
    assert force == pytest.approx(KS * 1e-5)  # sticking
