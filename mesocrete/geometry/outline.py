"""The specimen's outline: a rectangle (every test but splitting) or a disc (splitting).

The tessellation closes the boundary cells by mirroring the nuclei near the outline
(voronoi.py): across the four edges of a rectangle, radially across the circle of a disc
(p → c + (2R − ρ)·ê: the bisector of a nucleus and its image is the tangent at the
outline, so the disc's outline is the polygon of those tangents, within s²/(8R) of the
circle for boundary cells of size s). The outline also names the side each boundary
edge lies on and gives the centroid's distance to it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .mesh import SIDE_BOTTOM, SIDE_LEFT, SIDE_RIGHT, SIDE_ROUND, SIDE_TOP

#: Vertices closer than this × max(W, H) to an edge line are snapped onto it (-).
SNAP_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Rectangle:
    width: float
    height: float
    shape = "rectangle"

    @property
    def area(self) -> float:
        return self.width * self.height

    def mirror(self, nuclei: np.ndarray, band: float) -> np.ndarray:
        """Mirror images of the nuclei within `band` (mm) of each edge, (n_mirrors, 2)."""
        x, y = nuclei[:, 0], nuclei[:, 1]
        w, h = self.width, self.height
        images = [np.column_stack([-x[x < band], y[x < band]]),
                  np.column_stack([2.0 * w - x[w - x < band], y[w - x < band]]),
                  np.column_stack([x[y < band], -y[y < band]]),
                  np.column_stack([x[h - y < band], 2.0 * h - y[h - y < band]])]
        return np.concatenate(images)

    def outside(self, vertices: np.ndarray) -> np.ndarray:
        snap = SNAP_TOLERANCE * max(self.width, self.height)
        x, y = vertices[:, 0], vertices[:, 1]
        return ~((x >= -snap) & (x <= self.width + snap)
                 & (y >= -snap) & (y <= self.height + snap))

    def snap(self, vertices: np.ndarray) -> None:
        """Put vertices within the tolerance of an edge line exactly on it (in place)."""
        snap = SNAP_TOLERANCE * max(self.width, self.height)
        for column, high in ((0, self.width), (1, self.height)):
            values = vertices[:, column]
            values[np.abs(values) <= snap] = 0.0
            values[np.abs(values - high) <= snap] = high

    def sides(self, p: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Side code of each boundary edge p→q; −1 where an edge is on no side."""
        side = np.full(len(p), -1, dtype=np.int8)
        side[(p[:, 1] == 0.0) & (q[:, 1] == 0.0)] = SIDE_BOTTOM
        side[(p[:, 0] == self.width) & (q[:, 0] == self.width)] = SIDE_RIGHT
        side[(p[:, 1] == self.height) & (q[:, 1] == self.height)] = SIDE_TOP
        side[(p[:, 0] == 0.0) & (q[:, 0] == 0.0)] = SIDE_LEFT
        return side

    def along(self, side: np.ndarray, midpoint: np.ndarray) -> np.ndarray:
        """Position of each boundary edge along its side (for a stable order)."""
        return np.where((side == SIDE_BOTTOM) | (side == SIDE_TOP),
                        midpoint[:, 0], midpoint[:, 1])


@dataclass(frozen=True)
class Disc:
    """The disc of diameter `width` inscribed in the width × width square."""

    width: float
    shape = "disc"

    @property
    def height(self) -> float:
        return self.width

    @property
    def radius(self) -> float:
        return 0.5 * self.width

    @property
    def center(self) -> np.ndarray:
        return np.array([self.radius, self.radius])

    @property
    def area(self) -> float:
        return math.pi * self.radius**2

    def mirror(self, nuclei: np.ndarray, band: float) -> np.ndarray:
        relative = nuclei - self.center
        rho = np.hypot(relative[:, 0], relative[:, 1])
        near = rho > self.radius - band
        scale = (2.0 * self.radius - rho[near]) / rho[near]
        return self.center + relative[near] * scale[:, None]

    def outside(self, vertices: np.ndarray) -> np.ndarray:
        # tangent-polygon vertices lie slightly outside the circle (s²/(8R)); a cell
        # reaching beyond a few cell sizes is open
        relative = vertices - self.center
        return np.hypot(relative[:, 0], relative[:, 1]) > 1.25 * self.radius

    def snap(self, vertices: np.ndarray) -> None:
        return None

    def sides(self, p: np.ndarray, q: np.ndarray) -> np.ndarray:
        return np.full(len(p), SIDE_ROUND, dtype=np.int8)

    def along(self, side: np.ndarray, midpoint: np.ndarray) -> np.ndarray:
        relative = midpoint - self.center
        return np.arctan2(relative[:, 1], relative[:, 0])


Outline = Rectangle | Disc


def outline_of(shape: str, width: float, height: float) -> Outline:
    return Disc(width) if shape == "disc" else Rectangle(width, height)
