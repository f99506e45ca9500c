"""schemathesis against the OpenAPI schema (ASGI, in process): a few hundred generated
cases, derandomised, every default check (no 5xx, documented status codes and content
types, responses matching their schemas, invalid input refused, invalid auth refused)
except "schema-valid data is accepted": SpecimenSpec's cross-field rules (grading sums
to 100, at most MAX_CELLS cells, aggregates fit the specimen) are not expressible in JSON
Schema, so a schema-valid spec may rightly get a 422. Path parameters are
sometimes replaced by a finished run's id, so the result endpoints see real data."""

from __future__ import annotations

import hypothesis.strategies as st
import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from schemathesis.specs.openapi.checks import positive_data_acceptance

from .conftest import SMALL_SPEC, Service, service_env, spec_variant, submit

TOKEN = "fuzz-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}

FINISHED_RUN: list[str] = []


@schemathesis.hook
def before_generate_path_parameters(context, strategy):
    def with_finished_run(parameters):
        if FINISHED_RUN and isinstance(parameters, dict) and "run_id" in parameters:
            return {**parameters, "run_id": FINISHED_RUN[0]}
        return parameters

    return st.one_of(strategy, strategy.map(with_finished_run))


#: Generated cases per operation (x 13 operations, x 2 databases).
CASES_PER_OPERATION = 30


@pytest.fixture
def fuzz_service(archive, redis_url, queue_name, monkeypatch):
    """The app with write tokens on, so the generated (invalid) auth is checked too."""
    from fastapi.testclient import TestClient

    from backend.core.config import Settings, get_settings
    from backend.main import create_app

    service_env(monkeypatch, database_url=archive, redis_url=redis_url, queue_name=queue_name,
                WRITE_TOKENS=TOKEN)
    app = create_app(Settings())
    with TestClient(app, headers=AUTH) as client:
        yield Service(archive, redis_url, queue_name, client, app, app.state.queue)
    app.state.queue.empty()
    get_settings.cache_clear()


def _seed_finished_run(service) -> None:
    run = submit(service.client, spec_variant(SMALL_SPEC), name="fuzz target")
    service.burst()
    FINISHED_RUN[:] = [run["id"]]


def test_api_conforms_to_its_schema(fuzz_service):
    service = fuzz_service
    # (schemathesis.pytest.from_fixture does not work with pytest 9: it writes
    # request.node._nodeid; so the operations are looped here, one hypothesis run each.)
    _seed_finished_run(service)
    schema = schemathesis.openapi.from_asgi("/openapi.json", service.app)
    failures, n_operations, n_cases = [], 0, [0]
    for result in schema.get_all_operations():
        operation = result.ok()
        n_operations += 1

        @given(case=operation.as_strategy())
        @settings(max_examples=CASES_PER_OPERATION, derandomize=True, deadline=None,
                  database=None, suppress_health_check=list(HealthCheck), report_multiple_bugs=False)
        def check(case):
            n_cases[0] += 1
            case.call_and_validate(headers=AUTH, excluded_checks=[positive_data_acceptance])

        try:
            check()
        except Exception as exc:  # collect every operation's first failure
            failures.append(f"{operation.method.upper()} {operation.path}: {exc}")
    assert n_operations >= 12
    assert not failures, "\n\n".join(failures)
    assert n_cases[0] >= 150
