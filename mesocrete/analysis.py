"""Derived quantities of a curve: peak, initial modulus, Poisson's ratio, energy balance,
and the lab tests' own results (volumetric reversal, work of fracture, the springs'
dissipation and the damping's share of it, whether a peak was found). Pure functions of
the curve arrays (SimulationResult.curve)."""

from __future__ import annotations

import math

import numpy as np

#: The initial modulus and Poisson's ratio are fitted on the curve up to this fraction of
#: the peak stress (the linear stage, before cracking bends the curve).
LINEAR_STAGE_FRACTION = 0.3
#: A curve has a peak once its stress has fallen below this fraction of its largest value
#: after it: the stop rule's confirmation of a peak (mechanics/stop_rule.py's
#: PEAK_CONFIRM_FRACTION, where a 'peak' run stops; a test holds the two equal). This
#: module imports nothing of the mechanics (the lab tests' registry reads it).
PEAK_FOUND_FRACTION = 0.9


def peak(curve: dict[str, np.ndarray]) -> tuple[float, float, int]:
    """(peak stress MPa, strain at peak, row index)."""
    stress = curve["stress_mpa"]
    if len(stress) == 0:
        return 0.0, 0.0, -1
    index = int(np.argmax(stress))
    return float(stress[index]), float(curve["strain"][index]), index


def _linear_rows(curve: dict[str, np.ndarray]) -> np.ndarray:
    stress = curve["stress_mpa"]
    peak_stress, _, index = peak(curve)
    rows = np.flatnonzero((stress <= LINEAR_STAGE_FRACTION * peak_stress)
                          & (np.arange(len(stress)) <= index))
    if len(rows) < 2:
        rows = np.arange(min(2, len(stress)))
    return rows


def _slope_through_origin(x: np.ndarray, y: np.ndarray) -> float:
    # math.fsum, not np.dot: BLAS's dot groups its sums by the arrays' memory alignment,
    # which changed the modulus's last bit between two runs of the same curve
    denominator = math.fsum(x * x)
    return math.fsum(x * y) / denominator if denominator > 0 else 0.0


def initial_modulus(curve: dict[str, np.ndarray]) -> float:
    """Least-squares slope through the origin of the linear stage (MPa)."""
    rows = _linear_rows(curve)
    return _slope_through_origin(curve["strain"][rows], curve["stress_mpa"][rows])


def poisson_ratio(curve: dict[str, np.ndarray]) -> float | None:
    """Lateral expansion / axial compression over the linear stage (-); None for a
    curve without lateral strain."""
    if "lateral_strain" not in curve:
        return None
    rows = _linear_rows(curve)
    return _slope_through_origin(curve["strain"][rows], curve["lateral_strain"][rows])


def energy_balance_error(curve: dict[str, np.ndarray]) -> float:
    """|W_ext − (elastic + dissipated + kinetic + damping)| / W_ext at the end of the run."""
    if len(curve["external_work"]) == 0:
        return 0.0
    external = float(curve["external_work"][-1])
    accounted = sum(float(curve[name][-1]) for name in
                    ("elastic_energy", "dissipated_energy", "kinetic_energy", "damping_energy"))
    return abs(external - accounted) / external if external > 0 else 0.0


#: The mechanisms of the `dissipation` summary, from the curve's energy columns.
DISSIPATION_COLUMNS = {
    "tension": "dissipated_tension",
    "shear_cohesion": "dissipated_shear_cohesion",
    "shear_friction": "dissipated_shear_friction",
    "compression": "dissipated_compression",
    "plate_friction": "dissipated_plate_friction",
    "damping": "damping_energy",
}


def dissipation_split(curve: dict[str, np.ndarray], row: int = -1) -> dict[str, float]:
    """The energy dissipated up to curve row `row`, by mechanism (N·mm): tensile
    fracture, shear against the cohesion and against friction (and their sum, shear),
    compressive plasticity, friction at the plates, numerical damping; total; and `unattributed`, the springs'
    dissipated energy that no mechanism booked (the O(Δ²) difference of the trapezoidal
    work and the return mapping, small where the increments are)."""
    if len(curve["strain"]) == 0:
        return {}
    split = {f"{name}_n_mm": float(curve[column][row])
             for name, column in DISSIPATION_COLUMNS.items()}
    split["shear_n_mm"] = split["shear_cohesion_n_mm"] + split["shear_friction_n_mm"]
    springs = (split["tension_n_mm"] + split["shear_n_mm"] + split["compression_n_mm"]
               + split["plate_friction_n_mm"])
    split["unattributed_n_mm"] = float(curve["dissipated_energy"][row]) - springs
    split["total_n_mm"] = springs + split["damping_n_mm"] + split["unattributed_n_mm"]
    return split


def affine_poisson_estimate(shear_to_normal: float) -> float:
    """DESIGN §4: macroscopic ν of a random lattice with ks/kn = α under affine
    deformation, (1 − α)/(3 + α)."""
    return (1.0 - shear_to_normal) / (3.0 + shear_to_normal)


def volumetric_reversal(curve: dict[str, np.ndarray],
                        column: str = "volumetric_strain") -> tuple[float, float] | None:
    """(stress / peak stress, strain) where the volumetric strain `column` stops compacting
    (its minimum, before or at the peak it has its turning point in real concrete at
    0.75–0.95 f_c); None without that column or a peak.

    'volumetric_strain' is the 2D area strain ε_lat − ε_ax, 'volumetric_strain_cylinder'
    the cylinder's ε_ax + 2ε_lat (both compaction negative, mechanics/result.py). Over rows
    of growing strain the cylinder's minimum never comes later than the area strain's:
    the minimum of f − t·ε (f = ε_lat) moves to larger ε as t grows, and the cylinder's is
    t = ½, the area strain's t = 1."""
    if column not in curve or len(curve["stress_mpa"]) == 0:
        return None
    peak_stress, _, _ = peak(curve)
    if peak_stress <= 0:
        return None
    index = int(np.argmin(curve[column]))
    return float(curve["stress_mpa"][index] / peak_stress), float(curve["strain"][index])


def peak_found(curve: dict[str, np.ndarray], fraction: float = PEAK_FOUND_FRACTION) -> bool:
    """Whether the stress falls, after its largest value, below `fraction` of it: a curve
    that plateaus or still rises at the end of the run has no peak, only a largest stress
    that depends on how far it was run (loading.max_strain)."""
    stress = curve["stress_mpa"]
    if len(stress) == 0:
        return False
    peak_stress, _, index = peak(curve)
    return bool(peak_stress > 0 and np.any(stress[index + 1:] < fraction * peak_stress))


def specimen_dissipation(curve: dict[str, np.ndarray], row: int = -1) -> float:
    """The energy the springs of the specimen dissipated up to curve row `row` (N·mm):
    the springs' dissipated energy (every mechanism, and the part none booked) less the
    sliding at the plates; 0 for an empty curve. Without the numerical damping."""
    if len(curve["strain"]) == 0:
        return 0.0
    return float(curve["dissipated_energy"][row] - curve["dissipated_plate_friction"][row])


def damping_share(curve: dict[str, np.ndarray], row: int = -1) -> float | None:
    """What the numerical damping took of the energy the run removed, up to curve row
    `row`: damping / (the springs' dissipated energy + damping) (-), in [0, 1]; None
    where nothing was removed."""
    if len(curve["strain"]) == 0:
        return None
    damping, dissipated = float(curve["damping_energy"][row]), float(curve["dissipated_energy"][row])
    total = dissipated + damping
    return damping / total if total > 0 else None


def work_of_fracture(curve: dict[str, np.ndarray]) -> float:
    """Area under the force–displacement curve to the end of the run (N·mm): the work of
    fracture W_F of RILEM TC-50's method (the loading head's work along the converged
    curve, without self-weight: the model has none)."""
    force, displacement = curve["force_n"], curve["displacement_mm"]
    if len(force) == 0:
        return 0.0
    f = np.concatenate([[0.0], force])
    d = np.concatenate([[0.0], displacement])
    return float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(d)))
