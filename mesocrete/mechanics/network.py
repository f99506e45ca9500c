"""The rigid-body-spring network built from a Mesh and a SpecimenSpec (paper §3).

Bodies: every cell (u, v, θ at its centroid), then the rigid plates of the test
(`mesocrete.labtests`: for compression the bottom plate, fixed, and the top plate, moved down). Springs: each facet carries two integration points at
the Gauss points ±b/(2√3) of the edge, each with half the facet's stiffness and strength,
so a facet resists relative rotation exactly as springs distributed along it would
(k·b²/12) and can crack in part. Boundary edges under a plate carry its contacts, with
the same two points.

Stiffness (paper eq. 1) as two half-springs in series, one in each body's material:
    1/kn = [h1(1−ν1²)/E1 + h2(1−ν2²)/E2] / (b·t)
    1/ks = [h1(1+ν1)/E1  + h2(1+ν2)/E2 ] / (b·t)
which is eq. 1 when the two materials are equal. Interface springs (aggregate–mortar and
aggregate–aggregate) are scaled by the spec's interface stiffness and strength factors.
Aggregate springs are elastic unless the spec gives the aggregate a tensile strength
(high-strength concrete): then they soften like mortar springs with the aggregate's own
strength, cohesion and crack width (Materials.aggregate_crack_width_max_mm).
A plate contact is the cell's half-spring in series with a plate half-spring of the same
depth in the plate's modulus.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from functools import cached_property

import numpy as np

from ..geometry.mesh import FACET_AGGREGATE, FACET_INTERFACE, PHASE_AGGREGATE, Mesh
from ..geometry.notch import cmod_cells
from ..geometry.plates import plate_edges
from ..labtests import ROLE_DRIVEN, ROLE_SERVO, lab_test, setup_of
from ..spec import SpecimenSpec
from . import kernels
from .kernel_state import Loading, Springs, Topology
from .laws import (
    CRACKING_LAWS,
    LAW_CONTACT_BONDED,
    LAW_CONTACT_FRICTION,
    LAW_COUPLED,
    LAW_ELASTIC,
    LAW_SOFTENING,
    tan_deg,
)

#: The spring law of each plate contact (labtests.base.CONTACTS).
CONTACT_LAWS = {"bonded": LAW_CONTACT_BONDED, "friction": LAW_CONTACT_FRICTION,
                "elastic": LAW_ELASTIC}

GAUSS_OFFSET = 0.5 / np.sqrt(3.0)  # integration points at ±b/(2√3) from the midpoint
PLATE_POISSON = 0.3


@dataclass(frozen=True)
class Network:
    """Struct of arrays. n_bodies = n_cells + n_plates; body n_cells + k is plate k of the
    test's setup (compression: bottom, top). Edge e (a facet, or a plate contact) joins body_a[e] and body_b[e] and
    carries integration points 2e and 2e+1 ("springs": a normal and a shear spring each).
    Stiffness and strength are per edge (both points carry half of the edge's)."""

    n_cells: int
    n_facets: int              # edges 0..n_facets-1 are facets, the rest plate contacts
    centroid: np.ndarray       # (n_bodies, 2) reference position of each body, mm
    lever: np.ndarray          # (n_bodies,) length used to compare moments with forces, mm
    real_mass: np.ndarray      # (n_bodies, 3) mass (t) for u, v and polar inertia (t·mm²)
    free: np.ndarray           # (n_bodies,) bool: integrated (cells) or kinematic (plates)

    # --- per edge, per integration point, body → edges: each field defined (shape,
    # unit, which law reads it) in kernel_state.Topology or kernel_state.Springs ---
    body_a: np.ndarray
    body_b: np.ndarray
    normal: np.ndarray
    kn: np.ndarray
    ks: np.ndarray
    law: np.ndarray
    tensile_force: np.ndarray
    yield_deformation: np.ndarray
    cohesion: np.ndarray
    tan_friction: np.ndarray
    tan_residual: np.ndarray
    crack_width_max: np.ndarray
    slip_max: float
    shear_strength: np.ndarray
    compressive_softening: np.ndarray
    point: np.ndarray          # (n_springs, 2) location of each integration point, mm
    lever_a: np.ndarray
    lever_b: np.ndarray
    body_edge_offsets: np.ndarray
    body_edge_index: np.ndarray
    body_edge_is_b: np.ndarray

    # --- loading (mesocrete.labtests) ---
    driven: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    #   (n_driven,) int64: the plates the control displacement moves
    drive: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    #   (n_driven, 3): their (u, v, θ) per unit control displacement
    servo_body: int = -1           # the force-controlled plate (biaxial), −1 for none
    servo_direction: np.ndarray = field(default_factory=lambda: np.zeros(3))
    #   (3,) the direction it is pushed in; the force is servo_ratio × control reaction
    servo_ratio: float = 0.0
    #: bending: the two cells beside the notch mouth (left, right; −1 without a notch) and
    #: their centroids' heights: CMOD = (u + θ·y)_right − (u + θ·y)_left at y = 0
    cmod_cells: np.ndarray = field(default_factory=lambda: np.full(2, -1, np.int64))
    cmod_y: np.ndarray = field(default_factory=lambda: np.zeros(2))

    @property
    def n_bodies(self) -> int:
        return len(self.free)

    @property
    def cells(self) -> slice:
        """The free bodies: the cells, which come first (then the plates, _bodies); a
        slice, so that indexing by it gives views."""
        return slice(0, self.n_cells)

    @cached_property
    def plates(self) -> np.ndarray:
        """The plates' body indices (the kinematic bodies after the cells), the servo
        plate among them."""
        return np.arange(self.n_cells, self.n_bodies)

    @property
    def n_edges(self) -> int:
        return len(self.kn)

    @property
    def n_springs(self) -> int:
        """Integration points (each a normal + shear spring pair)."""
        return 2 * len(self.kn)

    @property
    def top_plate(self) -> int:
        """The (first) driven plate: compression's and tension's top plate."""
        return int(self.driven[0])

    def cmod(self, displacement: np.ndarray) -> float:
        """Crack-mouth opening (mm) of a bending beam at these body displacements (the
        relaxation kernel's own function)."""
        return float(kernels.crack_mouth(displacement, self.cmod_cells, self.cmod_y))

    def control_reaction(self, body_force: np.ndarray) -> float:
        """R = −Σ drive·(force of the springs on each driven plate): the force doing
        work on the control displacement (compression: the top plate's reaction); the
        relaxation kernel's own function."""
        return float(kernels.control_reaction(body_force, self.driven, self.drive))

    def per_spring(self, values: np.ndarray) -> np.ndarray:
        """Repeat a per-edge array for the two integration points of each edge."""
        return np.repeat(values, 2, axis=0)

    # --- the kernels' named inputs (kernel_state), views of the arrays above ----------
    @property
    def topology(self) -> Topology:
        return Topology(self.body_a, self.body_b, self.normal, self.lever_a, self.lever_b,
                        self.body_edge_offsets, self.body_edge_index, self.body_edge_is_b)

    @property
    def springs(self) -> Springs:
        return Springs(law=self.law, kn=self.kn, ks=self.ks,
                       tensile_force=self.tensile_force,
                       yield_deformation=self.yield_deformation,
                       crack_width_max=self.crack_width_max, tan_friction=self.tan_friction,
                       cohesion=self.cohesion, tan_residual=self.tan_residual,
                       slip_max=float(self.slip_max), shear_strength=self.shear_strength,
                       compressive_softening=self.compressive_softening,
                       coupled=self.coupled_constants)

    @cached_property
    def coupled_constants(self) -> np.ndarray:
        """Springs.coupled (laws.COUPLED_CONSTANTS per edge), derived once per network:
        the Springs of every relax call (every few steps of the rate method) share it.
        A network's arrays are not written once built (a changed one is a new Network)."""
        from .kernels import coupled_constants_of

        return coupled_constants_of(self.law, self.kn, self.tensile_force,
                                    self.yield_deformation, self.shear_strength,
                                    self.crack_width_max)

    @cached_property
    def facet_points(self) -> tuple[np.ndarray, np.ndarray]:
        """(kn, cracks) of each integration point of the facets (the first 2·n_facets
        points): its normal stiffness and whether its law cracks (CRACKING_LAWS), derived
        once: the solver reads them for every frame's crack widths."""
        facets = slice(0, self.n_facets)
        return (self.per_spring(self.kn[facets]),
                np.isin(self.per_spring(self.law[facets]), CRACKING_LAWS))

    @cached_property
    def has_coupled(self) -> bool:
        """Whether the kernels' coupled specialisation must run this network
        (kernels.has_coupled), derived once: the rate method calls the kernel every few
        steps."""
        from .kernels import has_coupled

        return has_coupled(self.law)

    @property
    def loading(self) -> Loading:
        return Loading(driven=self.driven, drive=self.drive, servo=int(self.servo_body),
                       servo_direction=self.servo_direction,
                       servo_ratio=float(self.servo_ratio), cmod_cells=self.cmod_cells,
                       cmod_heights=self.cmod_y)


def _cell_materials(mesh: Mesh, spec: SpecimenSpec) -> tuple[np.ndarray, np.ndarray]:
    m = spec.materials
    aggregate = mesh.phase == PHASE_AGGREGATE
    modulus = np.where(aggregate, m.aggregate_elastic_modulus_mpa, m.mortar.elastic_modulus_mpa)
    poisson = np.where(aggregate, m.aggregate_poisson_ratio, m.mortar.poisson_ratio)
    return modulus, poisson


def _series_stiffness(length, thickness, h1, e1, nu1, h2, e2, nu2):
    kn = length * thickness / (h1 * (1 - nu1**2) / e1 + h2 * (1 - nu2**2) / e2)
    ks = length * thickness / (h1 * (1 + nu1) / e1 + h2 * (1 + nu2) / e2)
    return kn, ks


def _two_points(endpoints: np.ndarray) -> np.ndarray:
    """(n, 2, 2) edge end points -> (2n, 2) Gauss points, both points of edge k at 2k, 2k+1."""
    midpoint = endpoints.mean(axis=1)
    half = endpoints[:, 1] - endpoints[:, 0]
    first = midpoint - GAUSS_OFFSET * half
    second = midpoint + GAUSS_OFFSET * half
    return np.stack([first, second], axis=1).reshape(-1, 2)


def build_network(mesh: Mesh, spec: SpecimenSpec) -> Network:
    """The network of the mesh's cells and the test's plates (the module's docstring)."""
    setup = setup_of(spec)
    law = _FacetLaw.of(spec.materials)
    modulus, poisson = _cell_materials(mesh, spec)
    plate_of_edge = plate_edges(setup, mesh)
    facets = _facet_edges(mesh, spec.materials, law, modulus, poisson)
    contacts = _contact_edges(mesh, spec, setup, plate_of_edge, modulus, poisson,
                              law.mortar_w_max)
    springs = _joined_springs(facets, contacts, law.coupled)
    bodies = _bodies(mesh, spec, setup, plate_of_edge)
    return Network(n_cells=mesh.n_cells, n_facets=mesh.n_facets,
                   slip_max=spec.materials.shear_slip_max_mm, **bodies, **springs,
                   **_levers_and_edges(springs, bodies["centroid"]),
                   **_loading_fields(mesh, setup))


@dataclass(frozen=True)
class _FacetLaw:
    """The constants of the law the cracking facets follow: the paper's or the coupled."""

    coupled: bool
    cracking_law: int
    cohesion_factor: float
    friction_deg: float
    mortar_w_max: float
    tan_residual: float
    compressive_softening: float  # the coupled law's cap (laws.compressive_yield; 0: plastic)
    interface_w_max: float | None = None       # None: the mortar's
    compressive_ratio: float | None = None     # F_c/F_t; None: the paper's kn·δ_cmax

    @classmethod
    def of(cls, m) -> _FacetLaw:
        if m.model == "paper":
            return cls(False, LAW_SOFTENING, m.cohesion_factor, m.friction_angle_deg,
                       m.crack_width_max_mm, tan_deg(m.residual_friction_angle_deg), 0.0)
        if m.model == "coupled":
            # the coupled law: its shear strength F_s = q·F_t where the paper's law has
            # its cohesion, the friction that of the damaged share's slider, w_max that
            # of G_t
            return cls(True, LAW_COUPLED, m.coupled.shear_strength_ratio,
                       m.coupled.friction_angle_deg,
                       m.coupled.crack_width_for(m.mortar.tensile_strength_mpa), 0.0,
                       m.coupled.compressive_softening_ratio or 0.0)
        # the fracture law: the coupled law's kernel, w_max from the mortar's and the
        # interface's fracture energies, the compressive apex a ratio of F_t
        law, f_t = m.fracture, m.mortar.tensile_strength_mpa
        g_f = m.mortar.fracture_energy_n_per_m
        return cls(True, LAW_COUPLED, law.shear_strength_ratio, law.friction_angle_deg,
                   law.crack_width_for(g_f, f_t), 0.0,
                   law.compressive_softening_ratio or 0.0,
                   interface_w_max=law.crack_width_for(
                       law.interface_fracture_energy_ratio * g_f,
                       f_t * m.interface_strength_factor),
                   compressive_ratio=law.compressive_strength_ratio)


@dataclass
class _Edges:
    """Per-edge arrays of one kind of edge (facets or plate contacts), before joining."""

    body_a: np.ndarray
    body_b: np.ndarray
    point: np.ndarray             # (2n, 2): both integration points of edge k at 2k, 2k+1
    normal: np.ndarray
    kn: np.ndarray                # the whole edge's (each point carries half)
    ks: np.ndarray
    law: np.ndarray
    tensile_force: np.ndarray     # N, per integration point
    yield_deformation: np.ndarray
    shear_capacity: np.ndarray    # N: the softening law's cohesion c or the coupled law's F_s
    crack_width_max: np.ndarray
    tan_friction: np.ndarray
    tan_residual: np.ndarray
    compressive_softening: np.ndarray


def _facet_stiffness(mesh: Mesh, m, modulus, poisson) -> tuple[np.ndarray, np.ndarray]:
    """kn, ks of each facet (eq. 1, its two cells' materials in series), interfaces scaled."""
    c1, c2 = mesh.facet_cells[:, 0], mesh.facet_cells[:, 1]
    h1, h2 = mesh.facet_h[:, 0], mesh.facet_h[:, 1]
    kn, ks = _series_stiffness(mesh.facet_length, mesh.thickness, h1, modulus[c1], poisson[c1],
                               h2, modulus[c2], poisson[c2])
    interface = mesh.facet_kind == FACET_INTERFACE
    kn = np.where(interface, kn * m.interface_stiffness_factor, kn)
    ks = np.where(interface, ks * m.interface_stiffness_factor, ks)
    return kn, ks


def _facet_strength(mesh: Mesh, m, law: _FacetLaw):
    """Law, tensile strength and cohesion (MPa) and crack width (mm) of each facet:
    aggregate facets are elastic unless the aggregate may crack."""
    strength = np.where(mesh.facet_kind == FACET_INTERFACE, m.interface_strength_factor, 1.0)
    f_t = m.mortar.tensile_strength_mpa
    inside = mesh.facet_kind == FACET_AGGREGATE
    facet_f_t = f_t * strength
    facet_cohesion = law.cohesion_factor * f_t * strength   # (this order: bitwise as before)
    facet_w_max = np.full(mesh.n_facets, law.mortar_w_max)
    if law.interface_w_max is not None:
        facet_w_max[mesh.facet_kind == FACET_INTERFACE] = law.interface_w_max
    if not m.aggregate_fracture:
        facet_law = np.where(inside, LAW_ELASTIC, law.cracking_law).astype(np.int8)
        return facet_law, facet_f_t, facet_cohesion, facet_w_max
    # aggregates crack by the mortar's law with their own strength and crack width
    facet_law = np.full(mesh.n_facets, law.cracking_law, np.int8)
    facet_f_t[inside] = m.aggregate_tensile_strength_mpa
    factor = (law.cohesion_factor if m.aggregate_cohesion_factor is None
              else m.aggregate_cohesion_factor)
    facet_cohesion[inside] = factor * m.aggregate_tensile_strength_mpa
    facet_w_max[inside] = m.aggregate_crack_width_max_mm
    return facet_law, facet_f_t, facet_cohesion, facet_w_max


def _facet_edges(mesh: Mesh, m, law: _FacetLaw, modulus, poisson) -> _Edges:
    kn, ks = _facet_stiffness(mesh, m, modulus, poisson)
    facet_law, f_t, cohesion, w_max = _facet_strength(mesh, m, law)
    half_area = 0.5 * mesh.facet_length * mesh.thickness  # each integration point carries b/2
    n = mesh.n_facets
    if law.compressive_ratio is None:   # the paper's cap: δ_cmax = factor·(h1 + h2)
        yield_deformation = m.compressive_strain_factor * (mesh.facet_h[:, 0]
                                                           + mesh.facet_h[:, 1])
    else:   # the apex r·F_t: a point carries F_t = f_t·b·t/2 with kn/2
        yield_deformation = law.compressive_ratio * f_t * (2.0 * half_area) / kn
    return _Edges(
        body_a=mesh.facet_cells[:, 0], body_b=mesh.facet_cells[:, 1],
        point=_two_points(mesh.facet_endpoints), normal=mesh.facet_normal, kn=kn, ks=ks,
        law=facet_law, tensile_force=f_t * half_area,
        yield_deformation=yield_deformation,
        shear_capacity=cohesion * half_area, crack_width_max=w_max,
        tan_friction=np.full(n, tan_deg(law.friction_deg)),
        tan_residual=np.full(n, law.tan_residual),
        compressive_softening=np.full(n, law.compressive_softening))


def _contact_edges(mesh: Mesh, spec: SpecimenSpec, setup, plate_of_edge, modulus, poisson,
                   mortar_w_max: float) -> _Edges:
    """The boundary edges under a plate: the cell's half-spring in series with the plate's;
    they never crack (no strength)."""
    on_plate = plate_of_edge >= 0
    plate = plate_of_edge[on_plate]
    cell = mesh.boundary_cell[on_plate]
    h = mesh.boundary_h[on_plate]
    kn, ks = _series_stiffness(mesh.boundary_length[on_plate], mesh.thickness, h, modulus[cell],
                               poisson[cell], h, spec.plates.elastic_modulus_mpa, PLATE_POISSON)
    mu = np.array([p.friction for p in setup.plates], np.float64)[plate]
    zeros = np.zeros(len(cell))
    return _Edges(
        body_a=cell, body_b=mesh.n_cells + plate,
        point=_two_points(mesh.boundary_endpoints[on_plate]),
        normal=np.array([p.normal for p in setup.plates], np.float64)[plate], kn=kn, ks=ks,
        law=np.array([CONTACT_LAWS[p.contact] for p in setup.plates], np.int8)[plate],
        tensile_force=zeros, yield_deformation=zeros, shear_capacity=zeros,
        crack_width_max=np.full(len(cell), mortar_w_max),  # never softens: any value
        tan_friction=mu, tan_residual=mu, compressive_softening=zeros)


def _joined_springs(facets: _Edges, contacts: _Edges, coupled: bool) -> dict:
    """The Network's per-edge fields: facets first, then plate contacts; each integration
    point carries half of its edge's stiffness."""
    edges = {f.name: np.concatenate([getattr(facets, f.name), getattr(contacts, f.name)])
             for f in fields(_Edges)}
    edges["body_a"] = edges["body_a"].astype(np.int64)
    edges["body_b"] = edges["body_b"].astype(np.int64)
    edges["kn"], edges["ks"] = 0.5 * edges["kn"], 0.5 * edges["ks"]
    capacity = edges.pop("shear_capacity")
    unused = np.zeros(len(capacity))
    edges["cohesion"], edges["shear_strength"] = ((unused, capacity) if coupled
                                                  else (capacity, unused))
    return edges


def _plate_references(mesh: Mesh, setup, plate_of_edge) -> tuple[np.ndarray, np.ndarray]:
    """A plate's reference point: the middle of its contact edges' extent (on their line
    for a plate above or below); its lever (comparing moments with forces) that extent's width."""
    n_plates = len(setup.plates)
    plate_centroid = np.zeros((n_plates, 2))
    plate_lever = np.zeros(n_plates)
    for k in range(n_plates):
        ends = mesh.boundary_endpoints[plate_of_edge == k].reshape(-1, 2)
        lo, hi = ends.min(axis=0), ends.max(axis=0)
        plate_centroid[k] = 0.5 * (lo + hi)
        plate_lever[k] = max(float(np.max(hi - lo)), 1e-9)
        if setup.plates[k].normal[1] != 0.0:   # a plate above or below: on its edge line
            plate_centroid[k, 1] = (hi[1] if setup.plates[k].normal[1] > 0 else lo[1])
    return plate_centroid, plate_lever


def _bodies(mesh: Mesh, spec: SpecimenSpec, setup, plate_of_edge) -> dict:
    """The cells (free, with mass) then the plates (kinematic, infinite mass)."""
    plate_centroid, plate_lever = _plate_references(mesh, setup, plate_of_edge)
    n_cells = mesh.n_cells
    n_bodies = n_cells + len(setup.plates)
    density = spec.materials.density_kg_m3 * 1e-12  # kg/m³ -> t/mm³ (N·s²/mm per mm³)
    mass = density * mesh.area * mesh.thickness
    inertia = density * mesh.polar_moment * mesh.thickness
    real_mass = np.zeros((n_bodies, 3))
    real_mass[:n_cells] = np.column_stack([mass, mass, inertia])
    real_mass[n_cells:] = np.inf
    free = np.ones(n_bodies, bool)
    free[n_cells:] = False
    return {"centroid": np.vstack([mesh.centroid, plate_centroid]),
            "lever": np.concatenate([np.sqrt(mesh.area), plate_lever]),
            "real_mass": real_mass, "free": free}


def _levers_and_edges(springs: dict, centroid: np.ndarray) -> dict:
    """Each integration point's lever from its two bodies, and each body's edges."""
    body_a, body_b, point = springs["body_a"], springs["body_b"], springs["point"]
    offsets, index, is_b = _body_edge_csr(body_a, body_b, len(centroid))
    return {"lever_a": point - centroid[np.repeat(body_a, 2)],
            "lever_b": point - centroid[np.repeat(body_b, 2)],
            "body_edge_offsets": offsets, "body_edge_index": index, "body_edge_is_b": is_b}


def _loading_fields(mesh: Mesh, setup) -> dict:
    """The driven plates and their drive, the servo plate (biaxial), the notch's CMOD cells."""
    n_cells = mesh.n_cells
    driven = setup.index(ROLE_DRIVEN)
    servo = setup.index(ROLE_SERVO)
    mouth = cmod_cells(mesh) if "cmod_mm" in lab_test(setup.test).curve_columns else None
    return {
        "driven": n_cells + np.array(driven, np.int64),
        "drive": np.array([setup.plates[k].drive for k in driven], np.float64).reshape(-1, 3),
        "servo_body": n_cells + servo[0] if servo else -1,
        "servo_direction": (np.array(setup.plates[servo[0]].drive, np.float64) if servo
                            else np.zeros(3)),
        "servo_ratio": setup.servo_ratio,
        "cmod_cells": np.array(mouth[:2] if mouth else (-1, -1), np.int64),
        "cmod_y": (mesh.centroid[list(mouth[:2]), 1].astype(np.float64) if mouth
                   else np.zeros(2))}


def _body_edge_csr(body_a, body_b, n_bodies):
    """For each body the edges that touch it, in increasing edge order."""
    n = len(body_a)
    bodies = np.concatenate([body_a, body_b])
    springs = np.concatenate([np.arange(n), np.arange(n)])
    is_b = np.concatenate([np.zeros(n, bool), np.ones(n, bool)])
    order = np.lexsort((springs, bodies))
    counts = np.bincount(bodies, minlength=n_bodies)
    offsets = np.zeros(n_bodies + 1, np.int64)
    np.cumsum(counts, out=offsets[1:])
    return offsets, springs[order].astype(np.int64), is_b[order]
