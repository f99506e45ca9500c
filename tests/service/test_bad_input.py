"""Bad input gets a 4xx that names the field and why, never a 5xx, whatever the body
holds: a battery of hand-made bodies (non-finite numbers, deep nesting, huge arrays,
oversized bodies with and without a length), and hypothesis mutating a valid
SpecimenSpec anywhere (any JSON value at any path, keys removed or added), both straight
into SpecimenSpec and through POST /api/simulations."""

from __future__ import annotations

import json

import hypothesis.strategies as st
import pytest
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from pydantic import ValidationError

from mesocrete.presets import preset
from mesocrete.spec import SpecimenSpec

from .conftest import SMALL_SPEC, retire_runs, service_env

BASE = preset("C2").model_dump(mode="json")
COUNTS = {"direct": 0}
ACCEPTED: list[str] = []       # runs the API queued (retired after each test)


@pytest.fixture
def api(archive, redis_url, queue_name, monkeypatch):
    from backend.core.config import Settings, get_settings
    from backend.main import create_app

    service_env(monkeypatch, database_url=archive, redis_url=redis_url, queue_name=queue_name,
                MAX_ACTIVE_RUNS_PER_CLIENT="0", MAX_BODY_BYTES="65536")
    app = create_app(Settings())
    with TestClient(app) as client:
        yield client
    app.state.queue.empty()
    retire_runs(archive, ACCEPTED)
    ACCEPTED.clear()
    get_settings.cache_clear()


def _assert_names_the_field(answer) -> None:
    assert 400 <= answer.status_code < 500, (answer.status_code, answer.text[:500])
    if answer.status_code == 422:
        detail = answer.json()["detail"]
        assert isinstance(detail, list) and detail
        for error in detail:
            assert error["loc"][0] == "body" and error["msg"], error


def _post(client, text: str):
    return client.post("/api/simulations", content=text,
                       headers={"Content-Type": "application/json"})


@pytest.mark.parametrize("text", [
    '{"spec": {"geometry": {"width_mm": NaN}}}',
    '{"spec": {"geometry": {"width_mm": Infinity, "height_mm": -Infinity}}}',
    '{"spec": {"materials": {"mortar": {"tensile_strength_mpa": NaN}}}, "name": NaN}',
    '{"spec": ' + json.dumps(SMALL_SPEC)[:-1] + ', "loading": {"max_strain": Infinity}}}',
    '{"spec": {"geometry": {"seed": 1e400}}}',
    '{"spec": {"geometry": {"seed": 123456789012345678901234567890}}}',
    '[' * 50_000 + ']' * 50_000,
    '{"spec": ' + '{"a": ' * 5_000 + '1' + '}' * 5_000 + '}',
    '{"spec": {"aggregates": {"grading": [' + ','.join(['[6, 1]'] * 3_000) + ']}}}',
    '{"spec": {"geometry": [1, 2, 3]}, "tags": [[["x"]]]}',
    '{"spec": "C2"}', '{"spec": null}', '[]', '"text"', '1e999', 'nul', '',
    '{"spec": {}, "tags": ["ok", {"no": 1}]}',
    '{"spec": ' + json.dumps({**SMALL_SPEC, "name": "a\u0000b"}) + ', "name": "n\u0000"}',
    '\udcff'.encode('utf-8', 'surrogateescape').decode('latin-1'),
], ids=lambda text: text[:30])
def test_battery_of_bad_bodies(api, text):
    _assert_names_the_field(_post(api, text))


@pytest.mark.parametrize("url", ["/api/simulations?q=a%00b", "/api/simulations?preset=%00",
                                 "/api/simulations/x%00y", "/api/studies/%00"])
def test_nul_in_path_or_query_is_a_422(api, url):
    answer = api.get(url)
    assert answer.status_code == 422 and "NUL" in answer.json()["detail"][0]["msg"]


def test_oversized_bodies_are_refused_unread(api):
    filler = "x" * 70_000
    answer = _post(api, json.dumps({"spec": SMALL_SPEC, "name": filler}))
    assert answer.status_code == 413 and "65536 bytes" in answer.json()["detail"]

    def chunks():  # no Content-Length: counted as it arrives
        yield b'{"spec": {}, "name": "'
        for _ in range(20):
            yield b"y" * 4096
        yield b'"}'

    answer = api.post("/api/simulations", content=chunks(),
                      headers={"Content-Type": "application/json"})
    assert answer.status_code == 413
    small = api.post("/api/simulations", content=iter([json.dumps({"spec": {"x": 1}}).encode()]),
                     headers={"Content-Type": "application/json"})
    assert small.status_code == 422                  # a small chunked body is read as usual


JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(min_value=-2**80, max_value=2**80)
    | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=12),
    lambda children: st.lists(children, max_size=4)
    | st.dictionaries(st.text(max_size=8), children, max_size=4),
    max_leaves=8)


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _paths(value, (*prefix, key))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            yield from _paths(value, (*prefix, index))


PATHS = [p for p in _paths(BASE) if p]


@st.composite
def mutated_specs(draw):
    """A copy of a valid spec with 1-3 mutations: a value replaced by any JSON value, a
    key removed, or an unknown key added, at any depth."""
    spec = json.loads(json.dumps(BASE))
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(PATHS))
        parent = spec
        try:
            for part in path[:-1]:
                parent = parent[part]
            action = draw(st.sampled_from(["replace", "replace", "delete", "add"]))
            if action == "replace" or not isinstance(parent, dict):
                parent[path[-1]] = draw(JSON_VALUES)
            elif action == "delete":
                del parent[path[-1]]
            else:
                parent[draw(st.text(min_size=1, max_size=8))] = draw(JSON_VALUES)
        except (KeyError, IndexError, TypeError):
            pass  # an earlier mutation removed or retyped this path
    return spec


@given(spec=mutated_specs())
@settings(max_examples=1500, derandomize=True, deadline=None, database=None,
          suppress_health_check=list(HealthCheck))
def _validate_directly(spec):
    COUNTS["direct"] += 1
    try:
        SpecimenSpec.model_validate(spec)
    except ValidationError as error:
        for item in error.errors():
            assert item["msg"], item


def test_spec_validation_raises_only_validation_errors():
    _validate_directly()
    print(f"hypothesis over SpecimenSpec: {COUNTS['direct']} mutated specs validated, "
          "every refusal a ValidationError")
    assert COUNTS["direct"] >= 1500


def test_api_answers_mutated_specs_with_4xx_or_success(api):
    statuses: dict[int, int] = {}

    @given(spec=mutated_specs())
    @settings(max_examples=300, derandomize=True, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    def check(spec):
        answer = _post(api, json.dumps({"spec": spec}, allow_nan=True))
        statuses[answer.status_code] = statuses.get(answer.status_code, 0) + 1
        if answer.status_code == 202:
            ACCEPTED.append(answer.json()["id"])
        if answer.status_code not in (200, 202):
            _assert_names_the_field(answer)

    check()
    server_errors = sum(n for code, n in statuses.items() if code >= 500)
    print(f"hypothesis over SpecimenSpec: {sum(statuses.values())} mutated specs POSTed, "
          f"{server_errors} 5xx; by status {sorted(statuses.items())}")
    assert sum(statuses.values()) >= 300 and server_errors == 0
