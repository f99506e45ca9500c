"""The quasi-static loading of a specimen: one increment loop for both solution methods.

The loop, in Python because it decides, logs and records (the methods do the arithmetic):
  for each load increment
    move the top plate down by Δu and let the method bring the bodies to equilibrium
      (`explicit.ExplicitMethod`: dynamic relaxation; `implicit.ImplicitMethod`:
      Newton–Krylov); an implicit increment that does not converge is settled by the
      explicit method instead (counted);
    record a curve point (stress, strain, energies), maybe a frame, adapt the increment,
    stop as soon as what the spec asks for is known (`stop_rule.StopRule`).

Raises SolverError (with a specific cause) instead of returning an untrustworthy result.
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass, field
from typing import Callable

import numba
import numpy as np

from ..geometry.mesh import FACET_AGGREGATE, SIDE_LEFT, SIDE_RIGHT, Mesh
from ..spec import SpecimenSpec
from .explicit import ExplicitMethod, solver_threads
from .implicit import ImplicitMethod
from .laws import CRACKING_LAWS
from .network import Network
from .rate import (RateMethod, balanced_reaction, quasi_static_measures, quasi_static_summary,
                   speed_network)
from .result import Frame, curve_columns
from ..labtests import Setup, setup_of
from .state import IncrementOutcome, SolverError, SolverState
from .stiffness import TimeStep
from .stop_rule import MODULUS_INCREMENTS, QuestionClock, StopRule

__all__ = ["solve", "SolverError", "SolveOutput", "crack_width_per_facet"]

#: An increment in which more than this fraction of the softening springs crack is "busy":
#: the next one is halved (down to loading.min_strain_increment); a quiet one (a quarter of
#: that, and no sharp stress drop) lets it grow again by 1.5×.
CRACKING_FRACTION = 0.002
#: A run in which more than this fraction of the increments ended unconverged (explicit:
#: at max_iterations, out of balance) is refused: its curve is not a quasi-static answer.
#: Once the run has MIN_INCREMENTS_FOR_CONVERGENCE_CHECK increments, or at its end.
MAX_UNCONVERGED_FRACTION = 0.2
MIN_INCREMENTS_FOR_CONVERGENCE_CHECK = 5
#: Implicit increments that took more Newton iterations than this do not let the next
#: increment grow.
HARD_NEWTON_ITERATIONS = 8
#: Increments the explicit method finishes for the implicit one relax to this multiple of
#: solver.residual_tolerance (at most solver.tolerance): dynamic relaxation reaches 1e-6
#: only slowly, but the implicit tolerance must still govern them, or tightening it would
#: not tighten the curve.
FALLBACK_TOLERANCE_FACTOR = 100.0
#: The explicit method starts from Newton's best iterate only when that is this close to
#: balance (out-of-balance ratio); otherwise it ramps the increment from the converged
#: state (to solver.tolerance, as an explicit run would). The out-of-balance forces do work over the jump to the iterate that no energy
#: term holds (aggregates 100x stiffer than mortar: 8 % of the plate's work from a 3e-2
#: iterate); near balance it is negligible.
SETTLE_FROM_BEST_BELOW = 1e-2

ProgressCallback = Callable[[dict], None]


@contextlib.contextmanager
def _thread_limit(network: Network):
    threads = numba.get_num_threads()
    numba.set_num_threads(solver_threads(network, threads))
    try:
        yield
    finally:
        numba.set_num_threads(threads)


def crack_width_per_facet(network: Network, state: SolverState) -> np.ndarray:
    """Inelastic opening (mm) of each facet: max over its two points of δ − F/kn."""
    n = 2 * network.n_facets
    kn, softening = network.facet_points
    elastic = state.delta_n[:n] - state.plastic_n[:n]
    width = np.where(softening & (elastic > 0), elastic - state.force_n[:n] / kn, 0.0)
    return np.maximum(width, 0.0).reshape(-1, 2).max(axis=1).astype(np.float32)


def _lateral_cells(mesh: Mesh) -> tuple[np.ndarray, np.ndarray]:
    """Cells on the left and right edges in the middle third of the height."""
    mid = (mesh.boundary_endpoints[:, :, 1].mean(axis=1) - mesh.height / 2)
    middle = np.abs(mid) <= mesh.height / 6
    left = np.unique(mesh.boundary_cell[(mesh.boundary_side == SIDE_LEFT) & middle])
    right = np.unique(mesh.boundary_cell[(mesh.boundary_side == SIDE_RIGHT) & middle])
    return left, right


@dataclass
class _FrameKeeper:
    """Frames at evenly spaced strains with bounded memory: when twice the wanted number
    are held, the spacing doubles and every other frame goes. The peak frame is kept
    apart and replaced while the stress still rises."""

    wanted: int
    spacing: float
    frames: list[Frame] = field(default_factory=list)
    peak: Frame | None = None
    next_strain: float = 0.0

    def due(self, strain: float) -> bool:
        return self.wanted > 0 and strain >= self.next_strain

    def add(self, frame: Frame) -> None:
        self.frames.append(frame)
        self.next_strain = frame.strain + self.spacing
        if len(self.frames) > 2 * self.wanted:
            self.frames = self.frames[::2]
            self.spacing *= 2
            self.next_strain = self.frames[-1].strain + self.spacing

    def final(self) -> list[Frame]:
        frames = list(self.frames)
        if self.peak is not None:
            # The peak frame replaces a regular frame recorded at the same instant.
            frames = [f for f in frames if f.strain != self.peak.strain] + [self.peak]
        frames.sort(key=lambda f: f.strain)
        for index, frame in enumerate(frames):
            frame.index = index
        return frames


@dataclass
class SolveOutput:
    curve: dict[str, np.ndarray]
    frames: list[Frame]
    steps: int                    # passes over all springs (explicit steps, implicit evaluations)
    spring_updates: int
    loop_time_s: float
    timestep: TimeStep | None     # the explicit method's (None if it never ran)
    unconverged_increments: int
    warnings: list[str]
    method: str = "explicit"
    solver_stats: dict = field(default_factory=dict)
    #: loop seconds until each question up to loading.deliver was answered (QuestionClock)
    time_by_question_s: dict = field(default_factory=dict)


@dataclass
class _Counters:
    steps: int = 0
    newton_iterations: int = 0
    linear_iterations: int = 0
    factorizations: int = 0
    explicit_fallbacks: list[int] = field(default_factory=list)
    unconverged: int = 0

    def add(self, outcome: IncrementOutcome, method: str) -> None:
        self.steps += outcome.evaluations
        if method == "implicit":
            self.newton_iterations += outcome.iterations
            self.linear_iterations += outcome.linear_iterations
            self.factorizations += outcome.factorizations

    def implicit_stats(self) -> dict:
        return {"newton_iterations": self.newton_iterations,
                "linear_iterations": self.linear_iterations,
                "factorizations": self.factorizations,
                # no increment is cut (a failed one is settled by the explicit method);
                # the key stays for the summary's readers (the viewer, archived runs)
                "increment_cuts": 0,
                "explicit_fallback_increments": list(self.explicit_fallbacks)}


def solve(mesh: Mesh, network: Network, spec: SpecimenSpec, *,
          on_progress: ProgressCallback | None = None) -> SolveOutput:
    """Load the specimen in displacement control until the spec's question is answered."""
    with _thread_limit(network):
        return _solve(mesh, network, spec, on_progress)


def _solve(mesh, network, spec, on_progress) -> SolveOutput:
    return _Loading(mesh, network, spec, on_progress).run()


def _methods(mesh: Mesh, network: Network, spec: SpecimenSpec, state: SolverState):
    """The spec's method, and the explicit one if that is it (else made on a first fallback)."""
    if spec.solution_method == "implicit":
        return ImplicitMethod(network, spec, state), None
    if spec.solution_method == "rate":
        return RateMethod(network, spec, state, speed_network(mesh, network, spec)), None
    explicit = ExplicitMethod(network, spec, state)
    return explicit, explicit


class _Loading:
    """One run of the increment loop, its steps as methods over what they share: the
    state, the method, the records, the increment and the stop rule."""

    def __init__(self, mesh: Mesh, network: Network, spec: SpecimenSpec,
                 on_progress: ProgressCallback | None):
        self.mesh, self.network, self.spec, self.on_progress = mesh, network, spec, on_progress
        self.state = SolverState.zeros(network)
        self.method, self.explicit = _methods(mesh, network, spec, self.state)
        self.setup = setup_of(spec)
        self.measure = _Measures(mesh, network, self.setup)
        self.height, self.area = self.setup.strain_length, self.measure.stress_area
        self.left, self.right = _lateral_cells(mesh)
        self.n_softening_springs = 2 * int(np.isin(network.law, CRACKING_LAWS).sum())
        # the integration points inside aggregates, counted where they may crack
        self.aggregate_fracture = spec.materials.aggregate_fracture
        self.aggregate_points = np.flatnonzero(
            network.per_spring(mesh.facet_kind == FACET_AGGREGATE))
        loading = spec.loading
        self.increment = loading.strain_increment
        self.rows: list[dict] = []
        self.keeper = _FrameKeeper(wanted=loading.n_frames,
                                   spacing=max(loading.max_strain / max(loading.n_frames, 1) / 8,
                                               loading.strain_increment))
        self.stop = StopRule(loading)
        self.clock = QuestionClock(loading)
        self.counters = _Counters()
        self.warnings: list[str] = []
        self.cracked_before = 0
        self.previous_stress = 0.0
        self.fraction = 0.0
        self.started = time.perf_counter()

    def run(self) -> SolveOutput:
        """Increment, record, then stop (or refuse) or adapt the next increment."""
        while True:
            floor = self.stop.peak_stress * self.area
            outcome, hard = self._increment(floor)
            row = self._record_row(outcome, floor)
            strain, stress = row["strain"], row["stress_mpa"]
            is_peak = stress > self.stop.peak_stress
            done = self.stop.add(strain, stress)
            self.clock.add(strain, stress, time.perf_counter() - self.started)
            self._record_frame(strain, stress, is_peak, done)
            if self.stop.max_strain_before_peak:
                self.warnings.append(
                    f"reached max_strain {self.spec.loading.max_strain:g} before the peak")
            self._report_progress(strain, stress, row["n_cracked"], done)
            self._refuse_if_unconverged(done, outcome.residual_ratio)
            if done:
                return self._output(time.perf_counter() - self.started)
            self._adapt_increment(row["n_cracked"], stress, hard)

    def _increment(self, floor: float) -> tuple[IncrementOutcome, bool]:
        """Advance by one increment; also whether it was hard (too many Newton iterations
        for the next one to grow)."""
        outcome = self.method.advance(self.increment * self.height, floor)
        self.counters.add(outcome, self.method.name)
        hard = self.method.name == "implicit" and outcome.iterations > HARD_NEWTON_ITERATIONS
        if not outcome.advanced:
            outcome = self._fall_back(outcome, floor)
            hard = False  # an increment the explicit method finished grows back as in its run
        if not outcome.converged:
            self.counters.unconverged += 1
        return outcome, hard

    def _fall_back(self, failed: IncrementOutcome, floor: float) -> IncrementOutcome:
        """Settle an implicit increment that did not converge by the explicit method: from
        Newton's best iterate when that is near balance, else from the converged state."""
        if self.explicit is None:
            self.explicit = ExplicitMethod(self.network, self.spec, self.state)
        solver = self.spec.solver
        tolerance = min(solver.tolerance, FALLBACK_TOLERANCE_FACTOR * solver.residual_tolerance)
        if failed.best_ratio <= SETTLE_FROM_BEST_BELOW:
            outcome = self.explicit.settle_from(failed.best_displacement,
                                                self.increment * self.height,
                                                failed.best_reaction, floor, tolerance)
        else:
            outcome = self.explicit.advance(self.increment * self.height, floor)
        self.counters.add(outcome, self.explicit.name)
        self.counters.explicit_fallbacks.append(len(self.rows))
        self.method.forget_predictor()
        return outcome

    def _record_row(self, outcome: IncrementOutcome, floor: float) -> dict:
        """Append the curve's row of the state the increment ended in."""
        network, state = self.network, self.state
        control = float(np.dot(network.drive[0], state.displacement[network.driven[0]]))
        reaction = (balanced_reaction(network, state) if self.method.name == "rate"
                    else network.control_reaction(state.body_force))
        strain = control / self.height
        lateral = self._lateral_strain()
        row = {"strain": strain, "stress_mpa": reaction / self.area, "force_n": reaction,
               "displacement_mm": control, "lateral_strain": lateral,
               "volumetric_strain": lateral - strain,
               "volumetric_strain_cylinder": 2.0 * lateral - strain, **self.measure.extra(state),
               **state.energies(network), "n_cracked": int(np.count_nonzero(state.failed)),
               "iterations": outcome.iterations}
        self.rows.append(row)
        if self.method.name == "rate":
            row.update(quasi_static_measures(network, state, outcome.residual_ratio,
                                             row["kinetic_energy"], row["elastic_energy"], floor))
        if self.aggregate_fracture:
            row["n_cracked_aggregate"] = int(
                np.count_nonzero(state.failed[self.aggregate_points]))
        return row

    def _lateral_strain(self) -> float:
        """The widening of the middle third of the height over the width (0 without edges)."""
        if not (len(self.left) and len(self.right)):
            return 0.0
        u = self.state.displacement
        return float(u[self.right, 0].mean() - u[self.left, 0].mean()) / self.mesh.width

    def _record_frame(self, strain: float, stress: float, is_peak: bool, done: bool) -> None:
        """A frame when one is due, at a new peak, and at the end: the final crack pattern
        (a brittle specimen can fall from the peak to the end in one increment)."""
        keeper = self.keeper
        if keeper.wanted <= 0:
            return
        regular = keeper.due(strain) or done
        if not (regular or is_peak):
            return
        frame = Frame(index=-1, strain=strain, stress_mpa=stress,
                      crack_width=crack_width_per_facet(self.network, self.state),
                      displacement=self.state.displacement[: self.network.n_cells]
                      .astype(np.float32))
        if regular:
            keeper.add(frame)
        if is_peak:
            keeper.peak = Frame(**{**frame.__dict__, "is_peak": True})

    def _report_progress(self, strain: float, stress: float, cracked: int, done: bool) -> None:
        if self.on_progress is None:
            return
        elapsed = time.perf_counter() - self.started
        # Never backwards: the post-peak estimate can dip when the stress recovers.
        fraction = max(self.fraction, _progress_fraction(self.stop, strain, stress))
        self.fraction = fraction
        stage = "done" if done else ("post-peak" if self.stop.post_peak else "loading")
        eta = 0.0 if done else elapsed * (1 - fraction) / max(fraction, 1e-3)
        self.on_progress({"fraction": 1.0 if done else fraction, "strain": strain,
                          "stress_mpa": stress, "elapsed_s": elapsed, "eta_s": eta,
                          "stage": stage, "steps": self.counters.steps, "n_cracked": cracked})

    def _refuse_if_unconverged(self, done: bool, ratio: float) -> None:
        """Too many increments out of balance: the curve would not be quasi-static."""
        rows, unconverged = len(self.rows), self.counters.unconverged
        if not (done or rows >= MIN_INCREMENTS_FOR_CONVERGENCE_CHECK):
            return
        if unconverged > MAX_UNCONVERGED_FRACTION * rows:
            solver = self.spec.solver
            raise SolverError(
                f"relaxation did not converge in {unconverged} of {rows} load "
                f"increments (out-of-balance ratio {ratio:.2e} > tolerance "
                f"{solver.tolerance:g} after {solver.max_iterations} iterations): the curve "
                "would not be quasi-static; raise solver.max_iterations, keep "
                "solver.mass_scaling on, or use a coarser solver.tolerance")

    def _adapt_increment(self, cracked: int, stress: float, hard: bool) -> None:
        """Halve the increment where springs are cracking or the stress falls sharply; let a
        quiet, easy one grow it back."""
        loading, stop = self.spec.loading, self.stop
        new_cracks = cracked - self.cracked_before
        self.cracked_before = cracked
        busy = CRACKING_FRACTION * max(self.n_softening_springs, 1)
        dropping = stop.post_peak and stress < self.previous_stress - 0.02 * stop.peak_stress
        if new_cracks > busy or dropping:
            self.increment = max(self.increment * 0.5, loading.min_strain_increment)
        elif new_cracks < 0.25 * busy and not hard:
            self.increment = min(self.increment * 1.5, loading.strain_increment)
        self.previous_stress = stress

    def _output(self, loop_time: float) -> SolveOutput:
        """The curve's columns, the run's warnings and counts."""
        integers = ("n_cracked", "n_cracked_aggregate", "iterations", "flagged")
        curve = {name: np.array([r[name] for r in self.rows],
                                dtype=np.int64 if name in integers else np.float64)
                 for name in curve_columns(self.setup.test, self.aggregate_fracture,
                                           self.method.name)}
        counters, n_rows = self.counters, len(self.rows)
        if counters.unconverged:
            self.warnings.append(f"{counters.unconverged} of {n_rows} increments reached "
                                 "max_iterations before the out-of-balance criterion")
        if counters.explicit_fallbacks:
            self.warnings.append(f"{len(counters.explicit_fallbacks)} increments were settled "
                                 "by the explicit method (the implicit iteration did not "
                                 "converge)")
        stats = self._solver_stats(curve)  # (may warn: after the two warnings above)
        stepper = self.method if self.method.name == "rate" else self.explicit
        return SolveOutput(curve=curve, frames=self.keeper.final(), steps=counters.steps,
                           spring_updates=counters.steps * self.network.n_springs,
                           loop_time_s=loop_time,
                           timestep=stepper.timestep if stepper is not None else None,
                           unconverged_increments=counters.unconverged,
                           warnings=self.warnings, method=self.method.name,
                           solver_stats=stats,
                           time_by_question_s=self.clock.finish(loop_time))

    def _solver_stats(self, curve: dict) -> dict:
        """The method's own counts (implicit) or quasi-static quality (rate; warned when the
        peak was not quasi-static)."""
        if self.method.name == "implicit":
            return self.counters.implicit_stats()
        if self.method.name != "rate":
            return {}
        quality = quasi_static_summary(curve)
        if quality["peak_flagged"]:
            self.warnings.append(
                "the peak was not reached quasi-statically (kinetic over stored energy "
                f"{quality['kinetic_ratio_at_peak']:.2g}, plate imbalance "
                f"{quality['imbalance_at_peak']:.2g}): lower solver.rate_speed")
        return {**self.method.stats(), "quasi_static": quality}


class _Measures:
    """What the curve measures beyond the control: the nominal stress's area, the
    bending test's CMOD, the biaxial test's lateral stress."""

    def __init__(self, mesh: Mesh, network: Network, setup: Setup):
        self.network = network
        self.stress_area = setup.stress_area
        self.has_cmod = bool(network.cmod_cells[0] >= 0)
        self.lateral_area = mesh.height * mesh.thickness

    def extra(self, state: SolverState) -> dict:
        n, extra = self.network, {}
        if self.has_cmod:
            extra["cmod_mm"] = n.cmod(state.displacement)
        if n.servo_body >= 0:
            pushed = -float(np.dot(n.servo_direction, state.body_force[n.servo_body]))
            extra["lateral_stress_mpa"] = pushed / self.lateral_area
        return extra


def _progress_fraction(stop: StopRule, strain: float, stress: float) -> float:
    loading = stop.loading
    if loading.deliver == "modulus":
        return min(stop.n_points / MODULUS_INCREMENTS, 1.0)
    by_strain = strain / loading.max_strain
    if not stop.post_peak:
        return max(by_strain, 0.5 * min(strain / 0.0025, 0.95))
    drop = (stop.peak_stress - stress) / max(stop.peak_stress * (1 - stop.end_fraction), 1e-12)
    return max(by_strain, 0.5 + 0.5 * min(max(drop, 0.0), 0.99))
