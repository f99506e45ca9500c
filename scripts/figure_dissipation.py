"""The dissipation split of docs/DISSIPATION.md: the lab suite's compression (C2),
direct tension, splitting, bending and biaxial (σ2/σ1 = 1) runs, full curves, each
mechanism's share of the dissipated energy at the peak and at the end.

    .venv/bin/python scripts/figure_dissipation.py [--set materials.model=coupled]
                                                   [--name paper] [--out docs/figures]

Writes dissipation-NAME.md (the table) and dissipation-NAME.json (the rows and every
summary). About 8 minutes on the 2-core machine.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from mesocrete.cli import parse_assignments
from mesocrete.io.json_values import plain_json
from mesocrete.studies import dissipation, lab_suite


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", action="append", default=[], metavar="PATH=VALUE")
    parser.add_argument("--name", default="paper")
    parser.add_argument("--out", default="docs/figures", type=Path)
    parser.add_argument("--validate", action="store_true",
                        help="also σ2/σ1 = 0.5 and the f_t, E sensitivity of C2, and write "
                             "the validation table (lab_suite.validation_rows)")
    arguments = parser.parse_args()
    overrides = parse_assignments(arguments.set)

    def on_run(name, summary):
        print(f"{name:12s} {summary['n_cells']:6d} cells, peak {summary['peak_stress_mpa']:.3f} "
              f"MPa, {summary['wall_time_s']:.1f} s", flush=True)

    tests = dissipation.SPLIT_TESTS + (("biaxial-0.5",) if arguments.validate else ())
    material = {k: v for k, v in overrides.items() if k.startswith("materials.")}
    other = {k: v for k, v in overrides.items() if not k.startswith("materials.")}
    specs = lab_suite.suite_specs(material, tests=tests, overrides=other)
    runs = lab_suite.run_suite(specs, on_run=on_run)
    rows = dissipation.split_rows([run for run in runs if run.name in dissipation.SPLIT_TESTS])
    table = dissipation.markdown_table(rows)
    print(table)
    out = arguments.out
    out.mkdir(parents=True, exist_ok=True)
    (out / f"dissipation-{arguments.name}.md").write_text(table + "\n")
    record = {"overrides": overrides, "rows": rows,
              "summaries": {run.name: run.summary for run in runs}}
    if arguments.validate:
        sensitivities = lab_suite.sensitivity(specs["compression"], on_run=on_run)
        validation = lab_suite.validation_rows(runs, sensitivities)
        record.update(sensitivities=sensitivities, validation=validation)
        validation_table = lab_suite.markdown_table(validation)
        print(validation_table)
        (out / f"validation-{arguments.name}.md").write_text(validation_table + "\n")
    (out / f"dissipation-{arguments.name}.json").write_text(json.dumps(plain_json(record),
                                                                       indent=1))


if __name__ == "__main__":
    main()
