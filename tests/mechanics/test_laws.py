"""Each constitutive rule of laws.py on a single spring (paper §3.1, Fig. 10)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mesocrete.mechanics.kernel_state import Springs
from mesocrete.mechanics.laws import (
    COMPRESSION,
    COMPRESSIVE_RESIDUAL,
    FAILED_SHEAR,
    FAILED_TENSION,
    LAW_COUPLED,
    LAW_SOFTENING,
    MECHANISMS,
    SHEAR_COHESION,
    SHEAR_FRICTION,
    TENSION,
    contact_normal,
    coupled_constants,
    coupled_loading,
    ellipse_ratio,
    friction_shear,
    inside_surface,
    mohr_coulomb_shear,
    softening_normal,
    spring_law,
    stored_energy,
    tension_dissipated,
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
        f, self.opening, self.plastic, self.failed, _, _ = softening_normal(
            delta, KN, FT, YIELD, W_MAX, self.opening, self.plastic, self.failed, 1.0)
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


def shear(delta, normal_force, plastic=0.0, failed=0, ratio=1.0, slip_total=None):
    """(Fs, plastic_s, failed) of one shear update; the slip so far defaults to |plastic|."""
    slip_total = abs(plastic) if slip_total is None else slip_total
    force, plastic, _, failed, _, _ = mohr_coulomb_shear(
        delta, KS, normal_force, COHESION, TAN_PHI, TAN_RES, ratio, SLIP_MAX, plastic,
        slip_total, failed)
    return force, plastic, failed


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
    force, *_ = softening_normal(1e-4, KN, FT, YIELD, W_MAX, 0.0, 0.0, FAILED_SHEAR, 1.0)
    assert force == 0.0


def test_tensile_damage_removes_cohesion():
    force, _, _ = shear(1.0, 0.0, ratio=0.25)
    assert force == pytest.approx(0.25 * COHESION)


def test_plate_contact_is_compression_only_with_coulomb_friction():
    assert contact_normal(1e-3, KN) == 0.0
    assert contact_normal(-1e-3, KN) == pytest.approx(-10.0)
    force, plastic, dissipated = friction_shear(1.0, KS, -10.0, 0.1, 0.0)
    assert force == pytest.approx(1.0)
    assert plastic == pytest.approx(1.0 - 1.0 / KS)
    assert dissipated == pytest.approx(1.0 * plastic)  # μ|Fn| times the slip
    force, _, _ = friction_shear(1e-5, KS, -10.0, 0.1, 0.0)
    assert force == pytest.approx(KS * 1e-5)  # sticking


# --- a whole mortar spring (normal + shear) through laws.spring_law ------------------------


class MortarSpring:
    """One integration point driven along a (δn, δs) path, as the kernels drive it: its
    history, its dissipation by mechanism and its trapezoidal work."""

    def __init__(self, kind=LAW_SOFTENING, tan_friction=TAN_PHI, softening=0.0):
        self.kind, self.tan_friction = kind, tan_friction
        # each law reads its own columns: the coupled law's shear strength is COHESION
        one = lambda value: np.array([value], dtype=float)
        self.springs = Springs(
            law=np.array([kind], np.int8), kn=one(KN), ks=one(KS), tensile_force=one(FT),
            yield_deformation=one(YIELD), crack_width_max=one(W_MAX),
            tan_friction=one(tan_friction), cohesion=one(COHESION), tan_residual=one(TAN_RES),
            slip_max=SLIP_MAX, shear_strength=one(COHESION),
            compressive_softening=one(softening))
        self.history = (0.0, 0.0, 0.0, 0.0, 0)  # opening, plastic_n, plastic_s, slip, failed
        self.dissipation = np.zeros(len(MECHANISMS))
        self.work = 0.0
        self.dn = self.ds = self.fn = self.fs = 0.0

    def to(self, dn, ds):
        fn, fs, *history, = spring_law(dn, ds, self.springs, 0, self.history)
        self.history = tuple(history[:5])
        increments = np.array(history[5:])
        assert np.all(increments >= 0.0), increments
        self.dissipation += increments
        self.work += 0.5 * (self.fn + fn) * (dn - self.dn) + 0.5 * (self.fs + fs) * (ds - self.ds)
        self.dn, self.ds, self.fn, self.fs = dn, ds, fn, fs
        return fn, fs

    def walk(self, path):
        """Visit the points of `path` ((n, 2) δn, δs) in small straight steps."""
        for start, end in zip(path[:-1], path[1:]):
            for t in np.linspace(0.0, 1.0, 400)[1:]:
                self.to(*(start + t * (end - start)))

    @property
    def stored(self):
        opening, plastic_n, plastic_s, _, _ = self.history
        return stored_energy(self.kind, self.dn, self.ds, self.fn, self.fs, KN, KS, FT, W_MAX,
                             opening, plastic_n, plastic_s)

    @property
    def slip_total(self):
        return self.history[3]


def test_the_cohesion_wears_with_slip_back_and_forth():
    """Cyclic slip: the net slip returns to zero, the accumulated slip does not, and the
    cohesion follows the accumulated one (it does not grow back on reversal)."""
    spring = MortarSpring()
    sigma = -10.0                       # N, held by a fixed closing deformation
    dn = sigma / KN
    amplitude = 0.3 * SLIP_MAX
    spring.walk(np.array([[dn, 0.0], [dn, amplitude], [dn, -amplitude], [dn, 0.0]]))
    _, _, plastic_s, slip_total, failed = spring.history
    assert failed == 0
    assert slip_total > 3 * abs(plastic_s)      # back and forth: the net slip is small
    # reload in shear (one big step): the capacity is the worn cohesion plus friction
    fn, fs = spring.to(dn, 1.0)
    worn = COHESION * (1.0 - slip_total / SLIP_MAX)
    assert fs == pytest.approx(worn + TAN_PHI * (-fn), rel=1e-9)
    # the net-slip rule would have left much more of it
    assert worn < 0.7 * COHESION * (1.0 - abs(plastic_s) / SLIP_MAX)


def test_shear_damage_weakens_the_spring_in_tension():
    spring = MortarSpring()
    sigma = -10.0
    spring.walk(np.array([[sigma / KN, 0.0], [sigma / KN, 0.5 * SLIP_MAX]]))
    left = 1.0 - spring.slip_total / SLIP_MAX
    assert 0.5 < left < 0.8
    # the shear force taken off (back to the plastic slip), then pulled open
    ds = spring.history[2]
    spring.to(sigma / KN, ds)
    peak = max(spring.to(dn, ds)[0] for dn in np.linspace(0.0, 2 * PEAK, 2001))
    assert peak == pytest.approx(left * FT, rel=1e-3)


def test_a_spring_whose_cohesion_is_exhausted_carries_no_tension():
    spring = MortarSpring()
    spring.walk(np.array([[-10.0 / KN, 0.0], [-10.0 / KN, 1.5 * SLIP_MAX]]))
    assert spring.history[4] & FAILED_SHEAR
    assert spring.to(0.5 * PEAK, spring.ds)[0] == 0.0


def test_each_mechanism_dissipates_what_its_rule_says():
    # full opening: ½·F_tmax·w_max, all of it tension
    spring = MortarSpring()
    spring.walk(np.array([[0.0, 0.0], [1.2 * W_MAX, 0.0]]))
    assert spring.dissipation[TENSION] == pytest.approx(0.5 * FT * W_MAX, rel=1e-12)
    assert spring.dissipation[TENSION] == tension_dissipated(W_MAX, KN, FT, W_MAX)
    # compressive yield to δp: F_y·|δp|
    spring = MortarSpring()
    spring.walk(np.array([[0.0, 0.0], [-3 * YIELD, 0.0], [-2 * YIELD, 0.0]]))
    assert spring.dissipation[COMPRESSION] == pytest.approx(KN * YIELD * 2 * YIELD, rel=1e-9)
    assert spring.dissipation[[TENSION, SHEAR_COHESION, SHEAR_FRICTION]].sum() == 0.0
    # sliding under a fixed compression: friction = tan φ·σ·slip, cohesion = ∫ c_eff dslip
    spring = MortarSpring()
    sigma = 10.0
    spring.walk(np.array([[-sigma / KN, 0.0], [-sigma / KN, 0.4 * SLIP_MAX]]))
    slip = spring.slip_total
    assert spring.dissipation[SHEAR_FRICTION] == pytest.approx(TAN_PHI * sigma * slip, rel=1e-9)
    exact = COHESION * (slip - 0.5 * slip**2 / SLIP_MAX)
    assert spring.dissipation[SHEAR_COHESION] == pytest.approx(exact, rel=1e-3)


@pytest.mark.parametrize("kind, softening", [(LAW_SOFTENING, 0.0), (LAW_COUPLED, 0.0),
                                             (LAW_COUPLED, 1.5)])
@pytest.mark.parametrize("seed", range(4))
def test_dissipation_never_decreases_and_closes_the_energy_balance(seed, kind, softening):
    """A random mixed path of opening, closing, crushing and slipping: every increment of
    every mechanism is ≥ 0 (asserted in MortarSpring.to), and the mechanisms together
    account for the spring's work less its stored energy."""
    rng = np.random.default_rng(seed)
    corners = np.column_stack([rng.uniform(-3 * YIELD, 1.5 * W_MAX, 12),
                               rng.uniform(-0.3 * SLIP_MAX, 0.3 * SLIP_MAX, 12)])
    spring = MortarSpring(kind, softening=softening)
    before = spring.dissipation.copy()
    for corner in corners:
        spring.walk(np.array([[spring.dn, spring.ds], corner]))
        assert np.all(spring.dissipation >= before)
        before = spring.dissipation.copy()
    dissipated = spring.work - spring.stored
    assert dissipated > 0
    assert spring.dissipation.sum() == pytest.approx(dissipated, rel=2e-3)


# --- the coupled law (materials.model = "coupled"): COHESION is its shear strength F_s ----

Q = COHESION / FT        # the shear strength ratio of these constants


def test_coupled_law_in_pure_tension_is_the_papers_law():
    path = np.concatenate([np.linspace(0, 0.7 * W_MAX, 300), np.linspace(0.7 * W_MAX, 0, 50),
                           np.linspace(0, 1.2 * W_MAX, 400)])
    paper, coupled = MortarSpring(LAW_SOFTENING), MortarSpring(LAW_COUPLED)
    for delta in path:
        assert coupled.to(delta, 0.0)[0] == pytest.approx(paper.to(delta, 0.0)[0], abs=1e-12)
    assert coupled.dissipation[TENSION] == pytest.approx(0.5 * FT * W_MAX, rel=2e-3)


@pytest.mark.parametrize("compression", [0.0, 10.0, 25.0])
def test_coupled_strength_follows_the_ellipse_then_friction_remains(compression):
    """Sheared under a fixed compression: the peak lies on the ellipse through F_t,
    (0, ±F_s) and −F_c (or on the friction line, where that is higher: near the cap);
    softened to the end, only the slider's friction is left."""
    spring = MortarSpring(LAW_COUPLED)
    dn = -compression / KN
    shear_path = np.linspace(0.0, 40 * W_MAX, 8000)
    forces = np.array([spring.to(dn, ds)[1] for ds in shear_path])
    f_c = KN * YIELD
    half, centre = 0.5 * (FT + f_c), 0.5 * (FT - f_c)
    axis_s = COHESION * half / math.sqrt(FT * f_c)
    on_ellipse = axis_s * math.sqrt(1.0 - ((-compression - centre) / half) ** 2)
    friction = TAN_PHI * compression
    # the peak: on the ellipse, or the friction where that is larger (never above both)
    assert forces.max() == pytest.approx(max(on_ellipse, friction), rel=2e-3)
    assert forces[-1] == pytest.approx(friction, rel=1e-9, abs=1e-12)
    assert spring.history[4] & FAILED_SHEAR


def test_coupled_mode_ii_energy_is_tied_to_mode_i_by_q_squared_kn_over_ks():
    tension, shear = MortarSpring(LAW_COUPLED), MortarSpring(LAW_COUPLED, tan_friction=0.0)
    tension.walk(np.array([[0.0, 0.0], [1.2 * W_MAX, 0.0]]))
    reach = 1.2 * W_MAX * (COHESION / FT) * KN / KS
    shear.walk(np.array([[0.0, 0.0], [0.0, reach]]))
    mode_i = tension.dissipation.sum()
    mode_ii = shear.dissipation.sum()
    assert mode_ii / mode_i == pytest.approx(Q**2 * KN / KS, rel=5e-3)


SOFTENING = 3.0   # the cap falls to COMPRESSIVE_RESIDUAL·F_c over 3·δ_cmax of crushing


def test_coupled_cap_softens_linearly_to_its_residual_then_stays():
    """Crushed monotonically: F_c up to δ_cmax, then the yield force falls linearly with
    the plastic compression c to R·F_c at c = r·δ_cmax, then a plateau. Unloading is
    elastic; reloading yields where the cap was left."""
    spring = MortarSpring(LAW_COUPLED, softening=SOFTENING)
    f_c = KN * YIELD
    for dn in np.linspace(0.0, -8 * YIELD, 4001)[1:]:
        fn, _ = spring.to(dn, 0.0)
        crushed = -spring.history[1]
        expected = f_c * max(1.0 - (1.0 - COMPRESSIVE_RESIDUAL) * crushed / (SOFTENING * YIELD),
                             COMPRESSIVE_RESIDUAL)
        if crushed > 0:
            assert -fn == pytest.approx(expected, rel=1e-9)
    assert -spring.fn == pytest.approx(COMPRESSIVE_RESIDUAL * f_c, rel=1e-9)
    # plastic work: the trapezoid under the falling line, then the plateau
    crushed = -spring.history[1]
    end = SOFTENING * YIELD
    exact = 0.5 * (1 + COMPRESSIVE_RESIDUAL) * f_c * end \
        + COMPRESSIVE_RESIDUAL * f_c * (crushed - end)
    assert spring.dissipation[COMPRESSION] == pytest.approx(exact, rel=1e-9)
    # unload elastically, reload: yield at the residual force, not at F_c
    plastic = spring.history[1]
    assert spring.to(plastic - 0.1 * YIELD, 0.0)[0] == pytest.approx(-0.1 * f_c, rel=1e-9)
    assert spring.to(plastic - YIELD, 0.0)[0] == pytest.approx(-COMPRESSIVE_RESIDUAL * f_c,
                                                              rel=1e-9)


def test_coupled_cap_in_one_big_step_lands_where_small_steps_do():
    """The return mapping solves the falling branch exactly: one step to a deformation
    gives the force and plastic work of a thousand small steps to it."""
    for target in (-2.0 * YIELD, -3.5 * YIELD, -6.0 * YIELD):
        fine, coarse = (MortarSpring(LAW_COUPLED, softening=SOFTENING) for _ in range(2))
        for dn in np.linspace(0.0, target, 1001)[1:]:
            fine.to(dn, 0.0)
        coarse.to(target, 0.0)
        assert coarse.fn == pytest.approx(fine.fn, rel=1e-9)
        assert coarse.dissipation[COMPRESSION] == pytest.approx(
            fine.dissipation[COMPRESSION], rel=1e-9)


def test_coupled_cap_unset_is_perfectly_plastic():
    spring = MortarSpring(LAW_COUPLED)
    for dn in np.linspace(0.0, -8 * YIELD, 200)[1:]:
        spring.to(dn, 0.0)
    assert spring.fn == pytest.approx(-KN * YIELD, rel=1e-12)


# --- the coupled law's loading κ, screened (laws.coupled_loading) --------------------------


def _kappa_as_written(fn, fs, opening, constants):
    """κ = max(opening/peak_opening, ρ) by the expressions coupled_loading screens."""
    return max(opening / constants[0], ellipse_ratio(fn, fs, *constants[2:6]))


@pytest.mark.parametrize("apex", [13.0, 3.0, 300.0])   # F_c / F_t
def test_coupled_loading_is_max_of_kappa_before_and_the_ratio_to_the_last_bit(apex):
    """The screening answers without one of the two terms only where that term cannot
    win by rounding: on random forces in every direction, and with the history an ulp to
    a billionth away from the force's own ratio, where each screen must give way."""
    kn = 1.0e4
    constants = coupled_constants(kn, FT, apex * FT / kn, COHESION, W_MAX)
    generator = np.random.default_rng(7)
    angle = generator.uniform(0.0, 2.0 * np.pi, 4000)
    size = FT * generator.uniform(0.0, 2.0, 4000) ** 3
    fn, fs = size * np.cos(angle), size * np.sin(angle)
    fn[:5], fs[:5] = 0.0, [0.0, 1.0, -1.0, 1e-300, 0.0]   # zero force, pure shear
    checked = screened = 0
    for k in range(len(fn)):
        ratio = ellipse_ratio(fn[k], fs[k], *constants[2:6])
        exact = ratio * constants[0]
        for opening in (0.0, exact, np.nextafter(exact, 0.0), np.nextafter(exact, 1.0),
                        exact * (1 - 1e-13), exact * (1 + 1e-13), exact * (1 - 1e-9),
                        exact * (1 + 1e-9), exact * 0.5, exact * 2.0,
                        generator.uniform(0.0, 2.0) * constants[0]):
            got = coupled_loading(fn[k], fs[k], opening, constants)
            want = _kappa_as_written(fn[k], fs[k], opening, constants)
            assert np.float64(got).tobytes() == np.float64(want).tobytes(), \
                (fn[k], fs[k], opening)
            checked += 1
            screened += got != ratio
    assert screened > checked / 10   # the first screen is taken, not only the exact path


@pytest.mark.parametrize("apex", [13.0, 3.0, 300.0])   # F_c / F_t
def test_inside_surface_is_the_ratio_at_most_one(apex):
    """The root-free test of a force against the ellipse agrees with ρ ≤ 1 wherever ρ is
    not 1 to rounding: on random forces in every direction, half of them within 1e-6 of
    the surface."""
    constants = coupled_constants(KN, FT, apex * FT / KN, COHESION, W_MAX)
    generator = np.random.default_rng(11)
    angle = generator.uniform(0.0, 2.0 * np.pi, 20000)
    fn, fs = np.cos(angle), np.sin(angle)
    near = np.arange(len(fn)) < 10000
    for k in range(len(fn)):   # the first half scaled onto the surface, then moved off it
        on_surface = 1.0 / ellipse_ratio(fn[k], fs[k], *constants[2:6])
        scale = on_surface * (1.0 + generator.uniform(-1e-6, 1e-6)) if near[k] else \
            FT * generator.uniform(0.0, 3.0) ** 2
        fn[k], fs[k] = fn[k] * scale, fs[k] * scale
    inside = compared = 0
    for k in range(len(fn)):
        ratio = ellipse_ratio(fn[k], fs[k], *constants[2:6])
        if abs(ratio - 1.0) < 1e-12:
            continue
        assert inside_surface(fn[k], fs[k], constants) == (ratio <= 1.0), (fn[k], fs[k])
        inside += ratio <= 1.0
        compared += 1
    assert compared > 0.99 * len(fn) and 0.2 * compared < inside < 0.8 * compared


def test_a_coupled_spring_inside_its_surface_keeps_its_history():
    """Below the surface κ changes nothing (no damage until κ > 1), so the law leaves the
    stored opening as it was instead of recording the largest ρ < 1; past the surface it
    records κ·F_t/kn."""
    spring = MortarSpring(LAW_COUPLED)
    spring.to(0.5 * PEAK, 0.0)
    assert spring.history[0] == 0.0 and spring.fn == pytest.approx(0.5 * FT)
    spring.to(1.5 * PEAK, 0.0)
    assert spring.history[0] == pytest.approx(1.5 * PEAK, rel=1e-12)
    assert spring.history[4] & FAILED_TENSION


def test_the_coupled_constants_are_the_ellipse_and_the_softening():
    f_c = KN * YIELD
    constants = coupled_constants(KN, FT, YIELD, COHESION, W_MAX)
    peak_opening, kappa_failure, inverse_half, _, centre_over_half_squared, *_ = constants
    half, centre = 0.5 * (FT + f_c), 0.5 * (FT - f_c)
    assert (peak_opening, kappa_failure) == pytest.approx((FT / KN, W_MAX * KN / FT))
    assert (inverse_half, centre_over_half_squared) == pytest.approx(
        (1.0 / half, centre / half ** 2))
    # on the surface: F_t, −F_c and (0, F_s)
    for fn, fs in ((FT, 0.0), (-f_c, 0.0), (0.0, COHESION)):
        assert ellipse_ratio(fn, fs, *constants[2:6]) == pytest.approx(1.0, rel=1e-12)