"""Compressed NumPy archives (``.npz``) of a SimulationResult's arrays.

The worker stores these blobs in the archive and the backend reads them back, so a worker
on another machine that shares only the database writes results the backend can serve.
No pickle anywhere: every entry is a plain numeric or string array (``allow_pickle=False``).

API
---
``arrays_to_npz(arrays) -> bytes`` / ``npz_to_arrays(blob) -> dict[str, ndarray]``
    The generic pair; everything below is built on them.
``mesh_to_npz(mesh) -> bytes`` / ``mesh_arrays(blob) -> dict`` / ``mesh_from_npz(blob) -> Mesh``
    Every array field of :class:`~mesocrete.geometry.mesh.Mesh`, plus its scalars and
    ``stats`` (as JSON text).
``curve_to_npz(curve) -> bytes`` / ``curve_from_npz(blob) -> dict[str, ndarray]``
    The columns of ``SimulationResult.curve`` (CURVE_COLUMNS order kept).
``frame_to_npz(frame) -> bytes`` / ``frame_from_npz(blob) -> Frame``
    One frame: ``crack_width`` (n_facets,) float32, ``displacement`` (n_cells, 3) float32,
    and its index, strain, stress and peak flag.
``result_to_npz(result) -> bytes``
    One file holding mesh (``mesh/…``), curve (``curve/…``) and frames (``frame/k/…``), for
    the CLI's results file; ``result_arrays(blob)`` splits it back into the three groups.
"""

from __future__ import annotations

import dataclasses
import io
import json
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # the real classes are imported lazily: reading blobs needs only numpy
    from ..geometry.mesh import Mesh
    from ..mechanics.result import Frame, SimulationResult

#: Mesh fields that are scalars (stored as 0-d float arrays).
_MESH_SCALARS = ("width", "height", "thickness")


def arrays_to_npz(arrays: Mapping[str, Any]) -> bytes:
    """Compress named arrays into ``.npz`` bytes (keys may contain ``/``)."""
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **{k: np.asarray(v) for k, v in arrays.items()})
    return buffer.getvalue()


def npz_to_arrays(blob: bytes) -> dict[str, np.ndarray]:
    """Read ``.npz`` bytes written by :func:`arrays_to_npz` (no pickle)."""
    with np.load(io.BytesIO(blob), allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


def _json_array(value: Any) -> np.ndarray:
    return np.frombuffer(json.dumps(value, default=_json_default).encode(), dtype=np.uint8)


def _json_from_array(array: np.ndarray) -> Any:
    return json.loads(array.tobytes().decode())


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


# --- mesh -------------------------------------------------------------------------------

def _mesh_fields(mesh: "Mesh") -> dict[str, Any]:
    return {f.name: getattr(mesh, f.name) for f in dataclasses.fields(mesh)}


def mesh_to_npz(mesh: "Mesh") -> bytes:
    arrays: dict[str, Any] = {}
    for name, value in _mesh_fields(mesh).items():
        if name == "stats":
            arrays["stats_json"] = _json_array(value)
        elif name in _MESH_SCALARS:
            arrays[name] = np.float64(value)
        else:
            arrays[name] = value
    return arrays_to_npz(arrays)


def mesh_arrays(blob: bytes) -> dict[str, Any]:
    """The mesh's fields as a dict of arrays (plus scalars and ``stats``), numpy only."""
    arrays: dict[str, Any] = npz_to_arrays(blob)
    arrays["stats"] = _json_from_array(arrays.pop("stats_json"))
    for name in _MESH_SCALARS:
        arrays[name] = float(arrays[name])
    return arrays


def mesh_from_npz(blob: bytes) -> "Mesh":
    from ..geometry.mesh import Mesh

    return Mesh(**mesh_arrays(blob))


# --- curve ------------------------------------------------------------------------------

def curve_to_npz(curve: Mapping[str, Any]) -> bytes:
    arrays = {name: np.asarray(values) for name, values in curve.items()}
    arrays["columns_json"] = _json_array(list(curve))
    return arrays_to_npz(arrays)


def curve_from_npz(blob: bytes) -> dict[str, np.ndarray]:
    arrays = npz_to_arrays(blob)
    order = _json_from_array(arrays.pop("columns_json"))
    return {name: arrays[name] for name in order}


# --- frames -----------------------------------------------------------------------------

def _frame_arrays(frame: "Frame") -> dict[str, Any]:
    return {
        "index": np.int64(frame.index),
        "strain": np.float64(frame.strain),
        "stress_mpa": np.float64(frame.stress_mpa),
        "is_peak": np.bool_(frame.is_peak),
        "crack_width": np.asarray(frame.crack_width, dtype=np.float32),
        "displacement": np.asarray(frame.displacement, dtype=np.float32).reshape(-1, 3),
    }


def frame_to_npz(frame: "Frame") -> bytes:
    return arrays_to_npz(_frame_arrays(frame))


def frame_arrays(blob: bytes) -> dict[str, Any]:
    """One frame's entries: index, strain, stress_mpa, is_peak, crack_width, displacement."""
    arrays: dict[str, Any] = npz_to_arrays(blob)
    arrays["index"] = int(arrays["index"])
    arrays["strain"] = float(arrays["strain"])
    arrays["stress_mpa"] = float(arrays["stress_mpa"])
    arrays["is_peak"] = bool(arrays["is_peak"])
    return arrays


def frame_from_npz(blob: bytes) -> "Frame":
    from ..mechanics.result import Frame

    return Frame(**frame_arrays(blob))


# --- whole result -----------------------------------------------------------------------

def result_to_npz(result: "SimulationResult") -> bytes:
    arrays: dict[str, Any] = {}
    for name, value in _mesh_fields(result.mesh).items():
        if name == "stats":
            arrays["mesh/stats_json"] = _json_array(value)
        else:
            arrays[f"mesh/{name}"] = np.asarray(value)
    for name, values in result.curve.items():
        arrays[f"curve/{name}"] = np.asarray(values)
    arrays["curve/columns_json"] = _json_array(list(result.curve))
    for position, frame in enumerate(result.frames):
        for name, value in _frame_arrays(frame).items():
            arrays[f"frame/{position}/{name}"] = value
    arrays["summary_json"] = _json_array(result.summary)
    arrays["spec_json"] = np.frombuffer(result.spec.model_dump_json().encode(), dtype=np.uint8)
    return arrays_to_npz(arrays)


def result_arrays(blob: bytes) -> dict[str, Any]:
    """Split a :func:`result_to_npz` file into ``mesh``, ``curve``, ``frames``, ``summary``
    and ``spec`` (dicts of arrays; frames a list)."""
    flat = npz_to_arrays(blob)
    mesh: dict[str, Any] = {}
    curve: dict[str, Any] = {}
    frames: dict[int, dict[str, Any]] = {}
    for key, value in flat.items():
        group, _, rest = key.partition("/")
        if group == "mesh":
            mesh[rest] = value
        elif group == "curve":
            curve[rest] = value
        elif group == "frame":
            position, _, name = rest.partition("/")
            frames.setdefault(int(position), {})[name] = value
    mesh["stats"] = _json_from_array(mesh.pop("stats_json"))
    for name in _MESH_SCALARS:
        mesh[name] = float(mesh[name])
    order = _json_from_array(curve.pop("columns_json"))
    return {
        "mesh": mesh,
        "curve": {name: curve[name] for name in order},
        "frames": [frames[k] for k in sorted(frames)],
        "summary": _json_from_array(flat["summary_json"]),
        "spec": json.loads(flat["spec_json"].tobytes().decode()),
    }
