"""numba compile time against cached-load time: warm_up() (every kernel of geometry and
solver on a tiny specimen) in a fresh interpreter with an empty NUMBA_CACHE_DIR, then in
a second fresh interpreter with the same (now filled) cache directory; medians of
`repeats` pairs, each pair with its own new cache directory.

    .venv/bin/python -m bench.bench_compile [--repeats N]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

from bench.table import Row, text

_FIRST = r"""
import json, time
t0 = time.perf_counter()
from mesocrete.simulation import simulate, warm_up
t1 = time.perf_counter()
warm_up()
t2 = time.perf_counter()
warm_up()
t3 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "first": t2 - t1, "second": t3 - t2}))
"""


def pair() -> dict:
    with tempfile.TemporaryDirectory(prefix="numba-cache-") as cache:
        environment = {**os.environ, "NUMBA_CACHE_DIR": cache}
        out = {}
        for label in ("empty", "filled"):
            run = subprocess.run([sys.executable, "-c", _FIRST], env=environment,
                                 capture_output=True, text=True, check=True)
            out[label] = json.loads(run.stdout.strip().splitlines()[-1])
        return out


def rows(quick: bool = False, repeats: int = 3) -> list[Row]:
    pairs = [pair() for _ in range(1 if quick else repeats)]

    def median(label, key):
        return statistics.median(p[label][key] for p in pairs)

    compile_s, cached_s = median("empty", "first"), median("filled", "first")
    warm_s = median("filled", "second")
    n = len(pairs)
    return [
        Row("compile", "import mesocrete.simulation", median("filled", "import"), "s", None,
            f"median of {n}"),
        Row("compile", "warm_up, empty cache (compile)", compile_s, "s", None,
            f"fresh NUMBA_CACHE_DIR, median of {n}"),
        Row("compile", "warm_up, filled cache (load)", cached_s, "s", cached_s / compile_s,
            "second process, same cache dir; ratio vs compile"),
        Row("compile", "warm_up, already loaded", warm_s, "s", warm_s / compile_s,
            "same process again: the tiny run itself; ratio vs compile"),
    ]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    arguments = parser.parse_args(argv)
    print(text(rows(repeats=arguments.repeats)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
