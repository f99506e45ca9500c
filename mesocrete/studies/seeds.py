"""One specimen over several geometry seeds: how much the aggregate layout (and the Voronoi
tessellation) moves the strength, the strain at peak and the modulus (paper §5.3).

The strain at peak of one run is a poor quantity on its own (the top of the curve is
flat, and small specimens hold few aggregates): compare specimens by the mean over seeds
and its standard error, as `run_seed_study` reports them.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ..spec import SpecimenSpec
from .local_runs import run_all

#: summary field -> column name, the quantities a seed study reports.
QUANTITIES = {
    "peak_stress_mpa": "strength_mpa",
    "strain_at_peak": "strain_at_peak",
    "initial_modulus_mpa": "initial_modulus_mpa",
}

RunCallback = Callable[[int, int, int, dict], None]  # (index, total, seed, row)


def describe(values: Sequence[float]) -> dict:
    """Mean, sample standard deviation, coefficient of variation, standard error of the
    mean, range. One value has no spread: sd, cv and standard error are None."""
    n = len(values)
    mean = sum(values) / n
    sd = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1)) if n > 1 else None
    return {
        "n": n, "mean": mean, "sd": sd,
        "cv": sd / mean if sd is not None and mean else None,
        "standard_error": sd / math.sqrt(n) if sd is not None else None,
        "min": min(values), "max": max(values),
    }


def seed_statistics(summaries: Sequence[dict]) -> dict[str, dict] | None:
    """describe() of each QUANTITIES column over run summaries (None without any): the
    statistics of a seed study, for the CLI's study and for an archived one (API)."""
    if not summaries:
        return None
    return {column: describe([float(s[name]) for s in summaries])
            for name, column in QUANTITIES.items()}


@dataclass
class SeedStudy:
    spec: SpecimenSpec
    rows: list[dict] = field(default_factory=list)  # one per seed: seed + QUANTITIES columns

    def values(self, column: str) -> list[float]:
        return [row[column] for row in self.rows]

    def statistics(self) -> dict[str, dict]:
        return {column: describe(self.values(column)) for column in QUANTITIES.values()}


def seed_row(spec: SpecimenSpec) -> dict:
    """One run of a seed study: its seed, the QUANTITIES columns and its wall time."""
    from ..simulation import simulate

    summary = simulate(spec).summary
    return {"seed": spec.geometry.seed,
            **{column: float(summary[name]) for name, column in QUANTITIES.items()},
            "wall_time_s": float(summary["wall_time_s"])}


def run_seed_study(spec: SpecimenSpec, seeds: Sequence[int], *,
                   on_run: RunCallback | None = None,
                   processes: int | None = None) -> SeedStudy:
    """Run `spec` once per seed (its own loading.deliver; 'peak' is enough for strength
    and strain at peak), rows and on_run in the order of the seeds. Runs too small for
    the solver's threads go side by side in `processes` processes, this one and worker
    processes (default: one per core; 1: one after another in this process), see
    local_runs."""
    if not seeds:
        raise ValueError("a seed study needs at least one seed")
    study = SeedStudy(spec=spec)
    seeds = list(dict.fromkeys(seeds))

    def finished(index: int, row: dict) -> None:
        study.rows.append(row)
        if on_run is not None:
            on_run(index, len(seeds), row["seed"], row)

    run_all(seed_row, [spec.with_seed(seed) for seed in seeds], on_result=finished,
            processes=processes)
    return study


def format_statistics(study: SeedStudy) -> str:
    g = study.spec.geometry
    label = study.spec.name or "specimen"
    lines = [f"{label} ({g.width_mm:g} × {g.height_mm:g} mm), {len(study.rows)} seeds, "
             f"deliver {study.spec.loading.deliver}:",
             f"  {'quantity':<20}  {'mean':<10}  {'sd':<10}  {'cv':<8}  {'std. error':<10}  range"]
    def number(v, digits=5):
        return "—" if v is None else f"{v:.{digits}g}"

    for column, s in study.statistics().items():
        lines.append(f"  {column:<20}  {number(s['mean']):<10}  {number(s['sd'], 3):<10}  "
                     f"{number(s['cv'], 3):<8}  {number(s['standard_error'], 3):<10}  "
                     f"{number(s['min'])} – {number(s['max'])}")
    return "\n".join(lines)


def write_seed_study(study: SeedStudy, out: str | Path) -> dict[str, Path]:
    """seeds.csv (one row per seed) and seeds.json (spec, rows, statistics)."""
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    table = folder / "seeds.csv"
    with table.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(study.rows[0]))
        writer.writeheader()
        writer.writerows(study.rows)
    document = folder / "seeds.json"
    document.write_text(json.dumps({
        "spec": study.spec.model_dump(mode="json"), "rows": study.rows,
        "statistics": study.statistics()}, indent=2))
    return {"csv": table, "json": document}
