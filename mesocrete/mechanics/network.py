"""The rigid-body-spring network built from a Mesh and a SpecimenSpec (paper §3).

Bodies: every cell (u, v, θ at its centroid), then the bottom plate (fixed) and the top
plate (moved down by the loading). Springs: each facet carries two integration points at
the Gauss points ±b/(2√3) of the edge, each with half the facet's stiffness and strength,
so a facet resists relative rotation exactly as springs distributed along it would
(k·b²/12) and can crack in part. Boundary edges on the bottom and top edges carry the
plate contacts, with the same two points.

Stiffness (paper eq. 1) as two half-springs in series, one in each body's material:
    1/kn = [h1(1−ν1²)/E1 + h2(1−ν2²)/E2] / (b·t)
    1/ks = [h1(1+ν1)/E1  + h2(1+ν2)/E2 ] / (b·t)
which is eq. 1 when the two materials are equal. Interface springs (aggregate–mortar and
aggregate–aggregate) are scaled by the spec's interface stiffness and strength factors.
A plate contact is the cell's half-spring in series with a plate half-spring of the same
depth in the plate's modulus.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.mesh import (
    FACET_AGGREGATE,
    FACET_INTERFACE,
    PHASE_AGGREGATE,
    SIDE_BOTTOM,
    SIDE_TOP,
    Mesh,
)
from ..spec import SpecimenSpec
from .laws import LAW_CONTACT_BONDED, LAW_CONTACT_FRICTION, LAW_ELASTIC, LAW_SOFTENING, tan_deg

GAUSS_OFFSET = 0.5 / np.sqrt(3.0)  # integration points at ±b/(2√3) from the midpoint
PLATE_POISSON = 0.3


@dataclass(frozen=True)
class Network:
    """Struct of arrays. n_bodies = n_cells + 2; body n_cells is the bottom plate, n_cells+1
    the top plate. Edge e (a facet, or a plate contact) joins body_a[e] and body_b[e] and
    carries integration points 2e and 2e+1 ("springs": a normal and a shear spring each).
    Stiffness and strength are per edge (both points carry half of the edge's)."""

    n_cells: int
    n_facets: int              # edges 0..n_facets-1 are facets, the rest plate contacts
    centroid: np.ndarray       # (n_bodies, 2) reference position of each body, mm
    lever: np.ndarray          # (n_bodies,) length used to compare moments with forces, mm
    real_mass: np.ndarray      # (n_bodies, 3) mass (t) for u, v and polar inertia (t·mm²)
    free: np.ndarray           # (n_bodies,) bool: integrated (cells) or kinematic (plates)

    # --- per edge ---
    body_a: np.ndarray         # (n_edges,) int64
    body_b: np.ndarray         # (n_edges,) int64
    normal: np.ndarray         # (n_edges, 2) unit normal from a to b
    kn: np.ndarray             # (n_edges,) normal stiffness of ONE integration point, N/mm
    ks: np.ndarray             # (n_edges,) shear stiffness of one point, N/mm
    law: np.ndarray            # (n_edges,) int8: LAW_* of laws.py
    tensile_force: np.ndarray  # (n_edges,) F_tmax of one point, N
    yield_deformation: np.ndarray  # (n_edges,) δ_cmax, mm
    cohesion: np.ndarray       # (n_edges,) of one point, N
    tan_friction: np.ndarray   # (n_edges,) tan φ (plate contacts: μ)
    tan_residual: np.ndarray   # (n_edges,) tan φ_res
    crack_width_max: float     # mm
    slip_max: float            # shear slip that exhausts the cohesion, mm

    # --- per integration point (2 per edge) ---
    point: np.ndarray          # (n_springs, 2) location, mm
    lever_a: np.ndarray        # (n_springs, 2) point − centroid of body a, mm
    lever_b: np.ndarray        # (n_springs, 2) point − centroid of body b, mm

    # body → edges, CSR, fixed order (deterministic gathers)
    body_edge_offsets: np.ndarray  # (n_bodies + 1,) int64
    body_edge_index: np.ndarray    # (n_refs,) int64
    body_edge_is_b: np.ndarray     # (n_refs,) bool: the body is side b of that edge

    @property
    def n_bodies(self) -> int:
        return len(self.free)

    @property
    def n_edges(self) -> int:
        return len(self.kn)

    @property
    def n_springs(self) -> int:
        """Integration points (each a normal + shear spring pair)."""
        return 2 * len(self.kn)

    @property
    def bottom_plate(self) -> int:
        return self.n_cells

    @property
    def top_plate(self) -> int:
        return self.n_cells + 1

    def per_spring(self, values: np.ndarray) -> np.ndarray:
        """Repeat a per-edge array for the two integration points of each edge."""
        return np.repeat(values, 2, axis=0)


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
    m = spec.materials
    t = mesh.thickness
    n_cells = mesh.n_cells
    bottom, top = n_cells, n_cells + 1
    modulus, poisson = _cell_materials(mesh, spec)

    # ---- facet springs ----------------------------------------------------------------
    c1, c2 = mesh.facet_cells[:, 0], mesh.facet_cells[:, 1]
    h1, h2 = mesh.facet_h[:, 0], mesh.facet_h[:, 1]
    kn_f, ks_f = _series_stiffness(mesh.facet_length, t, h1, modulus[c1], poisson[c1],
                                   h2, modulus[c2], poisson[c2])
    kind = mesh.facet_kind
    interface = kind == FACET_INTERFACE
    kn_f = np.where(interface, kn_f * m.interface_stiffness_factor, kn_f)
    ks_f = np.where(interface, ks_f * m.interface_stiffness_factor, ks_f)
    strength = np.where(interface, m.interface_strength_factor, 1.0)
    f_t = m.mortar.tensile_strength_mpa
    half_area = 0.5 * mesh.facet_length * t  # each integration point carries b/2
    facet_law = np.where(kind == FACET_AGGREGATE, LAW_ELASTIC, LAW_SOFTENING).astype(np.int8)

    # ---- plate contacts ---------------------------------------------------------------
    on_plate = (mesh.boundary_side == SIDE_BOTTOM) | (mesh.boundary_side == SIDE_TOP)
    contact_cell = mesh.boundary_cell[on_plate]
    contact_side = mesh.boundary_side[on_plate]
    contact_h = mesh.boundary_h[on_plate]
    kn_c, ks_c = _series_stiffness(
        mesh.boundary_length[on_plate], t, contact_h, modulus[contact_cell],
        poisson[contact_cell], contact_h, spec.plates.elastic_modulus_mpa, PLATE_POISSON)
    plate = np.where(contact_side == SIDE_TOP, top, bottom)
    contact_law = LAW_CONTACT_BONDED if spec.plates.restraint == "bonded" else LAW_CONTACT_FRICTION
    contact_normal = np.where((contact_side == SIDE_TOP)[:, None], [0.0, 1.0], [0.0, -1.0])

    # ---- both kinds: per edge, then two integration points per edge -----------------
    n_facets = mesh.n_facets
    n_contacts = len(contact_cell)
    body_a = np.concatenate([c1, contact_cell]).astype(np.int64)
    body_b = np.concatenate([c2, plate]).astype(np.int64)
    point = np.concatenate([_two_points(mesh.facet_endpoints),
                            _two_points(mesh.boundary_endpoints[on_plate])])
    normal = np.concatenate([mesh.facet_normal, contact_normal])
    kn = 0.5 * np.concatenate([kn_f, kn_c])
    ks = 0.5 * np.concatenate([ks_f, ks_c])
    law = np.concatenate([facet_law, np.full(n_contacts, contact_law, np.int8)])
    zeros_c = np.zeros(n_contacts)
    tensile_force = np.concatenate([f_t * strength * half_area, zeros_c])
    yield_deformation = np.concatenate([m.compressive_strain_factor * (h1 + h2), zeros_c])
    cohesion = np.concatenate([m.cohesion_factor * f_t * strength * half_area, zeros_c])
    tan_friction = np.concatenate([np.full(n_facets, tan_deg(m.friction_angle_deg)),
                                   np.full(n_contacts, spec.plates.friction_coefficient)])
    tan_residual = np.concatenate([np.full(n_facets, tan_deg(m.residual_friction_angle_deg)),
                                   np.full(n_contacts, spec.plates.friction_coefficient)])

    # ---- bodies -----------------------------------------------------------------------
    centroid = np.vstack([mesh.centroid, [[mesh.width / 2, 0.0], [mesh.width / 2, mesh.height]]])
    lever = np.concatenate([np.sqrt(mesh.area), [mesh.width, mesh.width]])
    density = m.density_kg_m3 * 1e-12  # kg/m³ -> t/mm³ (N·s²/mm per mm³)
    mass = density * mesh.area * t
    inertia = density * mesh.polar_moment * t
    real_mass = np.zeros((n_cells + 2, 3))
    real_mass[:n_cells] = np.column_stack([mass, mass, inertia])
    real_mass[n_cells:] = np.inf
    free = np.ones(n_cells + 2, bool)
    free[n_cells:] = False

    lever_a = point - centroid[np.repeat(body_a, 2)]
    lever_b = point - centroid[np.repeat(body_b, 2)]
    offsets, index, is_b = _body_edge_csr(body_a, body_b, n_cells + 2)

    return Network(
        n_cells=n_cells, n_facets=n_facets, centroid=centroid, lever=lever,
        real_mass=real_mass, free=free, body_a=body_a, body_b=body_b, normal=normal,
        kn=kn, ks=ks, law=law, tensile_force=tensile_force,
        yield_deformation=yield_deformation, cohesion=cohesion, tan_friction=tan_friction,
        tan_residual=tan_residual, crack_width_max=m.crack_width_max_mm,
        slip_max=m.shear_slip_max_mm, point=point,
        lever_a=lever_a, lever_b=lever_b, body_edge_offsets=offsets,
        body_edge_index=index, body_edge_is_b=is_b)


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
