"""Write one run to a directory: summary.json, curve.csv, results.npz, mesh.json, report.html
(the `mesocrete run --out DIR` layout, DESIGN §6)."""

from __future__ import annotations

import json
from pathlib import Path

from ..mechanics.result import SimulationResult
from .arrays import result_to_npz
from .csv_tables import curve_csv
from .json_values import plain_json
from .mesh_json import write_mesh_json
from .report import render_report


def write_run_directory(result: SimulationResult, directory: str | Path) -> dict[str, Path]:
    """Write every output file; returns name -> path."""
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    paths = {name: out / name for name in
             ("summary.json", "curve.csv", "results.npz", "mesh.json", "spec.json", "report.html")}
    paths["summary.json"].write_text(
        json.dumps(plain_json(result.summary), indent=2, allow_nan=False) + "\n")
    paths["spec.json"].write_text(json.dumps(result.spec.model_dump(mode="json"), indent=2) + "\n")
    paths["curve.csv"].write_text(curve_csv(result.curve))
    paths["results.npz"].write_bytes(result_to_npz(result))
    write_mesh_json(result.mesh, paths["mesh.json"], compact=True)
    paths["report.html"].write_text(render_report(result))
    return paths
