"""The lab tests (`loading.test`): which rigid plates touch the specimen, how they move,
and what the curve measures (docs/LAB_TESTS.md).

Every test is displacement controlled by one number, the control displacement c (mm):
each driven plate moves by c·drive (its (u, v, θ) per unit c), the other plates stay
fixed, except the biaxial test's lateral plate, which is pushed with a force that holds
σ2 = stress_ratio·σ1 (a servo). The control reaction R = −Σ drive·(force of the springs on
the plate) is the force that does work on c; the curve's stress and strain are the
test's nominal ones, computed from R and c:

  test         plates (contacts)                          stress            strain
  compression  bottom fixed, top down (spec's restraint)   R/(W·t)           c/H
  tension      bottom fixed, top up (glued: elastic)       R/(W·t)           c/H
  splitting    bearing strips of width w at the bottom     2R/(π·D·t)        c/D
               (fixed) and top (down) of the disc
  bending      pin (bonded) and roller (frictionless)      3RS/(2t(d−a)²)    c/d
               supports at ±S/2, frictionless loading head
               at midspan (statically determinate: no arch)
  biaxial      bottom and left fixed, top down, right      R/(W·t)           c/H
               pushed left with σ2·H·t = stress_ratio·σ1·H·t

A plate touches the boundary edges of one side of the mesh; a strip (support, loading
head, bearing strip of width w centred at x_s) only the edges nearest x_s until their
length reaches w, so that its contact is as long as the strip however the cells fall;
each such edge gets a contact of the plate's law, normal
`normal` (from the specimen to the plate).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..geometry.mesh import (SIDE_BOTTOM, SIDE_LEFT, SIDE_NOTCH, SIDE_RIGHT, SIDE_ROUND,
                             SIDE_TOP, Mesh)
from ..spec import SpecimenSpec
from .laws import LAW_CONTACT_BONDED, LAW_CONTACT_FRICTION, LAW_ELASTIC

ROLE_FIXED, ROLE_DRIVEN, ROLE_SERVO = "fixed", "driven", "servo"


@dataclass(frozen=True)
class Plate:
    name: str
    role: str                        # ROLE_FIXED, ROLE_DRIVEN or ROLE_SERVO
    side: int                        # mesh side (SIDE_*) whose edges it touches
    normal: tuple[float, float]      # contact normal, specimen → plate
    law: int                         # contact law (laws.LAW_*)
    friction: float                  # μ of a friction contact
    drive: tuple[float, float, float] = (0.0, 0.0, 0.0)  # (u, v, θ) per unit control
    x_range: tuple[float, float] | None = None           # only edges with midpoint x here
    half_plane: int = 0              # disc strips: +1 upper half, −1 lower half, 0 all


@dataclass(frozen=True)
class Setup:
    test: str
    plates: tuple[Plate, ...]
    stress_area: float               # nominal stress = R / stress_area (mm²)
    strain_length: float             # nominal strain = c / strain_length (mm)
    servo_ratio: float = 0.0         # servo force = servo_ratio · R
    notes: dict = field(default_factory=dict)

    def index(self, role: str) -> list[int]:
        return [k for k, plate in enumerate(self.plates) if plate.role == role]


def _contact_law(spec: SpecimenSpec) -> int:
    return LAW_CONTACT_BONDED if spec.plates.restraint == "bonded" else LAW_CONTACT_FRICTION


def setup_of(spec: SpecimenSpec) -> Setup:
    """The plates and measures of the spec's test."""
    g, t = spec.geometry, spec.geometry.thickness_mm
    width, height = g.width_mm, g.height_mm
    mu = spec.plates.friction_coefficient
    law = _contact_law(spec)
    test = spec.loading.test
    down, up = (0.0, -1.0, 0.0), (0.0, 1.0, 0.0)
    if test == "compression":
        plates = (Plate("bottom", ROLE_FIXED, SIDE_BOTTOM, (0.0, -1.0), law, mu),
                  Plate("top", ROLE_DRIVEN, SIDE_TOP, (0.0, 1.0), law, mu, drive=down))
        return Setup(test, plates, width * t, height)
    if test == "tension":
        plates = (Plate("bottom", ROLE_FIXED, SIDE_BOTTOM, (0.0, -1.0), LAW_ELASTIC, mu),
                  Plate("top", ROLE_DRIVEN, SIDE_TOP, (0.0, 1.0), LAW_ELASTIC, mu, drive=up))
        return Setup(test, plates, width * t, height)
    if test == "splitting":
        radius, half = 0.5 * width, 0.5 * g.bearing_width_mm
        strip = (radius - half, radius + half)
        plates = (Plate("bottom strip", ROLE_FIXED, SIDE_ROUND, (0.0, -1.0), law, mu,
                        x_range=strip, half_plane=-1),
                  Plate("top strip", ROLE_DRIVEN, SIDE_ROUND, (0.0, 1.0), law, mu,
                        drive=down, x_range=strip, half_plane=1))
        return Setup(test, plates, 0.5 * math.pi * width * t, width,
                     notes={"bearing_width_mm": g.bearing_width_mm})
    if test == "bending":
        middle, half = 0.5 * width, 0.5 * g.bearing_width_mm
        left, right = middle - 0.5 * g.span_mm, middle + 0.5 * g.span_mm
        plates = (Plate("pin support", ROLE_FIXED, SIDE_BOTTOM, (0.0, -1.0),
                        LAW_CONTACT_BONDED, 0.0, x_range=(left - half, left + half)),
                  Plate("roller support", ROLE_FIXED, SIDE_BOTTOM, (0.0, -1.0),
                        LAW_CONTACT_FRICTION, 0.0, x_range=(right - half, right + half)),
                  Plate("loading head", ROLE_DRIVEN, SIDE_TOP, (0.0, 1.0),
                        LAW_CONTACT_FRICTION, 0.0, drive=down,
                        x_range=(middle - half, middle + half)))
        ligament = height - g.notch_depth_mm
        return Setup(test, plates, t * ligament**2 / (1.5 * g.span_mm), height,
                     notes={"span_mm": g.span_mm, "ligament_mm": ligament})
    if test == "biaxial":
        plates = (Plate("bottom", ROLE_FIXED, SIDE_BOTTOM, (0.0, -1.0), law, mu),
                  Plate("top", ROLE_DRIVEN, SIDE_TOP, (0.0, 1.0), law, mu, drive=down),
                  Plate("left", ROLE_FIXED, SIDE_LEFT, (-1.0, 0.0), law, mu),
                  Plate("right", ROLE_SERVO, SIDE_RIGHT, (1.0, 0.0), law, mu,
                        drive=(-1.0, 0.0, 0.0)))
        # σ2·H·t = ratio·σ1·H·t = ratio·(R/(W·t))·H·t
        return Setup(test, plates, width * t, height,
                     servo_ratio=spec.loading.stress_ratio * height / width)
    raise ValueError(f"unknown test {test!r}")


def plate_edges(setup: Setup, mesh: Mesh) -> np.ndarray:
    """(n_boundary_edges,) int64: the plate each boundary edge touches, −1 for none (in
    the order of setup.plates; an edge touches at most one plate)."""
    of_edge = np.full(len(mesh.boundary_cell), -1, dtype=np.int64)
    midpoint = mesh.boundary_endpoints.mean(axis=1)
    length = mesh.boundary_length
    for k, plate in enumerate(setup.plates):
        touches = (mesh.boundary_side == plate.side) & (of_edge < 0)
        if plate.half_plane:
            touches &= plate.half_plane * (midpoint[:, 1] - 0.5 * mesh.height) > 0
        if plate.x_range is not None:
            # a strip: the edges nearest its middle until they cover its width (at least
            # one edge, however coarse the cells)
            lo, hi = plate.x_range
            candidates = np.flatnonzero(touches)
            order = candidates[np.argsort(np.abs(midpoint[candidates, 0] - 0.5 * (lo + hi)),
                                          kind="stable")]
            covered = np.cumsum(length[order])
            count = int(np.searchsorted(covered, hi - lo)) + 1
            touches = np.zeros_like(touches)
            touches[order[:count]] = True
        of_edge[touches] = k
    missing = [plate.name for k, plate in enumerate(setup.plates) if not (of_edge == k).any()]
    if missing:
        raise ValueError(f"no boundary edge under the {', '.join(missing)} (the cells are "
                         "coarse for the plate's width: use a smaller cell_size_mm or a "
                         "wider geometry.bearing_width_mm)")
    return of_edge


def plate_drawings(setup: Setup, mesh: Mesh) -> list[dict]:
    """Rectangles (x, y, width, height in mm) of each plate for drawing, with its name
    and role: the extent of its contact edges, drawn outside the specimen."""
    thickness = 0.06 * max(min(mesh.width, mesh.height), 1e-9)
    of_edge = plate_edges(setup, mesh)
    drawings = []
    for k, plate in enumerate(setup.plates):
        points = mesh.boundary_endpoints[of_edge == k].reshape(-1, 2)
        (x0, y0), (x1, y1) = points.min(axis=0), points.max(axis=0)
        if plate.side in (SIDE_LEFT, SIDE_RIGHT):
            x = x0 - thickness if plate.side == SIDE_LEFT else x1
            rect = {"x": x, "y": y0, "width": thickness, "height": y1 - y0}
        else:
            y = y0 - thickness if plate.normal[1] < 0 else y1
            if plate.x_range is None and mesh.shape == "rectangle":
                overhang = 0.1 * mesh.width
                x0, x1 = x0 - overhang, x1 + overhang
            rect = {"x": x0, "y": y, "width": x1 - x0, "height": thickness}
        drawings.append({"name": plate.name, "role": plate.role,
                         **{key: round(float(value), 4) for key, value in rect.items()}})
    return drawings


def cmod_cells(mesh: Mesh) -> tuple[int, int, float] | None:
    """Bending: the bottom boundary cells on either side of the notch mouth and the
    notch's x; CMOD is the opening between their points on the bottom face there. The
    sides are the centroids' (as the notch cut decides them: a cell whose centroid is
    right of the notch may have a bottom edge reaching left of it)."""
    if mesh.notch is None:
        return None
    x = mesh.notch[0]
    cells = np.unique(mesh.boundary_cell[mesh.boundary_side == SIDE_BOTTOM])
    centre = mesh.centroid[cells, 0]
    left, right = cells[centre < x], cells[centre > x]
    if not len(left) or not len(right):
        return None
    return (int(left[np.argmax(mesh.centroid[left, 0])]),
            int(right[np.argmin(mesh.centroid[right, 0])]), float(x))
