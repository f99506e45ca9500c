"""What a simulation returns: the curve, frames, energies and a summary.

The solver fills these; the CLI writes them to files, the worker to the archive.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..geometry.mesh import Mesh
from ..spec import SpecimenSpec

#: Columns of SimulationResult.curve, one row per converged load increment (units).
CURVE_COLUMNS = {
    "strain": "-",                 # plate displacement / height, compression positive
    "stress_mpa": "MPa",           # plate reaction / (width · thickness), compression positive
    "lateral_strain": "-",         # mid-height widening / width, expansion positive
    "external_work": "N·mm",       # work of the top plate on the specimen
    "elastic_energy": "N·mm",      # energy stored in the springs
    "dissipated_energy": "N·mm",   # cracking and plasticity (spring work − stored energy)
    "kinetic_energy": "N·mm",
    "damping_energy": "N·mm",      # removed by the numerical (local) damping
    "n_cracked": "-",              # integration points past their tensile or shear strength
    "iterations": "-",             # relaxation steps spent in this increment
}


@dataclass
class Frame:
    """State at one recorded instant."""

    index: int
    strain: float
    stress_mpa: float
    crack_width: np.ndarray   # (n_facets,) float32: crack opening per facet, mm (max of its
                              #   integration points; 0 where closed or uncracked)
    displacement: np.ndarray  # (n_cells, 3) float32: u, v (mm), θ (rad) per cell
    is_peak: bool = False


def peak_frame(frames: list[Frame]) -> Frame | None:
    """The frame recorded at the peak of the curve (None if frames were not recorded)."""
    return next((frame for frame in frames if frame.is_peak), None)


@dataclass
class SimulationResult:
    spec: SpecimenSpec
    mesh: Mesh
    curve: dict[str, np.ndarray]
    frames: list[Frame]
    summary: dict = field(default_factory=dict)
