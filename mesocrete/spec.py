"""SpecimenSpec: the one definition of a specimen.

Every other part of mesocrete (geometry, solver, API, archive, viewer) converts from this
model once. Units: mm, N, MPa, s (DESIGN §2). Defaults follow the paper
(`reference/paper.md`) where it gives a value; every other constant is documented here,
fixed once, and never re-tuned per specimen.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from .labtests import REGISTRY

#: Largest specimen accepted (estimated cells). 200 000 cells is a real specimen; beyond it
#: one run would hold a worker for hours, so the API refuses it before queueing.
MAX_CELLS = 200_000
#: The smallest specimen side and cell size a spec may give (mm).
MIN_SIDE_MM = 1.0
MIN_CELL_SIZE_MM = 0.01

#: Paper Table 1: JSCE grading, diameter (mm) -> share of the aggregate area (%).
JSCE_GRADING: tuple[tuple[float, float], ...] = (
    (6.0, 12.0), (8.0, 14.0), (10.0, 13.0), (12.0, 11.0),
    (14.0, 13.0), (16.0, 11.0), (18.0, 11.0), (20.0, 15.0),
)

PositiveMm = Annotated[float, Field(gt=0)]


class _Model(BaseModel):
    # Unknown fields are errors (a typo must not silently fall back to a default);
    # NaN and infinities are refused at the edge.
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


class Geometry(_Model):
    # At least MIN_SIDE_MM: the lengths derived from a side (a bearing strip of D/12, a
    # cell count of area / size²) must not underflow to zero.
    width_mm: float = Field(100.0, ge=MIN_SIDE_MM, le=10_000, description="Specimen width D (mm).")
    height_mm: float = Field(200.0, ge=MIN_SIDE_MM, le=10_000, description="Specimen height H (mm).")
    thickness_mm: float = Field(
        1.0, gt=0, le=10_000,
        description="Out-of-plane thickness (mm); forces scale with it, stresses do not.")
    cell_size_mm: float | None = Field(
        2.0, ge=MIN_CELL_SIZE_MM,
        description="Mean cell size (mm): the square root of the mean Voronoi cell area. "
                    "Ignored when n_cells is given.")
    n_cells: int | None = Field(
        None, ge=4,
        description=f"Target number of Voronoi cells (overrides cell_size_mm), at most "
                    f"{MAX_CELLS}.")
    seed: int = Field(0, ge=0, lt=2**32, description="Random seed for nuclei and aggregates.")
    span_mm: float | None = Field(
        None, gt=0, le=10_000,
        description="Bending only: distance between the two supports (mm); default "
                    "3 × height_mm (S/d = 3).")
    notch_depth_mm: float | None = Field(
        None, ge=0, le=10_000,
        description="Bending only: depth of the central notch from the bottom face (mm); "
                    "default half the height. No spring crosses the notch.")
    bearing_width_mm: float | None = Field(
        None, gt=0, le=10_000,
        description="Splitting and bending only: width of each bearing strip, support or "
                    "loading head (mm); default D/12 for splitting (this model's choice, "
                    "not a standard's strip width), height/10 for bending.")

    @property
    def area_mm2(self) -> float:
        """Area of the specimen's rectangle (the disc of a splitting test lies inside it:
        `geometry.outline.Disc.area`)."""
        return self.width_mm * self.height_mm

    @property
    def mean_cell_size_mm(self) -> float:
        """Cell size actually used (mm), from n_cells when given."""
        if self.n_cells is not None:
            return math.sqrt(self.area_mm2 / self.n_cells)
        assert self.cell_size_mm is not None
        return self.cell_size_mm

    @property
    def estimated_cells(self) -> int:
        if self.n_cells is not None:
            return self.n_cells
        return int(round(self.area_mm2 / self.mean_cell_size_mm**2))

    def _requested_cells(self) -> float:
        """The cells the spec asks for; inf where it asks for more than a float holds."""
        if self.n_cells is not None:
            return float(self.n_cells)
        return self.area_mm2 / self.mean_cell_size_mm / self.mean_cell_size_mm

    @model_validator(mode="after")
    def _check_cells(self) -> "Geometry":
        if self.n_cells is None and self.cell_size_mm is None:
            raise ValueError("give cell_size_mm or n_cells")
        smaller = min(self.width_mm, self.height_mm)
        if self.n_cells is None and self.cell_size_mm > smaller:
            raise ValueError(
                f"cell_size_mm ({self.cell_size_mm}) is larger than the specimen's smaller "
                f"side ({smaller} mm)")
        if self.n_cells is not None and self.mean_cell_size_mm > smaller:
            # the same rule as cell_size_mm's: a cell wider than the specimen is no mesh
            raise ValueError(
                f"n_cells ({self.n_cells}) gives cells of {self.mean_cell_size_mm:.3g} mm, "
                f"larger than the specimen's smaller side ({smaller} mm)")
        cells = self._requested_cells()
        if not cells <= MAX_CELLS:
            raise ValueError(
                f"about {cells:.0f} cells requested; the limit is {MAX_CELLS} "
                "(increase cell_size_mm or reduce the specimen)")
        return self


class GradingClass(_Model):
    diameter_mm: float = Field(gt=0, le=1000, description="Aggregate diameter (mm).")
    percent: float = Field(ge=0, le=100, description="Share of the aggregate area (%).")


class Aggregates(_Model):
    enabled: bool = Field(True, description="False gives a mortar-only specimen.")
    grading: tuple[GradingClass, ...] = Field(
        tuple(GradingClass(diameter_mm=d, percent=p) for d, p in JSCE_GRADING),
        description="Grading curve: diameter (mm) and share of the aggregate area (%), "
                    "summing to 100. Default: paper Table 1 (JSCE).")
    area_fraction: float = Field(
        0.38, gt=0, le=0.7, description="Target aggregate area / specimen area (-).")
    min_cluster_fill: float = Field(
        0.8, gt=0, le=1.0,
        description="A candidate aggregate is accepted only if its cluster of free cells "
                    "covers at least this fraction of the nominal circle area (-); keeps "
                    "each class close to its diameter instead of leaving slivers.")

    @model_validator(mode="after")
    def _check_grading(self) -> "Aggregates":
        if self.enabled:
            if not self.grading:
                raise ValueError("grading is empty")
            total = sum(c.percent for c in self.grading)
            if abs(total - 100.0) > 1e-6:
                raise ValueError(f"grading percentages sum to {total:g}, not 100")
            diameters = [c.diameter_mm for c in self.grading]
            if len(set(diameters)) != len(diameters):
                raise ValueError("grading diameters must be distinct")
        return self

    @property
    def max_diameter_mm(self) -> float:
        return max((c.diameter_mm for c in self.grading), default=0.0)


class Mortar(_Model):
    tensile_strength_mpa: float = Field(
        3.48, gt=0, le=100, description="Tensile strength f_t (MPa); F_tmax = b·t·f_t.")
    elastic_modulus_mpa: float = Field(
        21876.0, gt=0, le=1e6, description="Elastic modulus E (MPa), paper eq. 1.")
    poisson_ratio: float = Field(0.18, ge=0, lt=0.5, description="Poisson's ratio ν (-).")
    fracture_energy_n_per_m: float = Field(
        100.0, gt=0, le=10_000,
        description="Mode-I fracture energy G_F of the mortar (N/m = J/m²), the input of "
                    "the default law (materials.model 'fracture'): a mortar spring softens "
                    "linearly to zero at w_max = 2·G_F/f_t, whatever the cell size. 100 N/m: "
                    "the mortar of a normal-strength concrete, below the concrete's own "
                    "(fib Model Code 2010, 73·f_cm^0.18: 135 N/m at f_cm 28 MPa) "
                    "(docs/SPRING_LAWS.md). Unused by the 'paper' and 'coupled' models.")


class _SurfaceLaw(_Model):
    """The constants the coupled law and the default law share (mechanics/laws.py,
    docs/SPRING_LAWS.md): one elliptic failure surface, one damage variable, a friction
    slider on the damaged share, an optional softening of the compressive cap."""

    shear_strength_ratio: float = Field(
        2.0, gt=0, le=20,
        description="q = F_s/F_t: shear strength at zero normal force over the tensile "
                    "strength of a spring (-); with the compressive yield it fixes the "
                    "ellipse. Calibrated once on C2's strength (docs/SPRING_LAWS.md).")
    friction_angle_deg: float = Field(
        31.0, ge=0, lt=89,
        description="Friction angle of the slider that the damaged share of a spring "
                    "carries (deg): tan 31° = 0.6, the shear-friction coefficient of "
                    "concrete cracks in design codes (ACI 318: 0.6 to 1.0).")
    compressive_softening_ratio: float | None = Field(
        None, gt=1, le=1000,
        description="Optional softening of the compressive cap: past its yield the "
                    "compressive force falls linearly with the plastic compression c, to "
                    "0.2 of F_c at c = this ratio × δ_cmax, and stays there (an assumed "
                    "residual, laws.COMPRESSIVE_RESIDUAL). Unset: perfectly plastic, as the "
                    "paper's law. Above 1, so that no spring snaps back.")


class CoupledLaw(_SurfaceLaw):
    """Constants of the coupled law (materials.model = "coupled"): the surface with an
    assumed G_t and the paper's compressive cap kn·δ_cmax."""

    fracture_energy_n_per_m: float = Field(
        50.0, gt=0, le=10_000,
        description="Mode-I fracture energy of a mortar spring G_t (N/m): sets w_max = "
                    "2·G_t/f_t (interfaces: their strength × the same w_max). Assumed, "
                    "tens of N/m as measured on mortars; not fitted to the lab tests. "
                    "Mode II follows from the surface: G_II/G_I = q²·kn/ks.")

    def crack_width_for(self, tensile_strength_mpa: float) -> float:
        """w_max (mm) of linear softening that dissipates G_t: 2·G_t/f_t (G_t in N/mm)."""
        return 2.0 * self.fracture_energy_n_per_m * 1e-3 / tensile_strength_mpa


class FractureLaw(_SurfaceLaw):
    """Constants of the default law (materials.model = "fracture", docs/SPRING_LAWS.md):
    the coupled law's surface and damage with the mortar's fracture energy as input
    (materials.mortar.fracture_energy_n_per_m) and a compressive apex tied to the
    tensile strength instead of the paper's E-proportional cap."""

    interface_fracture_energy_ratio: float = Field(
        0.5, gt=0, le=1.0,
        description="Interface fracture energy / mortar fracture energy (-): an "
                    "interface spring softens to zero at w_max = 2·ratio·G_F/(its f_t). "
                    "0.5: the interfacial transition zone's share used by meso-scale "
                    "lattice models (issue 33).")
    compressive_strength_ratio: float = Field(
        13.0, gt=1, le=100,
        description="F_c/F_t: the compressive apex of a spring's surface (and its "
                    "compressive yield) as a ratio of its tensile strength (-), as lattice "
                    "damage models state it. 13: the paper's cap kn·δ_cmax at the paper's "
                    "mortar (0.002·E/((1 − ν²)·f_t) = 13.0 at E 21 876 MPa, ν 0.18, f_t 3.48 "
                    "MPa), so that at the reference mix the apex is the paper's and it "
                    "follows f_t, not E, elsewhere. Not fitted to a lab test.")

    def crack_width_for(self, fracture_energy_n_per_m: float,
                        tensile_strength_mpa: float) -> float:
        """w_max (mm) of linear softening that dissipates G_F: 2·G_F/f_t (G_F in N/mm)."""
        return 2.0 * fracture_energy_n_per_m * 1e-3 / tensile_strength_mpa


#: The fields that only the 'fracture' model reads: a spec of another model leaves them
#: out of its canonical JSON (its hash states only what changes its results).
FRACTURE_ONLY_FIELDS = ("materials.mortar.fracture_energy_n_per_m", "materials.fracture")


class Materials(_Model):
    model: Literal["fracture", "paper", "coupled"] = Field(
        "fracture",
        description="Spring laws: 'fracture' (the default: one elliptic failure surface in "
                    "normal–shear space with one damage variable, its softening set by the "
                    "mortar's fracture energy and its compressive apex by the tensile "
                    "strength; materials.fracture), 'paper' (the paper's laws, §3.1: "
                    "tension softening to w_max, Mohr–Coulomb shear with slip-softening "
                    "cohesion, compressive plasticity; the presets C1–C5 state it) or "
                    "'coupled' (the same surface as 'fracture' with an assumed G_t and the "
                    "paper's compressive cap; materials.coupled). docs/SPRING_LAWS.md "
                    "compares them.")
    fracture: FractureLaw = FractureLaw()
    coupled: CoupledLaw = CoupledLaw()
    mortar: Mortar = Mortar()
    aggregate_elastic_modulus_mpa: float = Field(
        21876.0, gt=0, le=1e7,
        description="Aggregate modulus (MPa). Default: the mortar's (paper §3.1 uses the "
                    "mortar's equations for aggregates and Table 2 gives one E); real "
                    "crushed stone is 40–70 GPa.")
    aggregate_poisson_ratio: float = Field(
        0.18, ge=0, lt=0.5, description="Aggregate Poisson's ratio (-), default as mortar.")
    interface_strength_factor: float = Field(
        0.8, gt=0, le=1.0,
        description="Interface strength / mortar strength (-), paper §3.1: 0.8.")
    interface_stiffness_factor: float = Field(
        0.8, gt=0, le=1.0, description="Interface stiffness / mortar stiffness (-).")
    crack_width_max_mm: float = Field(
        0.003, gt=0, le=1.0,
        description="Crack width at which a normal spring carries no more tension "
                    "(mm), paper §3.1: 0.003.")
    compressive_strain_factor: float = Field(
        0.002, gt=0, le=0.1,
        description="δ_cmax = factor·(h1+h2): compressive yield of a normal spring (-), "
                    "paper §3.1: 0.002.")
    cohesion_factor: float = Field(
        1.5, gt=0, le=20,
        description="Shear cohesion c = factor·f_t of an uncracked spring (-); "
                    "calibrated once on C2 with shear_slip_max_mm (docs/CALIBRATION.md).")
    friction_angle_deg: float = Field(
        20.0, ge=0, lt=89,
        description="Mohr–Coulomb friction angle φ of mortar and interface springs (deg): "
                    "shear capacity = c·b·t + tan φ·(normal compression).")
    shear_slip_max_mm: float = Field(
        0.3, gt=0, le=10.0,
        description="Plastic shear slip at which the cohesion of a mortar or interface "
                    "spring is exhausted (mm); the cohesion decays linearly with slip. "
                    "Calibrated once on C2 with cohesion_factor (docs/CALIBRATION.md).")
    residual_friction_angle_deg: float = Field(
        10.0, ge=0, lt=89,
        description="Friction angle kept by a cracked spring (deg).")
    density_kg_m3: float = Field(
        2400.0, gt=0, le=30_000,
        description="Density (kg/m³); only relevant without mass scaling.")
    aggregate_tensile_strength_mpa: float | None = Field(
        None, gt=0, le=100,
        description="Tensile strength of the aggregate stone (MPa), for high-strength "
                    "concrete whose cracks run through aggregates (paper §1, §6): the "
                    "springs inside an aggregate then crack by the mortar's law (model), "
                    "with F_tmax = b·t·f_t of this value, the mortar's friction angles and "
                    "compressive yield. Unset (default): aggregates are elastic and never "
                    "crack (paper §3.1). Granite and limestone: about 5–15 MPa "
                    "(docs/HSC.md).")
    aggregate_cohesion_factor: float | None = Field(
        None, gt=0, le=20,
        description="Shear cohesion of an aggregate spring = factor · "
                    "aggregate_tensile_strength_mpa (-) (model 'coupled': its shear "
                    "strength ratio q); unset: the mortar's (cohesion_factor, or "
                    "coupled.shear_strength_ratio). Only with "
                    "aggregate_tensile_strength_mpa.")
    aggregate_fracture_energy_n_per_m: float | None = Field(
        None, gt=0, le=10_000,
        description="Fracture energy G_F of an aggregate spring in tension (N/m = J/m²): "
                    "it sets the aggregate springs' own crack width at zero tension, "
                    "w_max = 2·G_F/f_t (G_F in N/mm = N/m × 10⁻³, f_t = "
                    "aggregate_tensile_strength_mpa), at most 1 mm. Unset: as mortar, "
                    "crack_width_max_mm (model 'coupled': coupled.fracture_energy_n_per_m "
                    "at the aggregate's f_t). Only with aggregate_tensile_strength_mpa.")

    @property
    def aggregate_fracture(self) -> bool:
        """Whether aggregate springs may crack (an aggregate strength is given)."""
        return self.aggregate_tensile_strength_mpa is not None

    @property
    def aggregate_crack_width_max_mm(self) -> float:
        """Crack width at zero tension of an aggregate spring (mm): 2·G_F/f_t; where no
        aggregate fracture energy is given, the mortar law's own: crack_width_max_mm
        (paper), or the coupled law's G_t at the aggregate's f_t (coupled)."""
        if self.aggregate_fracture_energy_n_per_m is None or not self.aggregate_fracture:
            if self.model == "coupled" and self.aggregate_fracture:
                return self.coupled.crack_width_for(self.aggregate_tensile_strength_mpa)
            if self.model == "fracture" and self.aggregate_fracture:
                return self.fracture.crack_width_for(self.mortar.fracture_energy_n_per_m,
                                                     self.aggregate_tensile_strength_mpa)
            return self.crack_width_max_mm
        return 2.0 * self.aggregate_fracture_energy_n_per_m * 1e-3 \
            / self.aggregate_tensile_strength_mpa

    @model_validator(mode="after")
    def _check_aggregate_strength(self) -> "Materials":
        if not self.aggregate_fracture:
            for name, why in (("aggregate_fracture_energy_n_per_m",
                               "it sets the aggregate springs' crack width as "
                               "w_max = 2·G_F/f_t with the aggregate's own f_t"),
                              ("aggregate_cohesion_factor",
                               "the cohesion is this factor times the aggregate's own "
                               "f_t")):
                if getattr(self, name) is not None:
                    raise ValueError(
                        f"materials.{name} needs materials.aggregate_tensile_strength_mpa: "
                        f"{why}; without a strength the aggregates are elastic and never "
                        f"crack. Give the strength or leave {name} out")
        elif (self.aggregate_fracture_energy_n_per_m is not None
              and self.aggregate_crack_width_max_mm > 1.0):
            raise ValueError(
                f"materials.aggregate_fracture_energy_n_per_m "
                f"({self.aggregate_fracture_energy_n_per_m:g} N/m) with "
                f"aggregate_tensile_strength_mpa ({self.aggregate_tensile_strength_mpa:g} "
                f"MPa) gives a crack width w_max = 2·G_F/f_t of "
                f"{self.aggregate_crack_width_max_mm:g} mm, above the 1 mm limit of "
                f"crack_width_max_mm")
        return self


class Plates(_Model):
    restraint: Literal["bonded", "friction"] = Field(
        "friction",
        description="Lateral restraint of the specimen at the loading plates: 'bonded' "
                    "(no slip) or Coulomb 'friction' with friction_coefficient. The "
                    "tension test needs 'bonded' (its default there): its plates are "
                    "glued and carry tension.")
    friction_coefficient: float = Field(
        0.1, ge=0, le=2.0,
        description="Plate–specimen friction coefficient μ (-) of the plates with the "
                    "spec's restraint (compression, splitting, all four biaxial plates); "
                    "the bending supports and head are frictionless whatever it is. "
                    "Kupfer's biaxial tests used brush platens: compare at 0.")
    elastic_modulus_mpa: float = Field(
        210000.0, gt=0, le=1e8,
        description="Plate modulus (MPa, steel 210 GPa) for the contact half-spring.")


#: The lab's standard tests (DESIGN §2, docs/LAB_TESTS.md): mesocrete.labtests.REGISTRY.
TESTS = tuple(REGISTRY)


class Loading(_Model):
    test: Literal[TESTS] = Field(
        "compression",
        description="Which test (mesocrete/labtests/, docs/LAB_TESTS.md): " + "; ".join(
            f"'{name}', {test.description}" for name, test in REGISTRY.items()) + ".")
    control: Literal["displacement", "cmod"] = Field(
        "displacement",
        description="What the loading increases steadily: 'displacement' (the driven "
                    "plate's) or, for the bending test, 'cmod' (the crack-mouth opening: "
                    "the loading head follows it, backwards if the beam snaps back; "
                    "rate and explicit methods). With 'cmod' the increments (strain_increment "
                    "× height) are CMOD increments.")
    stress_ratio: float | None = Field(
        None, ge=0, le=1,
        description="Biaxial only: lateral / axial compressive stress σ2/σ1, held "
                    "constant through the run (-); default 1.")
    deliver: Literal["modulus", "peak", "full"] = Field(
        "full",
        description="What the run must deliver: 'modulus' (elastic stage only), 'peak' "
                    "(curve up to the peak) or 'full' (softening branch); the solver "
                    "stops as soon as that is known.")
    strain_increment: float = Field(
        2e-5, gt=0, le=1e-2,
        description="Axial strain added per load increment in the elastic stage (-).")
    min_strain_increment: float = Field(
        2e-6, gt=0, le=1e-2,
        description="Smallest increment, used where springs are cracking (-).")
    stop_stress_fraction: float = Field(
        0.3, gt=0, lt=1,
        description="Post-peak: stop when the stress falls below this fraction of the "
                    "peak (-).")
    max_strain: float = Field(
        0.006, gt=0, le=0.2,
        description="Stop at this axial strain in any case (-): about three times the "
                    "strain at peak, where the paper's specimens have softened below 0.3 × "
                    "peak and their cracks have joined into bands.")
    n_frames: int = Field(
        20, ge=0, le=500,
        description="Frames (crack width per facet, displacement per body) recorded at "
                    "evenly spaced strains, plus one at the peak.")


#: Solver fields removed from the spec, each with the one value runs used: a spec that
#: states it at that value (an archived run's canonical JSON) is read without it, and the
#: canonical JSON writes it, so that the hash of every spec is unchanged.
RETIRED_SOLVER_FIELDS: dict[str, Any] = {"max_increment_cuts": 0, "skip_balanced": False}


class Solver(_Model):
    @model_validator(mode="before")
    @classmethod
    def _retired_fields(cls, data: Any) -> Any:
        if not isinstance(data, Mapping) or not data.keys() & RETIRED_SOLVER_FIELDS.keys():
            return data
        data = dict(data)
        for name, value in RETIRED_SOLVER_FIELDS.items():
            given = data.pop(name, value)
            if given != value or type(given) is not type(value):
                raise ValueError(f"solver.{name} is no longer an option: leave it out "
                                 f"(only {json.dumps(value)} is still read)")
        return data

    method: Literal["auto", "rate", "implicit", "explicit"] = Field(
        "auto",
        description="How the specimen is loaded: 'rate' (the plates move at every step "
                    "at a speed set from the period of the specimen's loading mode, never settling; "
                    "rate_speed, rate_damping), 'explicit' (each load increment settled "
                    "by dynamic relaxation, paper §4; tolerance, damping, "
                    "time_step_safety), 'implicit' (Newton iteration on the sparse "
                    "stiffness; residual_tolerance) or 'auto': the one the "
                    "speed-versus-error study recommends for the question and test: "
                    "implicit for loading.deliver 'modulus', rate for a compression "
                    "test's 'peak' and 'full', explicit otherwise (docs/SOLVER.md).")
    residual_tolerance: float = Field(
        1e-6, gt=0, le=0.1,
        description="Implicit: converged when the out-of-balance norm is below this "
                    "fraction of the plate reaction (after the peak, of the peak "
                    "reaction) (-).")
    energy_tolerance: float = Field(
        1e-8, gt=0, le=1.0,
        description="Implicit: converged only when the energy of the last correction is "
                    "below this fraction of the increment's external work (-).")
    max_newton_iterations: int = Field(
        8, ge=2, le=1000,
        description="Implicit: most Newton iterations of one attempt at an increment "
                    "(an attempt also ends when the residual stops falling).")
    time_step_safety: float = Field(
        0.9, gt=0, le=1.5,
        description="Time step as a fraction of the computed stable limit (-). Values "
                    "above 1 are refused by the solver; the bound lets tests show that.")
    damping: float = Field(
        0.6, ge=0, lt=1,
        description="Local non-viscous damping coefficient α (Cundall) (-).")
    tolerance: float = Field(
        1e-4, gt=0, le=0.1,
        description="Explicit: relaxation criterion, out-of-balance force norm / plate "
                    "reaction (-), paper §4 step 7; after the peak relative to the peak "
                    "reaction, so that every curve point has the same absolute accuracy.")
    max_iterations: int = Field(
        20000, ge=10, le=10_000_000,
        description="Most relaxation steps in one load increment.")
    mass_scaling: bool = Field(
        True,
        description="Quasi-static mass scaling: every body gets the mass that makes the "
                    "common time step stable, so small cells do not slow the run. "
                    "Off: real masses from density.")
    plate_step_fraction: float = Field(
        0.05, gt=0, le=1.0,
        description="Largest top-plate movement per step, at the default time step, as a "
                    "fraction of a typical spring's cracking deformation (f_t·(h1+h2)/E) "
                    "(-): how slowly each load increment is applied, so that loading stays "
                    "quasi-static. It scales with the time step, so the loading rate does "
                    "not depend on time_step_safety.")
    check_every: int = Field(
        20, ge=1, le=10_000,
        description="Steps between convergence, NaN and energy checks.")
    rate_speed: float = Field(
        0.055, gt=0, le=10,
        description="Rate method: the driven plates' speed, as the control added per "
                    "period of the mode the loading excites over the control at which its elastic "
                    "network first reaches a spring's strength (-). The speed adapts below "
                    "it as the springs start to dissipate; halve it for a more "
                    "quasi-static curve at about twice the steps. docs/SOLVER.md.")
    rate_damping: float = Field(
        0.3, ge=0, lt=1,
        description="Rate method: local non-viscous damping coefficient α (Cundall) (-).")
    kinematics: Literal["small", "large"] = Field(
        "small",
        description="How a spring's deformation follows the bodies: 'small' (the facet's "
                    "reference normal and levers, rotations linearised) or 'large' (the "
                    "integration points move with each body's finite rotation and the "
                    "facet's normal and tangent turn with the mean rotation of its two "
                    "bodies; rate and explicit methods). docs/SOLVER.md, 'Large displacements'.")


#: Fields added after specs were archived whose default gives the results of the code
#: before them, bitwise: at that default they are left out of the canonical JSON, so the
#: hash (the archive's cache key) of every earlier spec is unchanged. Any other value is
#: written, and makes a new hash.
HASH_NEUTRAL_DEFAULTS: dict[str, Any] = {
    "solver.kinematics": "small",
    "solver.rate_speed": Solver.model_fields["rate_speed"].default,
    "solver.rate_damping": Solver.model_fields["rate_damping"].default,
    "materials.aggregate_tensile_strength_mpa": None,
    "materials.aggregate_cohesion_factor": None,
    "materials.aggregate_fracture_energy_n_per_m": None,
    "materials.coupled.compressive_softening_ratio": None,
}


def hash_canonical(canonical_json: str) -> str:
    """The spec hash of a spec's canonical JSON (SpecimenSpec.spec_hash)."""
    return hashlib.sha256(canonical_json.encode()).hexdigest()


class SpecimenSpec(_Model):
    """A concrete specimen and the lab test it undergoes (`loading.test`): geometry,
    aggregates, materials, plates, loading and solver settings. Canonical JSON + SHA-256
    identify it."""

    name: str | None = Field(None, max_length=200, description="Optional label.")
    geometry: Geometry = Geometry()
    aggregates: Aggregates = Aggregates()
    materials: Materials = Materials()
    plates: Plates = Plates()
    loading: Loading = Loading()
    solver: Solver = Solver()

    @model_validator(mode="before")
    @classmethod
    def _test_defaults(cls, data: Any) -> Any:
        """Fill the defaults that depend on the test (its `defaults`), where the input
        leaves them out, so that the canonical JSON states them (and the spec hash
        follows them)."""
        loading = data.get("loading") if isinstance(data, Mapping) else None
        name = loading.get("test") if isinstance(loading, Mapping) else None
        test = REGISTRY.get(name) if isinstance(name, str) else None
        geometry = data.get("geometry", {}) if test is not None else None
        if test is None or not test.defaults or not isinstance(geometry, Mapping):
            return data     # nothing to fill, or a shape pydantic will refuse itself
        data = dict(data)
        sections: dict[str, dict] = {"geometry": dict(geometry)}

        def size(name: str) -> float | None:
            value = geometry.get(name, Geometry.model_fields[name].default)
            return value if isinstance(value, (int, float)) and not isinstance(value, bool) \
                else None   # a bad value: left for the field's own message

        for default in test.defaults:
            section, leaf = default.path.split(".")
            if section not in sections:
                given = data.get(section) or {}
                if not isinstance(given, Mapping):
                    continue
                sections[section] = dict(given)
            node = sections[section]
            if leaf in node if default.absent_only else node.get(leaf) is not None:
                continue
            if default.source is None:
                node[leaf] = default.value
            elif (source := size(default.source.split(".")[1])) is not None:
                node[leaf] = default.factor * source / default.divisor
        data.update(sections)
        return data

    @model_validator(mode="after")
    def _check_test(self) -> "SpecimenSpec":
        """Each test's own fields, and only those; its requirements and refusals."""
        test = REGISTRY[self.loading.test]
        for path, tests in _TEST_FIELDS.items():
            if self.value(path) is not None and test.name not in tests:
                raise ValueError(f"{path} is used only by the {' and '.join(tests)} "
                                 f"test{'s' if len(tests) > 1 else ''}, not by "
                                 f"'{test.name}'; leave it out")
        for requirement in test.requirements:
            if self.value(requirement.path) != requirement.value:
                raise ValueError(requirement.reason)
        test.check(self)
        if self.loading.control not in test.controls:
            takers = [name for name, other in REGISTRY.items()
                      if self.loading.control in other.controls]
            raise ValueError(f"loading.control '{self.loading.control}' is used only by "
                             f"the {' and '.join(takers)} test, not by '{test.name}'")
        if self.solver.method == "implicit" and (reason := self._implicit_refusal()):
            raise ValueError(reason)
        return self

    @model_validator(mode="after")
    def _check_fit(self) -> "SpecimenSpec":
        g, a = self.geometry, self.aggregates
        smaller = min(g.width_mm, g.height_mm)
        if a.enabled and a.max_diameter_mm > smaller:
            raise ValueError(
                f"the largest aggregate ({a.max_diameter_mm:g} mm) is larger than the "
                f"specimen's smaller side ({smaller:g} mm)")
        if self.loading.min_strain_increment > self.loading.strain_increment:
            raise ValueError("loading.min_strain_increment exceeds loading.strain_increment")
        return self

    def _implicit_refusal(self) -> str | None:
        """Why the implicit method cannot solve this spec (None: it can); the explicit
        and rate methods can solve every spec."""
        if self.loading.control == "cmod":
            return ("CMOD control moves the loading head as a servo inside the relaxation, "
                    "which only the explicit and rate methods have: use solver.method "
                    "'rate' or 'explicit'")
        if self.solver.kinematics == "large":
            return ("solver.kinematics 'large' needs the explicit method: the implicit "
                    "method's Newton tangent has no geometric stiffness (it is the "
                    "small-displacement one); use solver.method 'rate' or 'explicit'")
        return REGISTRY[self.loading.test].implicit_refusal

    @property
    def solution_method(self) -> str:
        """The method that runs: solver.method, with 'auto' resolved by the question and
        the test, as the speed-versus-error study found (docs/SOLVER.md): implicit for an
        elastic modulus, where it wins; rate for the peak and the full curve in
        compression, tension and splitting, and biaxial compression between
        frictionless plates (`LabTest.auto_rate`), where it is 1.7-8x faster at the
        explicit preset's accuracy or better; explicit for bending and for biaxial
        compression between plates with friction (whose corners stick before they slide,
        so that the rate method's first crack, and with it its speed, comes early: 5.7x
        the explicit method's steps on a small square at 0.1), and for a modulus the
        implicit method cannot compute."""
        method = self.solver.method
        if method != "auto":
            return method
        if self.loading.deliver == "modulus":
            return "explicit" if self._implicit_refusal() else "implicit"
        return "rate" if REGISTRY[self.loading.test].auto_rate_for(self) else "explicit"

    def resolved(self) -> "SpecimenSpec":
        """This spec with solver.method stated as the method that runs: what its
        canonical JSON parses back to."""
        if self.solver.method == self.solution_method:
            return self
        return self.model_copy(update={"solver": self.solver.model_copy(
            update={"method": self.solution_method})})

    def canonical_json(self) -> str:
        """Sorted keys, no whitespace, the name left out (a label does not change physics);
        solver.method as resolved ('auto' names no method: a spec that resolves to one
        hashes as that method stated); the fields of HASH_NEUTRAL_DEFAULTS left out at
        their default, the FRACTURE_ONLY_FIELDS left out unless the model is 'fracture';
        the RETIRED_SOLVER_FIELDS at their one value."""
        data = self.resolved().model_dump(mode="json", exclude={"name"})
        unused = FRACTURE_ONLY_FIELDS if self.materials.model != "fracture" else ()
        for path, default in [*HASH_NEUTRAL_DEFAULTS.items(), *((p, None) for p in unused)]:
            *parents, leaf = path.split(".")
            node = data
            for key in parents:
                node = node[key]
            if path in unused or node[leaf] == default:
                del node[leaf]
        data["solver"].update(RETIRED_SOLVER_FIELDS)
        return json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)

    def spec_hash(self) -> str:
        return hash_canonical(self.canonical_json())

    def with_values(self, changes: Mapping[str, Any]) -> "SpecimenSpec":
        """A variant of this spec: each dotted path (e.g. "materials.mortar.
        tensile_strength_mpa") set to its value, validated like any spec.

        The one way variants are made (studies, CLI overrides, tests, benchmarks). Raises
        UnknownFieldError for a path that is not a field of the spec, pydantic's
        ValidationError for a value the field refuses."""
        data = self.model_dump(mode="json")
        for path, value in changes.items():
            *parents, leaf = path.split(".")
            node = data
            for key in parents:
                if not isinstance(node.get(key), dict):
                    raise UnknownFieldError(path)
                node = node[key]
            if leaf not in node or isinstance(node[leaf], dict):
                raise UnknownFieldError(path)
            node[leaf] = value
        return SpecimenSpec.model_validate(data)

    def value(self, path: str) -> Any:
        """The value of one dotted path (see with_values)."""
        node: Any = self.model_dump(mode="json")
        for key in path.split("."):
            if not isinstance(node, dict) or key not in node:
                raise UnknownFieldError(path)
            node = node[key]
        return node

    def with_seed(self, seed: int) -> "SpecimenSpec":
        return self.with_values({"geometry.seed": seed})

    def with_deliver(self, deliver: str) -> "SpecimenSpec":
        """The same specimen run only as far as `deliver` asks."""
        return self.with_values({"loading.deliver": deliver})


def _test_fields() -> dict[str, tuple[str, ...]]:
    """The fields only some tests use (labtests' `fields`) -> those tests, in the spec's
    field order."""
    paths = [f"{section}.{name}" for section, model in
             (("geometry", Geometry), ("loading", Loading)) for name in model.model_fields]
    return {path: tests for path in paths
            if (tests := tuple(name for name, test in REGISTRY.items() if path in test.fields))}


_TEST_FIELDS = _test_fields()


class UnknownFieldError(ValueError):
    """A dotted path that names no field of SpecimenSpec."""

    def __init__(self, path: str):
        super().__init__(f"{path!r} is not a field of the spec")
        self.path = path
