"""C1/C2 strength and strain at peak over seeds, for each material model (issue 16's
table): each preset run to its peak (loading.deliver = "peak") with geometry.seed = 0..N−1.

    .venv/bin/python scripts/paper_seeds.py [--presets C2] [--seeds 5]
                                            [--models paper,coupled] [--out docs/figures]

Writes paper-seeds.json (every run's peak) and paper-seeds.md (means and standard
deviations against the paper's numbers). Each run is printed as it ends.
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

from mesocrete.presets import PAPER_RESULTS, preset
from mesocrete.simulation import simulate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--presets", default="C2")
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--models", default="paper,coupled")
    parser.add_argument("--out", default="docs/figures", type=Path)
    arguments = parser.parse_args()
    out = arguments.out
    out.mkdir(parents=True, exist_ok=True)
    record = out / "paper-seeds.json"
    runs = json.loads(record.read_text()) if record.exists() else []
    done = {(r["preset"], r["model"], r["seed"]) for r in runs}
    for name in arguments.presets.split(","):
        for model in arguments.models.split(","):
            for seed in range(arguments.seeds):
                if (name, model, seed) in done:
                    continue
                spec = preset(name).with_values({"materials.model": model,
                                                 "geometry.seed": seed,
                                                 "loading.deliver": "peak"})
                s = simulate(spec).summary
                runs.append({"preset": name, "model": model, "seed": seed,
                             "peak_stress_mpa": s["peak_stress_mpa"],
                             "strain_at_peak": s["strain_at_peak"],
                             "wall_time_s": s["wall_time_s"], "version": s["version"]})
                print(json.dumps(runs[-1]), flush=True)
                record.write_text(json.dumps(runs, indent=1))
    lines = ["| preset | model | seeds | f_c mean (MPa) | sd | paper | ratio | strain at peak "
             "mean | sd | paper | ratio |", "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for name in arguments.presets.split(","):
        paper = PAPER_RESULTS[name]
        for model in arguments.models.split(","):
            rows = [r for r in runs if r["preset"] == name and r["model"] == model]
            if not rows:
                continue
            f = [r["peak_stress_mpa"] for r in rows]
            e = [r["strain_at_peak"] for r in rows]
            sd = (lambda v: statistics.stdev(v) if len(v) > 1 else 0.0)
            lines.append(
                f"| {name} | {model} | {len(rows)} | {statistics.mean(f):.2f} | {sd(f):.2f} | "
                f"{paper['peak_stress_mpa']} | {statistics.mean(f) / paper['peak_stress_mpa']:.3f} | "
                f"{statistics.mean(e):.5f} | {sd(e):.5f} | {paper['strain_at_peak']} | "
                f"{statistics.mean(e) / paper['strain_at_peak']:.3f} |")
    table = "\n".join(lines)
    print(table)
    (out / "paper-seeds.md").write_text(table + "\n")


if __name__ == "__main__":
    main()
