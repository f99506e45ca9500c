"""The science core runs without the web stack: `pip install mesocrete` (no extras) gives
the core and the CLI, so nothing they import may need the `[service]` extra."""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib
from pathlib import Path

SERVICE_MODULES = ("fastapi", "starlette", "sqlalchemy", "redis", "rq", "uvicorn", "alembic",
                   "psycopg", "pydantic_settings", "backend", "worker")

# A fresh interpreter (this one has imported the service for other tests): the core's
# modules, the CLI, a tiny run, then the top-level packages that were loaded.
PROBE = """
import json, sys
import mesocrete, mesocrete.cli, mesocrete.simulation, mesocrete.studies
from mesocrete.spec import SpecimenSpec
spec = SpecimenSpec.model_validate({
    "geometry": {"width_mm": 8.0, "height_mm": 8.0, "cell_size_mm": 2.0},
    "aggregates": {"enabled": False}, "loading": {"deliver": "modulus", "n_frames": 1}})
summary = mesocrete.simulation.simulate(spec).summary
assert summary["initial_modulus_mpa"] > 0, summary
print(json.dumps(sorted({name.split(".")[0] for name in sys.modules})))
"""


def test_the_core_and_a_run_import_nothing_of_the_service():
    done = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr
    loaded = set(json.loads(done.stdout.strip().splitlines()[-1]))
    assert "numba" in loaded  # the probe did run the solver
    assert loaded.isdisjoint(SERVICE_MODULES), sorted(loaded & set(SERVICE_MODULES))


def test_the_service_stack_is_an_extra_not_a_requirement():
    project = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())
    def names(requirements):
        return {r.split(";")[0].split("[")[0].split(">")[0].split("=")[0].split("<")[0]
                .strip().lower() for r in requirements}
    base = names(project["project"]["dependencies"])
    service = names(project["project"]["optional-dependencies"]["service"])
    distributions = {"fastapi", "uvicorn", "sqlalchemy", "alembic", "redis", "rq", "psycopg",
                     "pydantic-settings"}
    assert base.isdisjoint(distributions), sorted(base & distributions)
    assert distributions <= service, sorted(distributions - service)
