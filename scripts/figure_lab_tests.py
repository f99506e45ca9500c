"""The lab-tests figure and validation table of README and docs/LAB_TESTS.md: the lab
suite of the default concrete (C2, DT, BR, TPB, BX, BX05 full runs, `mesocrete study lab`)
plus the f_t and E sensitivity runs of C2.

    .venv/bin/python scripts/figure_lab_tests.py [--out docs/figures]

Writes lab-tests.html and .png (curves and final crack patterns side by side),
lab-validation.md (the table README quotes) and lab-suite.json (every summary). About
15 minutes on the 2-core machine.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from figure_png import save

from mesocrete.io.json_values import plain_json
from mesocrete.studies import lab_report, lab_suite


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/figures", type=Path)
    arguments = parser.parse_args()

    def on_run(name, summary):
        print(f"{name:14s} {summary['n_cells']:6d} cells, peak {summary['peak_stress_mpa']:.3f} MPa, "
              f"{summary['wall_time_s']:.1f} s", flush=True)

    specs = lab_suite.suite_specs()
    runs = lab_suite.run_suite(specs, on_run=on_run)
    sensitivities = lab_suite.sensitivity(specs["compression"], on_run=on_run)
    validation = lab_suite.validation_rows(runs, sensitivities)
    table = lab_suite.markdown_table(validation)
    print(table)
    out = arguments.out
    out.mkdir(parents=True, exist_ok=True)
    (out / "lab-validation.md").write_text(table + "\n")
    document = {"runs": lab_suite.suite_table(runs), "validation": validation,
                "sensitivity": sensitivities,
                "summaries": {run.name: run.summary for run in runs}}
    (out / "lab-suite.json").write_text(json.dumps(plain_json(document), indent=1))
    for path in save(lab_report.figure(runs), out, "lab-tests"):
        print(path)


if __name__ == "__main__":
    main()
