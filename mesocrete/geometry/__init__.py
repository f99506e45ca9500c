"""Geometry: SpecimenSpec → bounded Voronoi Mesh with graded aggregates (paper §2).

One job per module: sampling (nuclei), voronoi (bounded tessellation), cells (mass
properties), facets (neighbour edges), aggregates (grading and placement), builder
(orchestration and report), mesh (the Mesh contract).
"""

from .builder import MIN_CELL_AREA_RATIO, build_mesh, mesh_from_nuclei
from .mesh import Mesh

__all__ = ["Mesh", "build_mesh", "mesh_from_nuclei", "MIN_CELL_AREA_RATIO"]
