"""Derived quantities of a stress-strain curve: peak, initial modulus, Poisson's ratio,
energy balance. Pure functions of the curve arrays (SimulationResult.curve)."""

from __future__ import annotations

import numpy as np

#: The initial modulus and Poisson's ratio are fitted on the curve up to this fraction of
#: the peak stress (the linear stage, before cracking bends the curve).
LINEAR_STAGE_FRACTION = 0.3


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
    denominator = float(np.dot(x, x))
    return float(np.dot(x, y) / denominator) if denominator > 0 else 0.0


def initial_modulus(curve: dict[str, np.ndarray]) -> float:
    """Least-squares slope through the origin of the linear stage (MPa)."""
    rows = _linear_rows(curve)
    return _slope_through_origin(curve["strain"][rows], curve["stress_mpa"][rows])


def poisson_ratio(curve: dict[str, np.ndarray]) -> float:
    """Lateral expansion / axial compression over the linear stage (-)."""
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


def affine_poisson_estimate(shear_to_normal: float) -> float:
    """DESIGN §4: macroscopic ν of a random lattice with ks/kn = α under affine
    deformation, (1 − α)/(3 + α)."""
    return (1.0 - shear_to_normal) / (3.0 + shear_to_normal)
