"""A typical run time (mesh and solver) for a spec, read from this archive's own finished
runs.

backend/cost.py's estimate is deliberately pessimistic (it sets the job timeout); a user
deciding whether to wait wants the typical time on this lab's machines. That is taken
from the newest finished runs that asked the same question the same way — the same lab
test (`loading.test`), the same question (`loading.deliver`) and the same solution
method — scaled to the spec's cell count by work ∝ cells^WORK_EXPONENT (the explicit
method's full curves, 1 247 to 19 976 cells: docs/BENCHMARKS.md, "Solution methods"),
and only from runs within MAX_CELL_RATIO of its size. The median of those. None when the
archive holds no such run: the service does not guess.
"""

from __future__ import annotations

import json
import statistics
from collections.abc import Iterable
from dataclasses import dataclass

#: Growth of a run's work with its cell count (passes × springs, measured).
WORK_EXPONENT = 1.16
#: Runs more than this many times larger or smaller are not scaled from.
MAX_CELL_RATIO = 4.0
#: Finished runs read per forecast, newest first.
RECENT_RUNS = 200


@dataclass(frozen=True)
class Forecast:
    seconds: float
    runs: int                 # how many archived runs it is the median of


def question_of(spec_canonical: str) -> tuple[str, str, str]:
    """(test, deliver, method) of a canonical spec JSON (older archives' specs may lack
    the test or state no method: the defaults of their time)."""
    data = json.loads(spec_canonical)
    loading, solver = data.get("loading") or {}, data.get("solver") or {}
    return (loading.get("test", "compression"), loading.get("deliver", "full"),
            solver.get("method", "explicit"))


def forecast(spec_canonical: str, cells: int,
             history: Iterable[tuple[str, int, float]]) -> Forecast | None:
    """history: (spec_canonical, estimated_cells, wall_time_s) of finished runs."""
    question = question_of(spec_canonical)
    scaled = []
    for canonical, their_cells, seconds in history:
        if seconds is None or their_cells <= 0 or not (
                1 / MAX_CELL_RATIO <= cells / their_cells <= MAX_CELL_RATIO):
            continue
        if question_of(canonical) == question:
            scaled.append(seconds * (cells / their_cells) ** WORK_EXPONENT)
    if not scaled:
        return None
    return Forecast(seconds=statistics.median(scaled), runs=len(scaled))
