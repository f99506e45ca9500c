"""Presets C1–C5: the specimens of paper Table 2 (width × height in mm).

All share f_t = 3.48 MPa, E = 21876 MPa, ν = 0.18 (the SpecimenSpec defaults).
"""

from __future__ import annotations

from .spec import Geometry, SpecimenSpec

#: name -> (width_mm, height_mm, what the paper uses it for)
PAPER_SPECIMENS: dict[str, tuple[float, float, str]] = {
    "C1": (100.0, 200.0, "paper §5.1, compared with the reference RBSM [21] and DEM [22]"),
    "C2": (50.0, 100.0, "paper §5.1, compared with the reference RBSM [21] and DEM [22]"),
    "C3": (25.0, 50.0, "paper §5.2, aspect ratio H/D = 2"),
    "C4": (25.0, 75.0, "paper §5.2, aspect ratio H/D = 3"),
    "C5": (25.0, 200.0, "paper §5.2, aspect ratio H/D = 8"),
}

#: Paper §5.1: compressive strength (MPa) and strain at peak of the proposed model, and
#: the peak strains of the reference RBSM [21] and DEM [22].
PAPER_RESULTS = {
    "C1": {"peak_stress_mpa": 28.89, "strain_at_peak": 0.001833,
           "rbsm_strain_at_peak": 0.00133, "dem_strain_at_peak": 0.00175},
    "C2": {"peak_stress_mpa": 28.37, "strain_at_peak": 0.002101},
}


def preset_names() -> list[str]:
    return list(PAPER_SPECIMENS)


def preset(name: str, **geometry_overrides) -> SpecimenSpec:
    """The SpecimenSpec of a paper specimen; geometry fields may be overridden."""
    key = name.upper()
    if key not in PAPER_SPECIMENS:
        raise KeyError(f"unknown preset {name!r}; choose one of {', '.join(PAPER_SPECIMENS)}")
    width, height, _ = PAPER_SPECIMENS[key]
    geometry = Geometry(**{"width_mm": width, "height_mm": height, **geometry_overrides})
    return SpecimenSpec(name=key, geometry=geometry)
