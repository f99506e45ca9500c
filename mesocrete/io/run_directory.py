"""Write one run to a directory: summary.json, curve.csv, results.npz, mesh.json, report.html
(the `mesocrete run --out DIR` layout, DESIGN §6)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

from ..mechanics.result import CURVE_COLUMNS, SimulationResult
from .arrays import result_to_npz
from .mesh_json import write_mesh_json
from .report import render_report


def write_curve_csv(curve: dict, path: Path) -> None:
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow([f"{name} ({unit})" if unit != "-" else name
                         for name, unit in CURVE_COLUMNS.items()])
        for row in zip(*(curve[name] for name in CURVE_COLUMNS)):
            writer.writerow([repr(float(v)) if isinstance(v, float) or hasattr(v, "dtype")
                             and v.dtype.kind == "f" else int(v) for v in row])


def write_run_directory(result: SimulationResult, directory: str | Path) -> dict[str, Path]:
    """Write every output file; returns name -> path."""
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    paths = {name: out / name for name in
             ("summary.json", "curve.csv", "results.npz", "mesh.json", "spec.json", "report.html")}
    paths["summary.json"].write_text(json.dumps(result.summary, indent=2) + "\n")
    paths["spec.json"].write_text(json.dumps(result.spec.model_dump(mode="json"), indent=2) + "\n")
    write_curve_csv(result.curve, paths["curve.csv"])
    paths["results.npz"].write_bytes(result_to_npz(result))
    write_mesh_json(result.mesh, paths["mesh.json"], compact=True)
    paths["report.html"].write_text(render_report(result))
    return paths
