"""A crude, deliberately pessimistic cost estimate of one run: it sets the RQ job timeout
(RQ's 180 s default would kill real runs) and is shown on the run record.

Model: cells = the specimen's area / cell size² (the splitting test's disc covers π/4 of
its width × height square); springs ≈ 2 integration points × 3 facets per cell; load increments from the
strain the run must reach (the solver's stop rule, ``stop_rule.expected_final_strain``)
at ``strain_increment``, plus as many again at ``min_strain_increment`` over the last
part of the path where springs crack. Passes over all springs per increment: explicit, a
quarter of ``solver.max_iterations`` (at most 2 000); implicit, ``max_newton_iterations``
Newton iterations of IMPLICIT_PASSES_PER_NEWTON passes each (a spring evaluation and
about 15 preconditioned GMRES iterations) plus, for the half of the increments the
explicit method finishes, IMPLICIT_FALLBACK_PASSES relaxation steps (C2, 2 mm cells,
measured: docs/BENCHMARKS.md); rate, the steps the plates need to reach the final strain
at ``solver.rate_speed`` first-cracking controls per loading period, the first-cracking
control taken as RATE_FIRST_CRACKING_STRAINS cracking strains f_t/E of the strain length
(measured 3.4-3.7 in compression, 6.0 in biaxial compression, 0.5-2.3 in the other
tests), the period as RATE_STEPS_PER_CELL steps per cell along the strain length
(measured 4.0 on C2, C3 and C5), and the run RATE_SLOWDOWN times the steps at the base
speed (the slow start and approach to the peak; C3 full curves: 23 060-25 204 steps
against 77 000 estimated). Seconds = spring updates
/ Settings.spring_updates_per_s. The timeout is 4× that plus two minutes, clamped to
[job_timeout_min_s, job_timeout_max_s].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mesocrete.labtests import lab_test, setup_of
from mesocrete.mechanics.stop_rule import expected_final_strain
from mesocrete.spec import SpecimenSpec

_SPRINGS_PER_CELL = 6
_ITERATIONS_CAP = 2000
IMPLICIT_PASSES_PER_NEWTON = 25
IMPLICIT_FALLBACK_PASSES = 500
RATE_STEPS_PER_CELL = 4.5
RATE_FIRST_CRACKING_STRAINS = 2.0
RATE_SLOWDOWN = 2.0


@dataclass(frozen=True)
class CostEstimate:
    cells: int
    spring_updates: float
    seconds: float
    timeout_s: int


def estimate_cost(spec: SpecimenSpec, *, spring_updates_per_s: float,
                  timeout_min_s: int, timeout_max_s: int) -> CostEstimate:
    cells = spec.geometry.estimated_cells
    if lab_test(spec.loading.test).shape == "disc":   # mean cell size from the square, cells in the disc
        cells = max(1, round(cells * math.pi / 4))
    loading = spec.loading
    target = expected_final_strain(loading)
    increments = target / loading.strain_increment
    if loading.deliver != "modulus":
        increments += 0.25 * target / loading.min_strain_increment
    solver = spec.solver
    if spec.solution_method == "rate":
        updates = _SPRINGS_PER_CELL * cells * _rate_steps(spec, target)
        seconds = 2.0 + updates / spring_updates_per_s
        timeout = int(min(max(4 * seconds + 120, timeout_min_s), timeout_max_s))
        return CostEstimate(cells=cells, spring_updates=updates, seconds=seconds,
                            timeout_s=timeout)
    if spec.solution_method == "implicit":
        iterations = (solver.max_newton_iterations * IMPLICIT_PASSES_PER_NEWTON
                      + 0.5 * IMPLICIT_FALLBACK_PASSES)
    else:
        iterations = min(solver.max_iterations / 4, _ITERATIONS_CAP)
    updates = _SPRINGS_PER_CELL * cells * increments * iterations
    seconds = 2.0 + updates / spring_updates_per_s
    timeout = int(min(max(4 * seconds + 120, timeout_min_s), timeout_max_s))
    return CostEstimate(cells=cells, spring_updates=updates, seconds=seconds, timeout_s=timeout)


def _rate_steps(spec: SpecimenSpec, final_strain: float) -> float:
    """Steps of a rate run to final_strain (module docstring)."""
    g, mortar = spec.geometry, spec.materials.mortar
    # the test's strain length (mesocrete.labtests): the diameter for the disc
    length = setup_of(spec).strain_length
    cell_size = math.sqrt(g.width_mm * g.height_mm / max(g.estimated_cells, 1))
    period_steps = RATE_STEPS_PER_CELL * length / cell_size
    cracking_strain = mortar.tensile_strength_mpa / mortar.elastic_modulus_mpa
    control_per_period = spec.solver.rate_speed * RATE_FIRST_CRACKING_STRAINS * cracking_strain
    if not control_per_period > 0:     # f_t/E below a float's range: no finite estimate
        return math.inf
    periods = final_strain / control_per_period
    return RATE_SLOWDOWN * periods * period_steps
