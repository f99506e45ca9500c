"""``python -m tests.golden.regenerate [case ...]``: rewrite the golden files from this code.

Run it after bumping mesocrete.__version__ for a change of the numerics (or after a
version bump alone), and commit the files it writes.
"""

from __future__ import annotations

import sys

from . import cases


def main(argv: list[str] | None = None) -> None:
    names = (argv if argv is not None else sys.argv[1:]) or list(cases.CASES)
    for name in names:
        numbers = cases.run(name)
        cases.write(name, numbers)
        print(f"{cases.path(name)}: mesocrete {numbers['version']}, "
              f"{len(numbers['curve']['strain'])} increments, peak "
              f"{numbers['summary']['peak_stress_mpa']:.6f} MPa")


if __name__ == "__main__":
    main()
