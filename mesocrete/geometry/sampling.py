"""Voronoi nuclei: Poisson-disk points with a minimum spacing (paper §2.1 steps 2–3).

Bridson's algorithm ("Fast Poisson disk sampling in arbitrary dimensions", 2007) with a
background grid of cell size r/√2, so that each grid cell holds at most one point and a
candidate is checked against the 5×5 block of grid cells around it. The whole loop is one
numba kernel, seeded inside itself so that the points depend only on the seed (numba's
generator is separate from NumPy's).

Spacing. A Bridson sample with 30 attempts per active point is close to maximal; its
density was measured (see `calibrate_density` and the numbers below) as

    n ≈ DENSITY · A / r² + EDGE_DENSITY · P / r

for nuclei confined to a rectangle of area A and perimeter P. The edge term is there
because a point near the rectangle's edge has fewer neighbours, so the band along the
edge is denser than the interior. `spacing_for_cell_size` inverts this relation so that
the mean Voronoi cell area of the whole specimen is the requested cell size squared.

Nuclei are kept at least r/2 from the specimen edges: with the edges acting as mirrors
(see voronoi.py) a nucleus and its mirror image are then at least r apart, every cell
contains the disk of radius r/2 around its nucleus, and no boundary cell is a sliver.
"""

from __future__ import annotations

import math

import numba
import numpy as np

#: Candidates tried around an active point before it is retired (Bridson's k).
N_ATTEMPTS = 30

#: Darts thrown into each grid cell left empty by the growth (gap filling).
N_FILL_ATTEMPTS = 4

#: Measured interior density of the sample: points per r² (r = minimum spacing). A
#: maximal random packing reaches about 0.69; Bridson with k = 30, candidates uniform
#: in the annulus r..2r and 4 gap-filling darts per empty grid cell stops short of
#: maximal. `calibrate_density()` (8 seeds, 400r × 400r and 20r × 2000r domains) gave
#: 0.62345, and 0.62357 with 300r squares.
DENSITY = 0.6235

#: Measured excess of points per unit length of the domain's perimeter, per r
#: (from the same calibration, on elongated domains): 0.1686 / 0.1675.
EDGE_DENSITY = 0.168


@numba.njit(cache=True)
def _is_far(x, y, points, grid, nx, ny, x0, y0, cell, spacing2):
    """True if (x, y) is in a free grid cell and at least the spacing from every point."""
    gx = min(int((x - x0) / cell), nx - 1)
    gy = min(int((y - y0) / cell), ny - 1)
    if grid[gy * nx + gx] >= 0:
        return False
    for jy in range(max(gy - 2, 0), min(gy + 3, ny)):
        for jx in range(max(gx - 2, 0), min(gx + 3, nx)):
            other = grid[jy * nx + jx]
            if other >= 0:
                dx = points[other, 0] - x
                dy = points[other, 1] - y
                if dx * dx + dy * dy < spacing2:
                    return False
    return True


@numba.njit(cache=True)
def _insert(x, y, points, grid, nx, ny, x0, y0, cell, n_points):
    gx = min(int((x - x0) / cell), nx - 1)
    gy = min(int((y - y0) / cell), ny - 1)
    points[n_points, 0] = x
    points[n_points, 1] = y
    grid[gy * nx + gx] = n_points


@numba.njit(cache=True)
def _grow(points, n_points, active, n_active, grid, nx, ny, x0, y0, width, height, cell,
          spacing, n_attempts, max_points):
    """Bridson's growth from the active points; returns the new number of points."""
    spacing2 = spacing * spacing
    while n_active > 0 and n_points < max_points:
        slot = np.random.randint(0, n_active)
        origin = active[slot]
        px = points[origin, 0]
        py = points[origin, 1]
        found = False
        for _ in range(n_attempts):
            # Uniform in the annulus r ≤ ρ < 2r by area.
            rho = spacing * math.sqrt(1.0 + 3.0 * np.random.random())
            angle = 2.0 * math.pi * np.random.random()
            x = px + rho * math.cos(angle)
            y = py + rho * math.sin(angle)
            if x < x0 or x >= x0 + width or y < y0 or y >= y0 + height:
                continue
            if _is_far(x, y, points, grid, nx, ny, x0, y0, cell, spacing2):
                _insert(x, y, points, grid, nx, ny, x0, y0, cell, n_points)
                active[n_active] = n_points
                n_points += 1
                n_active += 1
                found = True
                break
        if not found:
            n_active -= 1
            active[slot] = active[n_active]
    return n_points


@numba.njit(cache=True)
def _poisson_disk(x0, y0, width, height, spacing, n_attempts, n_fill_attempts, seed,
                  max_points):
    """Bridson sampling of the rectangle [x0, x0+width) × [y0, y0+height).

    After the growth from the first point stops, every still-empty grid cell gets
    n_fill_attempts darts; one that lands restarts the growth from there. This fills the
    gaps the growth leaves behind (badly so in strips narrower than 2r, where most of
    the annulus falls outside the domain). Returns (n_points, 2) float64 positions (mm),
    no two closer than `spacing`.
    """
    np.random.seed(seed)
    cell = spacing / math.sqrt(2.0)
    nx = max(1, int(math.ceil(width / cell)))
    ny = max(1, int(math.ceil(height / cell)))
    grid = np.full(nx * ny, -1, dtype=np.int64)
    points = np.empty((max_points, 2), dtype=np.float64)
    active = np.empty(max_points, dtype=np.int64)
    spacing2 = spacing * spacing

    _insert(x0 + np.random.random() * width, y0 + np.random.random() * height,
            points, grid, nx, ny, x0, y0, cell, 0)
    active[0] = 0
    n_points = _grow(points, 1, active, 1, grid, nx, ny, x0, y0, width, height, cell,
                     spacing, n_attempts, max_points)
    for g in range(nx * ny):
        if grid[g] >= 0:
            continue
        gx = g % nx
        gy = g // nx
        for _ in range(n_fill_attempts):
            x = x0 + (gx + np.random.random()) * cell
            y = y0 + (gy + np.random.random()) * cell
            if x >= x0 + width or y >= y0 + height:
                continue
            if _is_far(x, y, points, grid, nx, ny, x0, y0, cell, spacing2):
                _insert(x, y, points, grid, nx, ny, x0, y0, cell, n_points)
                active[0] = n_points
                n_points = _grow(points, n_points + 1, active, 1, grid, nx, ny, x0, y0,
                                 width, height, cell, spacing, n_attempts, max_points)
                break
    return points[:n_points].copy()


def poisson_disk(x0: float, y0: float, width: float, height: float, spacing: float,
                 seed: int, n_attempts: int = N_ATTEMPTS,
                 n_fill_attempts: int = N_FILL_ATTEMPTS) -> np.ndarray:
    """Poisson-disk points in [x0, x0+width) × [y0, y0+height), spacing ≥ `spacing` (mm).

    Returns (n_points, 2) float64 positions (mm). Deterministic in `seed`.
    """
    if spacing <= 0 or width < 0 or height < 0:
        raise ValueError(f"bad sampling domain: {width} × {height} mm, spacing {spacing}")
    # Hexagonal packing (area √3/2·r² per point) is the densest possible; the r/2 halo
    # accounts for points on the domain edge.
    max_points = int((width + spacing) * (height + spacing) / (0.866 * spacing**2)) + 16
    return _poisson_disk(float(x0), float(y0), float(width), float(height), float(spacing),
                         int(n_attempts), int(n_fill_attempts), int(seed), max_points)


def expected_points(width: float, height: float, spacing: float) -> float:
    """Expected number of nuclei in a width × height (mm) domain at minimum spacing r."""
    return DENSITY * width * height / spacing**2 + EDGE_DENSITY * 2.0 * (width + height) / spacing


def edge_margin(spacing: float, width: float, height: float) -> float:
    """Distance (mm) kept between nuclei and the specimen edges: r/2, but never more than
    a quarter of the smaller side (only reached with a handful of cells)."""
    return min(0.5 * spacing, 0.25 * min(width, height))


def spacing_for_cell_size(width: float, height: float, cell_size: float) -> float:
    """Minimum spacing r (mm) giving a mean cell area of cell_size² over the specimen.

    Solves expected_points(W − 2m, H − 2m, r) = W·H / cell_size² for r, with m = the
    edge margin; the count is monotone in r, so bisection is safe.
    """
    target = width * height / cell_size**2
    lo, hi = 1e-3 * cell_size, 10.0 * cell_size
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        margin = edge_margin(mid, width, height)
        count = expected_points(width - 2 * margin, height - 2 * margin, mid)
        if count > target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def sample_nuclei(width: float, height: float, cell_size: float, seed: int) -> tuple[np.ndarray, float]:
    """Nuclei for a width × height (mm) specimen with mean cell size `cell_size` (mm).

    Returns ((n_cells, 2) float64 positions in mm, minimum spacing r in mm).
    """
    spacing = spacing_for_cell_size(width, height, cell_size)
    margin = edge_margin(spacing, width, height)
    points = poisson_disk(margin, margin, width - 2 * margin, height - 2 * margin, spacing, seed)
    return points, spacing


def calibrate_density(n_seeds: int = 8, size: float = 400.0) -> tuple[float, float]:
    """Measure (DENSITY, EDGE_DENSITY) at r = 1: a square `size` × `size` domain gives the
    interior density, thin strips the edge excess. Used to set the module constants."""
    counts_square = [len(poisson_disk(0, 0, size, size, 1.0, s)) for s in range(n_seeds)]
    strip_w, strip_h = 20.0, 2000.0
    counts_strip = [len(poisson_disk(0, 0, strip_w, strip_h, 1.0, s)) for s in range(n_seeds)]
    # n = D·A + E·P for both shapes: two equations, two unknowns.
    a1, p1, n1 = size * size, 4 * size, float(np.mean(counts_square))
    a2, p2, n2 = strip_w * strip_h, 2 * (strip_w + strip_h), float(np.mean(counts_strip))
    matrix = np.array([[a1, p1], [a2, p2]])
    density, edge = np.linalg.solve(matrix, np.array([n1, n2]))
    return float(density), float(edge)


def sample_disc_nuclei(diameter: float, cell_size: float, seed: int) -> tuple[np.ndarray, float]:
    """Nuclei for the disc of diameter `diameter` (mm) inscribed in the square [0, D]²,
    with mean cell size `cell_size` (mm): the square's sample, kept within R − r/2 of
    the centre (the same margin as at a straight edge). The clipped sample has no edge
    excess (its points near the circle are interior points of the square's sample), so
    the count is DENSITY·π(R − r/2)²/r²."""
    radius = 0.5 * diameter
    target = math.pi * radius**2 / cell_size**2
    lo, hi = 1e-3 * cell_size, 10.0 * cell_size
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        inner = radius - edge_margin(mid, diameter, diameter)
        if DENSITY * math.pi * inner**2 / mid**2 > target:
            lo = mid
        else:
            hi = mid
    spacing = 0.5 * (lo + hi)
    margin = edge_margin(spacing, diameter, diameter)
    points = poisson_disk(margin, margin, diameter - 2 * margin, diameter - 2 * margin,
                          spacing, seed)
    rho = np.hypot(points[:, 0] - radius, points[:, 1] - radius)
    return points[rho < radius - margin], spacing
