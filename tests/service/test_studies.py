"""Parameter studies through the API, run by a real RQ worker (SQLite and PostgreSQL)."""

from __future__ import annotations

import numpy as np
import pytest

from mesocrete.spec import SpecimenSpec
from mesocrete.studies.grid import convergence_grid

from .conftest import SMALL_SPEC, spec_variant


def _study(service, body: dict) -> dict:
    response = service.client.post("/api/studies", json=body)
    assert response.status_code == 202, response.text
    return response.json()


def test_seed_study_fans_out_and_reuses_the_archive(service):
    spec = spec_variant(SMALL_SPEC)
    submitted = _study(service, {"kind": "seeds", "spec": spec, "seeds": [1, 2, 3],
                                 "name": "scatter"})
    assert [p["label"] for p in submitted["points"]] == ["seed 1", "seed 2", "seed 3"]
    assert all(not p["run"]["cached"] for p in submitted["points"])
    service.burst()
    study = service.client.get(submitted["url"]).json()
    assert study["count"] == study["finished"] == 3
    strengths = [run["summary"]["peak_stress_mpa"] for run in study["runs"]]
    assert len(set(strengths)) == 3  # three different aggregate/cell layouts
    stats = study["statistics"]["strength_mpa"]
    assert stats["n"] == 3 and stats["mean"] == pytest.approx(sum(strengths) / 3)
    assert stats["min"] == min(strengths) and stats["max"] == max(strengths)
    assert stats["sd"] == pytest.approx(float(np.std(strengths, ddof=1)))
    assert study["statistics"]["strain_at_peak"]["n"] == 3
    again = _study(service, {"kind": "seeds", "spec": spec, "seeds": [1, 2, 3]})
    assert all(p["run"]["cached"] for p in again["points"])
    assert {p["run"]["id"] for p in again["points"]} == {r["id"] for r in study["runs"]}


def test_sweep_of_the_tensile_strength_raises_the_strength(service):
    # One fixed layout: the ratio scatters with it (1.37–1.67 over seeds 0–11 of this
    # specimen, 1.29 for one random seed), so a random seed made the test flaky.
    spec = {**SMALL_SPEC, "geometry": {**SMALL_SPEC["geometry"], "seed": 0}}
    submitted = _study(service, {"kind": "sweep", "spec": spec,
                                 "parameter": "materials.mortar.tensile_strength_mpa",
                                 "values": [2.0, 4.0]})
    service.burst()
    runs = service.client.get(submitted["url"]).json()["runs"]
    by_label = {r["label"]: r["summary"]["peak_stress_mpa"] for r in runs}
    weak = by_label["materials.mortar.tensile_strength_mpa = 2"]
    strong = by_label["materials.mortar.tensile_strength_mpa = 4"]
    assert strong > 1.3 * weak


@pytest.mark.parametrize("body, message", [
    ({"parameter": "materials.mortar.colour", "values": [1.0]}, "not a numeric field"),
    ({"parameter": "geometry.width_mm", "values": [-3.0]}, "geometry.width_mm = -3"),
    ({"parameter": "geometry.width_mm", "values": []}, "needs a parameter and values"),
])
def test_bad_sweeps_are_refused(service, body, message):
    response = service.client.post("/api/studies",
                                   json={"kind": "sweep", "spec": SMALL_SPEC, **body})
    assert response.status_code == 422
    assert message in response.text


def test_convergence_study_reports_errors_against_its_references(service):
    spec = spec_variant(SMALL_SPEC)
    grid = convergence_grid(SpecimenSpec.model_validate(spec), quick=True)
    submitted = _study(service, {"kind": "convergence", "spec": spec, "quick": True})
    assert [p["label"] for p in submitted["points"]] == [p.label for p in grid.points]
    service.burst()
    study = service.client.get(submitted["url"]).json()
    assert study["finished"] == study["count"] == len(grid.points)
    by_label = {r["label"]: r for r in study["runs"]}
    reference = by_label["solver reference"]
    assert reference["errors"]["strength_error"] == 0.0
    assert all(r["errors"] is not None for r in study["runs"])
    strength_errors = [r["errors"]["strength_error"] for r in study["runs"]]
    assert all(e is not None and e >= 0.0 for e in strength_errors)
    assert max(strength_errors) > 0.0  # other settings give other answers
    mesh_reference = next(r for r in study["runs"] if "mesh reference" in r["roles"])
    assert mesh_reference["errors"]["strength_error"] == 0.0
    # The Pareto front of each question, recomputed from the errors and times the API
    # reports: sorted by time, each run more accurate than every faster one.
    metric = {"modulus": "modulus_error", "peak": "strength_error", "full": "curve_error"}
    for question, key in metric.items():
        ranked = sorted((r for r in study["runs"] if r["errors"][key] is not None),
                        key=lambda r: (r["times"][question], r["errors"][key]))
        front, best = [], float("inf")
        for run in ranked:
            if run["errors"][key] < best:
                front.append(run["label"])
                best = run["errors"][key]
        assert study["pareto"][question] == front, question


def test_unknown_study_is_404(service):
    assert service.client.get("/api/studies/nope").status_code == 404


def test_studies_are_listed_newest_first_with_their_progress(service):
    spec = spec_variant(SMALL_SPEC)
    seeds = _study(service, {"kind": "seeds", "spec": spec, "seeds": [5, 6], "name": "listed seeds"})
    sweep = _study(service, {"kind": "sweep", "spec": spec, "name": "listed sweep",
                             "parameter": "materials.mortar.tensile_strength_mpa",
                             "values": [3.0]})
    page = service.client.get("/api/studies", params={"limit": 2}).json()
    assert [s["id"] for s in page["data"]] == [sweep["id"], seeds["id"]]
    assert page["count"] >= 2 and page["limit"] == 2
    listed = {s["id"]: s for s in page["data"]}
    assert listed[seeds["id"]]["count"] == 2 and listed[seeds["id"]]["finished"] == 0
    assert listed[sweep["id"]]["url"] == sweep["url"] and listed[sweep["id"]]["kind"] == "sweep"

    service.burst()
    only_seeds = service.client.get("/api/studies", params={"kind": "seeds"}).json()
    assert all(s["kind"] == "seeds" for s in only_seeds["data"])
    mine = next(s for s in only_seeds["data"] if s["id"] == seeds["id"])
    assert mine["finished"] == 2 and mine["name"] == "listed seeds"
    assert service.client.get("/api/studies", params={"kind": "nope"}).status_code == 422
