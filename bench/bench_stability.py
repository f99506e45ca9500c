"""Report of the solver's hard cases (tests/stability/cases.py: the cases the tests
assert on): outcome, energy-balance error or the error message, time.

    .venv/bin/python -m bench.bench_stability [--quick]   (--quick: no slow cases)
"""

from __future__ import annotations

import argparse
import sys

from bench.table import Row, text


def rows(quick: bool = False) -> list[Row]:
    from mesocrete.simulation import warm_up
    from tests.stability.cases import CASES

    warm_up()
    out = []
    for hard_case in CASES:
        if quick and hard_case.slow:
            continue
        o = hard_case.run()
        if o.outcome == "solved":
            note = (f"energy error {o.energy_balance_error:.1e}; {o.message}; "
                    f"{o.details.get('unconverged_increments', 0)} unconverged increments")
            if o.warnings:
                note += f"; warns: {o.warnings[-1][:90]}"
        else:
            note = o.message[:160]
        ok = "as expected" if o.outcome == hard_case.expected else f"EXPECTED {hard_case.expected}"
        out.append(Row("stability", f"{o.name}: {o.outcome} ({ok})", o.wall_time_s, "s", None,
                       f"{hard_case.description} — {note}"))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    arguments = parser.parse_args(argv)
    print(text(rows(arguments.quick)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
