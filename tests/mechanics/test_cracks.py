"""The crack-pattern measures (mesocrete.cracks) on hand-made crack fields of a real mesh,
where the right answer is known from the facets chosen."""

from __future__ import annotations

import numpy as np
import pytest

from mesocrete.cracks import (CRACK_THRESHOLD_MM, crack_clusters, crack_pattern,
                              summary_patterns)
from mesocrete.geometry import build_mesh
from mesocrete.mechanics.result import Frame

from .conftest import small_spec

OPEN = 10 * CRACK_THRESHOLD_MM


@pytest.fixture(scope="module")
def mesh():
    return build_mesh(small_spec())


def _width(mesh, facets):
    width = np.zeros(mesh.n_facets, np.float32)
    width[list(facets)] = OPEN
    return width


def test_no_open_facet_is_no_crack(mesh):
    width = np.full(mesh.n_facets, CRACK_THRESHOLD_MM, np.float32)  # at, not above
    assert crack_pattern(mesh, width).clusters == 0
    assert crack_pattern(mesh, width).height_coverage == 0.0


def test_facets_sharing_a_vertex_are_one_crack_and_apart_two(mesh):
    first = 0
    shared = set(mesh.facet_vertices[first])
    neighbour = next(f for f in range(1, mesh.n_facets)
                     if shared & set(mesh.facet_vertices[f]))
    touching = set(mesh.facet_vertices[first]) | set(mesh.facet_vertices[neighbour])
    far = next(f for f in range(mesh.n_facets)
               if not touching & set(mesh.facet_vertices[f]))
    assert crack_pattern(mesh, _width(mesh, [first, neighbour])).clusters == 1
    cracked, labels = crack_clusters(mesh, _width(mesh, [first, neighbour, far]))
    assert sorted(cracked) == sorted([first, neighbour, far])
    assert len(set(labels)) == 2


def test_every_facet_open_is_one_crack_through_the_whole_specimen(mesh):
    pattern = crack_pattern(mesh, np.full(mesh.n_facets, OPEN, np.float32))
    assert pattern.clusters == 1
    assert pattern.largest_extent == pytest.approx(1.0, abs=0.15)
    assert pattern.height_coverage == 1.0


def test_a_band_across_the_middle_spans_the_width_and_few_slices(mesh):
    # Facets in a 4 mm strip at mid-height: they connect across the 20 mm width.
    middle = np.abs(mesh.facet_midpoint[:, 1] - mesh.height / 2) < 2.0
    pattern = crack_pattern(mesh, _width(mesh, np.flatnonzero(middle)))
    assert pattern.clusters == 1
    assert pattern.largest_extent > 0.8          # across the width (20 mm of 20)
    assert pattern.height_coverage <= 3 / 20     # 4 mm of 40 mm: two or three slices


def test_a_run_summary_holds_the_patterns_of_its_peak_and_last_frames(mesh):
    shape = (mesh.n_cells, 3)
    peak = Frame(0, 0.001, 20.0, _width(mesh, [0]), np.zeros(shape, np.float32), is_peak=True)
    everywhere = np.full(mesh.n_facets, OPEN, np.float32)
    last = Frame(1, 0.002, 8.0, everywhere, np.zeros(shape, np.float32))
    patterns = summary_patterns(mesh, [peak, last])
    assert patterns["peak"] == {"strain": 0.001, "clusters": 1,
                                **crack_pattern(mesh, peak.crack_width).as_dict()}
    assert patterns["last_frame"]["height_coverage"] == 1.0
    assert summary_patterns(mesh, []) == {"peak": None, "last_frame": None}
