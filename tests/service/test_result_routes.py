"""The result routes read only what they serve: the SQL each one sends names no blob
column it does not answer with (a result row holds the mesh twice and the curve; a frame
list would otherwise load every frame's arrays)."""

from __future__ import annotations

import pytest
from sqlalchemy import event

from .conftest import SMALL_SPEC, spec_variant, submit

BLOBS = ("mesh_json_gz", "mesh_npz", "curve_npz", "arrays_npz")


@pytest.fixture
def finished(service):
    run = submit(service.client, spec_variant(SMALL_SPEC))
    service.burst()
    assert service.client.get(run["url"]).json()["status"] == "finished"
    return run["url"]


def blobs_read(service, path: str, **params) -> set[str]:
    """Blob columns named in the SQL of one GET (which must succeed)."""
    statements: list[str] = []

    def keep(_connection, _cursor, statement, *_):
        statements.append(statement)

    event.listen(service.app.state.engine, "before_cursor_execute", keep)
    try:
        response = service.client.get(path, params=params)
    finally:
        event.remove(service.app.state.engine, "before_cursor_execute", keep)
    assert response.status_code == 200, response.text
    return {column for column in BLOBS if any(column in s for s in statements)}


def test_each_result_route_reads_only_its_blob(service, finished):
    assert blobs_read(service, f"{finished}/mesh") == {"mesh_json_gz"}
    assert blobs_read(service, f"{finished}/mesh", layout="nested") == {"mesh_npz"}
    assert blobs_read(service, f"{finished}/curve") == {"curve_npz"}
    assert blobs_read(service, f"{finished}/curve", format="csv") == {"curve_npz"}
    assert blobs_read(service, f"{finished}/frames/0/crack_width") == {"arrays_npz"}
    assert blobs_read(service, f"{finished}/export", format="csv") == {"curve_npz"}
    assert blobs_read(service, f"{finished}/export", format="vtu", frame=0) == \
        {"mesh_npz", "arrays_npz"}
