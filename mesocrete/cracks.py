"""Measures of a crack pattern: which cracked facets join into one crack, how far the
largest crack reaches, how much of the specimen's height the cracks pass through, and
(where aggregates may crack) how many cracked facets lie inside aggregates.

Pure functions of a mesh and one frame's crack width per facet (Frame.crack_width); a
run's summary (crack_pattern) and the fracture tests judge crack patterns with them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from .geometry.mesh import FACET_AGGREGATE, Mesh
from .mechanics.result import peak_frame

#: An opening that is clearly a crack (mm): a sixth of the paper's w_max = 0.003 mm.
CRACK_THRESHOLD_MM = 5e-4


@dataclass(frozen=True)
class CrackPattern:
    clusters: int             # groups of cracked facets joined end to end
    largest_extent: float     # the largest group's span over the specimen's width or height
    height_coverage: float    # share of horizontal slices (of 20) an open crack crosses

    def as_dict(self) -> dict[str, float]:
        return {"clusters": self.clusters, "largest_extent": round(self.largest_extent, 3),
                "height_coverage": round(self.height_coverage, 3)}


def crack_clusters(mesh: Mesh, crack_width: np.ndarray,
                   threshold: float = CRACK_THRESHOLD_MM) -> tuple[np.ndarray, np.ndarray]:
    """(cracked facet indices, cluster label of each): facets sharing an end vertex join."""
    cracked = np.flatnonzero(crack_width > threshold)
    if len(cracked) == 0:
        return cracked, np.array([], int)
    incidence = sp.coo_matrix(
        (np.ones(2 * len(cracked)),
         (np.repeat(np.arange(len(cracked)), 2), mesh.facet_vertices[cracked].ravel())),
        shape=(len(cracked), len(mesh.vertices))).tocsr()
    _, labels = connected_components(incidence @ incidence.T, directed=False)
    return cracked, labels


def crack_pattern(mesh: Mesh, crack_width: np.ndarray, threshold: float = CRACK_THRESHOLD_MM,
                  height_bins: int = 20) -> CrackPattern:
    cracked, labels = crack_clusters(mesh, crack_width, threshold)
    if len(cracked) == 0:
        return CrackPattern(0, 0.0, 0.0)
    largest = np.argmax(np.bincount(labels))
    points = mesh.facet_endpoints[cracked[labels == largest]].reshape(-1, 2)
    extent = np.ptp(points, axis=0)
    y = mesh.facet_midpoint[cracked, 1]
    slices = np.unique(np.clip((y / mesh.height * height_bins).astype(int),
                               0, height_bins - 1))
    return CrackPattern(
        clusters=int(labels.max() + 1),
        largest_extent=float(max(extent[0] / mesh.width, extent[1] / mesh.height)),
        height_coverage=len(slices) / height_bins)


def first_cracked_frame_before_peak(frames, strain_at_peak: float, peak_stress: float,
                                    above_fraction: float = 0.6,
                                    threshold: float = CRACK_THRESHOLD_MM):
    """The first frame before the peak, above `above_fraction` of the peak stress, with an
    open crack (None if there is none): where 'cracks before the peak' are judged."""
    for frame in frames:
        if (not frame.is_peak and frame.strain < strain_at_peak
                and frame.stress_mpa > above_fraction * peak_stress
                and np.any(frame.crack_width > threshold)):
            return frame
    return None


def aggregate_cracks(mesh: Mesh, crack_width: np.ndarray,
                     threshold: float = CRACK_THRESHOLD_MM) -> dict[str, float]:
    """Cracked facets (opening > threshold), those inside an aggregate (facet kind
    'aggregate': a crack through the stone) and their share of all cracked facets."""
    cracked = crack_width > threshold
    inside = int(np.count_nonzero(cracked & (mesh.facet_kind == FACET_AGGREGATE)))
    total = int(np.count_nonzero(cracked))
    return {"cracked_facets": total, "cracked_aggregate_facets": inside,
            "aggregate_share": round(inside / total, 4) if total else 0.0}


def summary_aggregate_cracks(mesh: Mesh, frames) -> dict[str, dict | None]:
    """aggregate_cracks of the peak frame and of the last frame, for a run's summary."""
    last = frames[-1] if frames else None
    return {name: None if frame is None else
            {"strain": float(frame.strain), **aggregate_cracks(mesh, frame.crack_width)}
            for name, frame in (("peak", peak_frame(frames)), ("last_frame", last))}


def summary_patterns(mesh: Mesh, frames) -> dict[str, dict | None]:
    """The crack patterns of the peak frame and of the last frame, for a run's summary."""
    last = frames[-1] if frames else None
    return {name: None if frame is None else
            {"strain": float(frame.strain), **crack_pattern(mesh, frame.crack_width).as_dict()}
            for name, frame in (("peak", peak_frame(frames)), ("last_frame", last))}
