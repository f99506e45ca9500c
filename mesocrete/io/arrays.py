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
``frame_to_npz(frame) -> bytes`` / ``frame_arrays(blob) -> dict`` / ``frame_array(blob, name)``
    One frame: ``crack_width`` (n_facets,) float32, ``displacement`` (n_cells, 3) float32,
    and its index, strain, stress and peak flag; ``frame_array`` reads one entry only.
``result_to_npz(result) -> bytes``
    One file holding mesh (``mesh/…``), curve (``curve/…``) and frames (``frame/k/…``), for
    the CLI's results file, each group encoded as the blobs above encode it;
    ``result_arrays(blob)`` splits it back into the groups.
"""

from __future__ import annotations

import dataclasses
import io
import json
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from .json_values import plain_json

if TYPE_CHECKING:  # the real classes are imported lazily: reading blobs needs only numpy
    from ..geometry.mesh import Mesh
    from ..mechanics.result import Frame, SimulationResult

#: Mesh fields that are scalars (stored as 0-d float arrays).
_MESH_SCALARS = ("width", "height", "thickness")
#: Mesh fields stored as JSON text (not arrays): the placement report, the outline's
#: shape and the notch (blobs written before 0.4.0 have only stats; the others default).
_MESH_JSON = ("stats", "shape", "notch")
#: Frame entries that are scalars, with the Python type each is read back as.
_FRAME_SCALARS = {"index": int, "strain": float, "stress_mpa": float, "is_peak": bool}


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
    text = json.dumps(plain_json(value), allow_nan=False)
    return np.frombuffer(text.encode(), dtype=np.uint8)


def _json_from_array(array: np.ndarray) -> Any:
    return json.loads(array.tobytes().decode())


def _prefixed(prefix: str, entries: Mapping[str, Any]) -> dict[str, Any]:
    return {f"{prefix}/{name}": value for name, value in entries.items()}


# --- mesh -------------------------------------------------------------------------------

def _mesh_entries(mesh: "Mesh") -> dict[str, Any]:
    entries: dict[str, Any] = {}
    for field in dataclasses.fields(mesh):
        value = getattr(mesh, field.name)
        if field.name in _MESH_JSON:
            entries[f"{field.name}_json"] = _json_array(value)
        elif field.name in _MESH_SCALARS:
            entries[field.name] = np.float64(value)
        else:
            entries[field.name] = value
    return entries


def _mesh_from_entries(entries: dict[str, Any]) -> dict[str, Any]:
    mesh = dict(entries)
    for name in _MESH_JSON:
        if f"{name}_json" in mesh:
            mesh[name] = _json_from_array(mesh.pop(f"{name}_json"))
    if mesh.get("notch") is not None:
        mesh["notch"] = tuple(mesh["notch"])
    for name in _MESH_SCALARS:
        mesh[name] = float(mesh[name])
    return mesh


def mesh_to_npz(mesh: "Mesh") -> bytes:
    return arrays_to_npz(_mesh_entries(mesh))


def mesh_arrays(blob: bytes) -> dict[str, Any]:
    """The mesh's fields as a dict of arrays (plus scalars and ``stats``), numpy only."""
    return _mesh_from_entries(npz_to_arrays(blob))


def mesh_from_npz(blob: bytes) -> "Mesh":
    from ..geometry.mesh import Mesh

    return Mesh(**mesh_arrays(blob))


# --- curve ------------------------------------------------------------------------------

def _curve_entries(curve: Mapping[str, Any]) -> dict[str, Any]:
    entries = {name: np.asarray(values) for name, values in curve.items()}
    entries["columns_json"] = _json_array(list(curve))
    return entries


def _curve_from_entries(entries: dict[str, Any]) -> dict[str, np.ndarray]:
    order = _json_from_array(entries["columns_json"])
    return {name: entries[name] for name in order}


def curve_to_npz(curve: Mapping[str, Any]) -> bytes:
    return arrays_to_npz(_curve_entries(curve))


def curve_from_npz(blob: bytes) -> dict[str, np.ndarray]:
    return _curve_from_entries(npz_to_arrays(blob))


# --- frames -----------------------------------------------------------------------------

def _frame_entries(frame: "Frame") -> dict[str, Any]:
    return {
        "index": np.int64(frame.index),
        "strain": np.float64(frame.strain),
        "stress_mpa": np.float64(frame.stress_mpa),
        "is_peak": np.bool_(frame.is_peak),
        "crack_width": np.asarray(frame.crack_width, dtype=np.float32),
        "displacement": np.asarray(frame.displacement, dtype=np.float32).reshape(-1, 3),
    }


def _frame_from_entries(entries: dict[str, Any]) -> dict[str, Any]:
    frame = dict(entries)
    for name, kind in _FRAME_SCALARS.items():
        frame[name] = kind(frame[name])
    return frame


def frame_to_npz(frame: "Frame") -> bytes:
    return arrays_to_npz(_frame_entries(frame))


def frame_arrays(blob: bytes) -> dict[str, Any]:
    """One frame's entries: index, strain, stress_mpa, is_peak, crack_width, displacement."""
    return _frame_from_entries(npz_to_arrays(blob))


def frame_array(blob: bytes, name: str) -> np.ndarray:
    """One array of a frame (``crack_width`` or ``displacement``), the others left
    compressed: an npz member is decompressed only when read."""
    with np.load(io.BytesIO(blob), allow_pickle=False) as data:
        return data[name]


# --- whole result -----------------------------------------------------------------------

def result_to_npz(result: "SimulationResult") -> bytes:
    arrays: dict[str, Any] = {**_prefixed("mesh", _mesh_entries(result.mesh)),
                              **_prefixed("curve", _curve_entries(result.curve))}
    for position, frame in enumerate(result.frames):
        arrays.update(_prefixed(f"frame/{position}", _frame_entries(frame)))
    arrays["summary_json"] = _json_array(result.summary)
    arrays["spec_json"] = np.frombuffer(result.spec.model_dump_json().encode(), dtype=np.uint8)
    return arrays_to_npz(arrays)


def result_arrays(blob: bytes) -> dict[str, Any]:
    """Split a :func:`result_to_npz` file into ``mesh``, ``curve``, ``frames``, ``summary``
    and ``spec`` (dicts of arrays; frames a list)."""
    groups: dict[str, dict[str, Any]] = {"mesh": {}, "curve": {}}
    frames: dict[int, dict[str, Any]] = {}
    flat = npz_to_arrays(blob)
    for key, value in flat.items():
        group, _, rest = key.partition("/")
        if group == "frame":
            position, _, name = rest.partition("/")
            frames.setdefault(int(position), {})[name] = value
        elif group in groups:
            groups[group][rest] = value
    return {
        "mesh": _mesh_from_entries(groups["mesh"]),
        "curve": _curve_from_entries(groups["curve"]),
        "frames": [_frame_from_entries(frames[k]) for k in sorted(frames)],
        "summary": _json_from_array(flat["summary_json"]),
        "spec": json.loads(flat["spec_json"].tobytes().decode()),
    }
