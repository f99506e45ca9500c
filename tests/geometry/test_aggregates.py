"""Aggregate planning and placement (paper §2.1 step 6)."""

import math

import numpy as np
import pytest

from mesocrete import preset
from mesocrete.geometry import build_mesh
from mesocrete.geometry.aggregates import plan_counts
from mesocrete.geometry.mesh import (FACET_AGGREGATE, FACET_INTERFACE, FACET_MORTAR,
                                     PHASE_AGGREGATE, PHASE_MORTAR)
from mesocrete.spec import JSCE_GRADING, SpecimenSpec


def with_aggregates(spec: SpecimenSpec, **changes) -> SpecimenSpec:
    data = spec.model_dump()
    data["aggregates"].update(changes)
    return SpecimenSpec.model_validate(data)


@pytest.mark.parametrize("name", ["C1", "C2", "C3", "C4", "C5"])
def test_planned_total_is_within_half_a_smallest_aggregate_of_the_target(name):
    spec = preset(name)
    target = 0.38 * spec.geometry.area_mm2
    plans = plan_counts(list(JSCE_GRADING), target)
    assert [p.diameter_mm for p in plans] == sorted((d for d, _ in JSCE_GRADING), reverse=True)
    planned_area = sum(p.planned * p.nominal_area for p in plans)
    assert abs(planned_area - target) <= 0.5 * math.pi * 6.0**2 / 4 + 1e-9


def test_plan_for_c3_by_hand():
    # 25 × 50 mm, 0.38 → 475 mm²; 20 mm: 71.25 mm² → 0 (carry 71.25); 18 mm: 52.25 +
    # 71.25 = 123.5 → 0; 16 mm: 52.25 + 123.5 = 175.75 / 201.06 → 1 (carry −25.3) ...
    plans = plan_counts(list(JSCE_GRADING), 475.0)
    assert [p.planned for p in plans] == [0, 0, 1, 0, 1, 0, 2, 2]


def test_boundary_cells_stay_mortar_and_aggregates_do_not_share_cells(c1_mesh):
    m = c1_mesh
    assert (m.phase[m.on_boundary] == PHASE_MORTAR).all()
    assert ((m.aggregate >= 0) == (m.phase == PHASE_AGGREGATE)).all()
    # aggregate ids are 0..n-1, every aggregate has cells, and each cell has one id
    assert np.array_equal(np.unique(m.aggregate[m.aggregate >= 0]), np.arange(m.n_aggregates))
    assert (m.aggregate[m.aggregate_center_cell] == np.arange(m.n_aggregates)).all()


def test_each_aggregate_is_a_connected_cluster_within_its_radius(c1_mesh):
    m = c1_mesh
    fill = preset("C1").aggregates.min_cluster_fill
    inside = m.facet_kind == FACET_AGGREGATE
    for k in range(m.n_aggregates):
        cells = np.flatnonzero(m.aggregate == k)
        centre = m.centroid[m.aggregate_center_cell[k]]
        radius = 0.5 * m.aggregate_diameter[k]
        assert (np.linalg.norm(m.centroid[cells] - centre, axis=1) < radius).all()
        assert m.area[cells].sum() >= fill * math.pi * radius**2
        # connected through the aggregate's own facets
        links = m.facet_cells[inside & (m.aggregate[m.facet_cells[:, 0]] == k)]
        reached, frontier = {int(m.aggregate_center_cell[k])}, [int(m.aggregate_center_cell[k])]
        while frontier:
            c = frontier.pop()
            for a, b in links[(links[:, 0] == c) | (links[:, 1] == c)].tolist():
                for n in (a, b):
                    if n not in reached:
                        reached.add(n)
                        frontier.append(n)
        assert reached == set(cells.tolist())


def test_facet_kinds_follow_the_phases(c2_mesh):
    m = c2_mesh
    a, b = m.aggregate[m.facet_cells[:, 0]], m.aggregate[m.facet_cells[:, 1]]
    expected = np.where((a < 0) & (b < 0), FACET_MORTAR,
                        np.where((a >= 0) & (a == b), FACET_AGGREGATE, FACET_INTERFACE))
    np.testing.assert_array_equal(m.facet_kind, expected)
    assert {FACET_MORTAR, FACET_AGGREGATE, FACET_INTERFACE} == set(m.facet_kind.tolist())


@pytest.mark.parametrize("fixture", ["c1_mesh", "c2_mesh"])
def test_c1_c2_reach_the_target_fraction_and_the_planned_counts(fixture, request):
    m = request.getfixturevalue(fixture)
    stats = m.stats
    assert stats["target_area_fraction"] == 0.38
    assert abs(stats["achieved_area_fraction"] - 0.38) < 0.03
    achieved = m.area[m.phase == PHASE_AGGREGATE].sum() / (m.width * m.height)
    assert stats["achieved_area_fraction"] == pytest.approx(achieved)
    assert [c["diameter_mm"] for c in stats["classes"]] == [20, 18, 16, 14, 12, 10, 8, 6]
    for c in stats["classes"]:
        assert c["placed"] == c["planned"]
        assert (m.aggregate_diameter == c["diameter_mm"]).sum() == c["placed"]
    assert stats["n_aggregates"] == m.n_aggregates == sum(c["planned"] for c in stats["classes"])
    assert stats["warnings"] == []


def test_stats_are_json_able_and_complete(c2_mesh):
    import json
    stats = json.loads(json.dumps(c2_mesh.stats, allow_nan=False))
    for key in ("target_area_fraction", "achieved_area_fraction", "classes", "n_cells",
                "n_facets", "n_aggregates", "min_cell_area_ratio", "mean_cell_size_mm",
                "warnings"):
        assert key in stats
    assert stats["n_cells"] == c2_mesh.n_cells and stats["n_facets"] == c2_mesh.n_facets
    assert stats["mean_cell_size_mm"] == pytest.approx(2.0, rel=0.02)


def test_c3_reports_what_it_cannot_reach(c3_mesh):
    warnings = c3_mesh.stats["warnings"]
    assert any("no 20 mm aggregate planned" in w for w in warnings)
    classes = {c["diameter_mm"]: c for c in c3_mesh.stats["classes"]}
    assert classes[20.0]["planned"] == 0


def test_count_shortfall_is_reported_not_fatal():
    # Three 20 mm stones (0.7 × 1250 mm² / 314 mm²) cannot fit in the interior of a
    # 25 × 50 mm specimen: the placement tries every candidate once and reports.
    spec = with_aggregates(preset("C3"), area_fraction=0.7,
                           grading=[{"diameter_mm": 20.0, "percent": 100.0}])
    stats = build_mesh(spec).stats
    (only,) = stats["classes"]
    assert only["planned"] == 3 and only["placed"] < 3
    assert any(f"placed {only['placed']} of 3 planned" in w for w in stats["warnings"])
    assert any("cannot reach area fraction 0.7" in w for w in stats["warnings"])


def test_aggregate_that_needs_boundary_cells_is_never_placed():
    # A 25 mm stone in a 25 mm wide specimen covers the full circle only with boundary
    # cells, which stay mortar: with min_cluster_fill = 1 no candidate is accepted.
    spec = with_aggregates(preset("C3"), min_cluster_fill=1.0,
                           grading=[{"diameter_mm": 25.0, "percent": 100.0}])
    m = build_mesh(spec)
    assert m.n_aggregates == 0 and (m.phase == PHASE_MORTAR).all()
    assert m.stats["classes"][0]["placed"] == 0 and m.stats["warnings"]


def test_disabled_aggregates_give_a_mortar_specimen():
    m = build_mesh(with_aggregates(preset("C2"), enabled=False))
    assert (m.phase == PHASE_MORTAR).all() and (m.aggregate == -1).all()
    assert (m.facet_kind == FACET_MORTAR).all()
    assert m.n_aggregates == 0 and m.stats["classes"] == []
    assert m.stats["achieved_area_fraction"] == 0.0


def test_min_cluster_fill_is_honoured():
    loose = build_mesh(with_aggregates(preset("C2"), min_cluster_fill=0.3))
    strict = build_mesh(with_aggregates(preset("C2"), min_cluster_fill=0.95))
    for m, fill in ((loose, 0.3), (strict, 0.95)):
        for k in range(m.n_aggregates):
            area = m.area[m.aggregate == k].sum()
            assert area >= fill * math.pi * m.aggregate_diameter[k] ** 2 / 4
