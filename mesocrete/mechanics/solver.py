"""Explicit dynamic relaxation under displacement control (paper §4).

The loop, in Python because it decides, logs and records (the kernels do the arithmetic):
  for each load increment
    ramp the top plate down by Δu over enough steps that the loading stays quasi-static,
    relax until the out-of-balance forces and moments fall below the criterion,
    record a curve point (stress, strain, energies), maybe a frame, adapt the increment,
    stop as soon as what the spec asks for ('modulus', 'peak', 'full') is known.

Raises SolverError (with a specific cause) on NaN/Inf, on growth of the kinetic energy
beyond the work put in (the signature of an unstable time step), or on a time step
above the stable limit — never returns such a result.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from typing import Callable

import numba
import numpy as np

from ..geometry.mesh import SIDE_LEFT, SIDE_RIGHT, Mesh
from ..spec import Solver, SpecimenSpec
from . import kernels
from .laws import LAW_SOFTENING
from .network import Network
from .result import CURVE_COLUMNS, Frame
from .stiffness import TimeStep, UnstableTimeStepError, stable_time_step

DEFAULT_TIME_STEP_SAFETY = Solver.model_fields["time_step_safety"].default

#: Kinetic energy may never exceed this multiple of the work put in (energy balance says
#: it is at most 1×); beyond it the integration is unstable.
ENERGY_LIMIT_FACTOR = 2.0
#: Post-peak, 'peak' runs stop once the stress has fallen below this fraction of the peak.
PEAK_CONFIRM_FRACTION = 0.9
#: An increment in which more than this fraction of the softening springs crack is "busy":
#: the next one is halved (down to loading.min_strain_increment); a quiet one (a quarter of
#: that, and no sharp stress drop) lets it grow again by 1.5×.
CRACKING_FRACTION = 0.002
#: A run in which more than this fraction of the increments ended at max_iterations
#: (out of balance) is refused: its curve is not a quasi-static answer. Once the run has
#: MIN_INCREMENTS_FOR_CONVERGENCE_CHECK increments, or at its end, whichever comes first.
MAX_UNCONVERGED_FRACTION = 0.2
MIN_INCREMENTS_FOR_CONVERGENCE_CHECK = 5
#: 'modulus' runs stop after this many elastic increments.
MODULUS_INCREMENTS = 6


class SolverError(RuntimeError):
    """The run cannot give a trustworthy result; the message says why."""


ProgressCallback = Callable[[dict], None]
FrameCallback = Callable[[Frame], None]


@dataclass
class SolverState:
    """All mutable arrays of a run (struct of arrays, allocated once)."""

    displacement: np.ndarray
    velocity: np.ndarray
    body_force: np.ndarray
    opening: np.ndarray
    plastic_n: np.ndarray
    plastic_s: np.ndarray
    failed: np.ndarray
    force_n: np.ndarray
    force_s: np.ndarray
    delta_n: np.ndarray
    delta_s: np.ndarray
    edge_force: np.ndarray
    spring_work: np.ndarray
    residual_sq: np.ndarray
    damping_work: np.ndarray
    kinetic: np.ndarray
    external_work: np.ndarray = field(default_factory=lambda: np.zeros(1))
    active: np.ndarray = field(default_factory=lambda: np.ones(0, np.uint8))

    @classmethod
    def zeros(cls, network: Network) -> "SolverState":
        nb, ns, ne = network.n_bodies, network.n_springs, network.n_edges
        return cls(
            displacement=np.zeros((nb, 3)), velocity=np.zeros((nb, 3)),
            body_force=np.zeros((nb, 3)), opening=np.zeros(ns), plastic_n=np.zeros(ns),
            plastic_s=np.zeros(ns), failed=np.zeros(ns, np.int8), force_n=np.zeros(ns),
            force_s=np.zeros(ns), delta_n=np.zeros(ns), delta_s=np.zeros(ns),
            edge_force=np.zeros((ne, 4)), spring_work=np.zeros(ns),
            residual_sq=np.zeros(nb), damping_work=np.zeros(nb), kinetic=np.zeros(nb),
            active=np.ones(nb, np.uint8))

    # --- energies (N·mm) ----------------------------------------------------------------
    def stored_energy(self) -> float:
        return float(np.sum(0.5 * self.force_n * (self.delta_n - self.plastic_n)
                            + 0.5 * self.force_s * (self.delta_s - self.plastic_s)))

    def energies(self) -> dict[str, float]:
        stored = self.stored_energy()
        work = float(np.sum(self.spring_work))
        return {
            "external_work": float(self.external_work[0]),
            "elastic_energy": stored,
            "dissipated_energy": work - stored,
            "kinetic_energy": float(np.sum(self.kinetic)),
            "damping_energy": float(np.sum(self.damping_work)),
        }


#: Networks with fewer edges than this (about 700 cells) are solved on one thread, where
#: a second one costs more in scheduling than it gains (TBB, 307 cells / 877 edges: 0.9×;
#: C2, 3 700 edges: 1.5× faster to the peak, 7.2 -> 4.7 s, and no slower with the other
#: core busy; bench/bench_solver.py). The paper's specimens at 2 mm have 0.9 (C3) to 15
#: (C1) thousand edges. The environment variable MESOCRETE_PARALLEL_MIN_EDGES overrides it
#: (0: always parallel).
PARALLEL_MIN_EDGES = int(os.environ.get("MESOCRETE_PARALLEL_MIN_EDGES", "2000"))


def solver_threads(network: Network, available: int) -> int:
    """Threads the relaxation of this network uses (1 below PARALLEL_MIN_EDGES)."""
    return available if network.n_edges >= PARALLEL_MIN_EDGES else 1


def relax(network: Network, state: SolverState, timestep: TimeStep, *, max_steps: int,
          ramp_steps: int = 0, plate_step: float = 0.0, tolerance: float,
          reaction_floor: float = 0.0, check_every: int, damping: float,
          skip_balanced: bool = False,
          energy_limit_factor: float = ENERGY_LIMIT_FACTOR) -> tuple[int, int, float]:
    """One call of the relaxation kernel; returns (steps, status, residual ratio).

    Converged: out-of-balance norm ≤ tolerance · max(|plate reaction|, reaction_floor).
    """
    n = network
    s = state
    threads = numba.get_num_threads()
    numba.set_num_threads(solver_threads(network, threads))
    try:
        return kernels.relax(
            max_steps, ramp_steps, plate_step, n.top_plate, tolerance, reaction_floor,
            check_every,
            energy_limit_factor,
            n.body_a, n.body_b, n.lever_a, n.lever_b, n.normal, n.kn, n.ks, n.law,
            n.tensile_force, n.yield_deformation, n.cohesion, n.tan_friction, n.tan_residual,
            n.crack_width_max, n.slip_max, n.body_edge_offsets, n.body_edge_index, n.body_edge_is_b,
            n.free, timestep.mass, n.lever, damping, timestep.dt, skip_balanced,
            s.displacement, s.velocity, s.body_force, s.opening, s.plastic_n, s.plastic_s,
            s.failed, s.force_n, s.force_s, s.delta_n, s.delta_s, s.edge_force, s.spring_work,
            s.residual_sq, s.damping_work, s.kinetic, s.external_work, s.active)
    finally:
        numba.set_num_threads(threads)


def check_status(status: int, steps: int, timestep: TimeStep) -> None:
    if status == kernels.STATUS_NOT_FINITE:
        raise SolverError(
            f"non-finite forces or velocities after {steps} steps (time step {timestep.dt:.4g}, "
            f"stable limit {timestep.stable_limit:.4g}): the run is numerically unstable")
    if status == kernels.STATUS_ENERGY_GROWTH:
        raise SolverError(
            f"kinetic energy grew beyond {ENERGY_LIMIT_FACTOR:g}× the work put in after "
            f"{steps} steps: the time step ({timestep.dt:.4g}) is above the stable limit "
            f"of this network (computed bound {timestep.stable_limit:.4g})")


def crack_width_per_facet(network: Network, state: SolverState) -> np.ndarray:
    """Inelastic opening (mm) of each facet: max over its two points of δ − F/kn."""
    n = 2 * network.n_facets
    kn = network.per_spring(network.kn[: network.n_facets])
    softening = network.per_spring(network.law[: network.n_facets]) == LAW_SOFTENING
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
    steps: int
    spring_updates: int
    loop_time_s: float
    timestep: TimeStep
    unconverged_increments: int
    warnings: list[str]


def solve(mesh: Mesh, network: Network, spec: SpecimenSpec, *,
          on_progress: ProgressCallback | None = None,
          on_frame: FrameCallback | None = None) -> SolveOutput:
    """Load the specimen in displacement control until the spec's question is answered."""
    try:
        timestep = stable_time_step(network, spec)
    except UnstableTimeStepError as error:
        raise SolverError(str(error)) from None
    solver, loading, materials = spec.solver, spec.loading, spec.materials
    state = SolverState.zeros(network)
    height, area = mesh.height, mesh.width * mesh.thickness
    left, right = _lateral_cells(mesh)

    # Per-step plate movement: a small fraction of a typical spring's cracking deformation.
    softening = network.law == LAW_SOFTENING
    n_softening_springs = 2 * int(softening.sum())
    cracking = (network.tensile_force[softening] / network.kn[softening]
                if softening.any() else
                np.array([materials.mortar.tensile_strength_mpa
                          / materials.mortar.elastic_modulus_mpa * 2 * mesh.height]))
    # ... at the default time step, and in proportion to the step otherwise, so that the
    # loading rate per unit of (pseudo-)time, and with it the answer, does not depend on
    # time_step_safety (measured before: C3 post-peak stress 10.0 vs 14.0 MPa at 0.9 vs 0.5).
    step_ratio = (timestep.dt / timestep.stable_limit) / DEFAULT_TIME_STEP_SAFETY
    plate_step_max = solver.plate_step_fraction * float(np.median(cracking)) * step_ratio

    increment = loading.strain_increment
    strain = 0.0
    rows: list[dict] = []
    keeper = _FrameKeeper(wanted=loading.n_frames,
                          spacing=max(loading.max_strain / max(loading.n_frames, 1) / 8,
                                      loading.strain_increment))
    peak_stress, peak_index = 0.0, -1
    total_steps = 0
    unconverged = 0
    warnings: list[str] = []
    cracked_before = 0
    previous_stress = 0.0
    fraction = 0.0
    started = time.perf_counter()

    while True:
        step_displacement = increment * height
        ramp_steps = max(1, math.ceil(step_displacement / plate_step_max))
        plate_step = step_displacement / ramp_steps
        # The criterion is relative to the peak reaction reached so far, not the present
        # one: every point of the curve then settles to the same absolute stress error
        # (tolerance × peak). Relative to the present reaction it tightened 2.4× down the
        # softening branch, where the softened specimen relaxes slowest (C1: up to 5 000
        # steps per increment; with the floor 30 % fewer steps in all, same peak).
        steps, status, ratio = relax(
            network, state, timestep, max_steps=ramp_steps + solver.max_iterations,
            ramp_steps=ramp_steps, plate_step=plate_step, tolerance=solver.tolerance,
            reaction_floor=peak_stress * area, check_every=solver.check_every,
            damping=solver.damping, skip_balanced=solver.skip_balanced)
        total_steps += steps
        check_status(status, total_steps, timestep)
        if status == kernels.STATUS_MAX_ITERATIONS:
            unconverged += 1
        strain = -state.displacement[network.top_plate, 1] / height
        stress = state.body_force[network.top_plate, 1] / area
        cracked = int(np.count_nonzero(state.failed))
        lateral = 0.0
        if len(left) and len(right):
            lateral = float(state.displacement[right, 0].mean()
                            - state.displacement[left, 0].mean()) / mesh.width
        row = {"strain": strain, "stress_mpa": stress, "lateral_strain": lateral,
               **state.energies(), "n_cracked": cracked, "iterations": steps}
        rows.append(row)

        is_peak = stress > peak_stress
        if is_peak:
            peak_stress, peak_index = stress, len(rows) - 1
        frame = None
        if keeper.due(strain) or (is_peak and keeper.wanted > 0):
            frame = Frame(index=-1, strain=strain, stress_mpa=stress,
                          crack_width=crack_width_per_facet(network, state),
                          displacement=state.displacement[: network.n_cells].astype(np.float32))
            if keeper.due(strain):
                keeper.add(frame)
            if is_peak:
                keeper.peak = Frame(**{**frame.__dict__, "is_peak": True})
            if on_frame is not None:
                on_frame(frame)

        # ---- stop as soon as the question is answered -------------------------------
        post_peak = peak_index >= 0 and stress < peak_stress * 0.999 and peak_index < len(rows) - 1
        done = False
        if loading.deliver == "modulus":
            done = len(rows) >= MODULUS_INCREMENTS
        elif loading.deliver == "peak":
            done = post_peak and stress < PEAK_CONFIRM_FRACTION * peak_stress
        else:
            done = post_peak and stress < loading.stop_stress_fraction * peak_stress
        if strain >= loading.max_strain and not done:
            done = True
            if loading.deliver != "modulus" and not post_peak:
                warnings.append(f"reached max_strain {loading.max_strain:g} before the peak")
        elapsed = time.perf_counter() - started
        if on_progress is not None:
            # Never backwards: the post-peak estimate can dip when the stress recovers.
            fraction = max(fraction, _progress_fraction(loading, strain, stress, peak_stress,
                                                        post_peak, len(rows)))
            on_progress({"fraction": 1.0 if done else fraction, "strain": strain,
                         "stress_mpa": stress, "elapsed_s": elapsed,
                         "eta_s": 0.0 if done else elapsed * (1 - fraction) / max(fraction, 1e-3),
                         "stage": "done" if done else ("post-peak" if post_peak else "loading"),
                         "steps": total_steps, "n_cracked": cracked})
        if (done or len(rows) >= MIN_INCREMENTS_FOR_CONVERGENCE_CHECK) \
                and unconverged > MAX_UNCONVERGED_FRACTION * len(rows):
            raise SolverError(
                f"relaxation did not converge in {unconverged} of {len(rows)} load increments "
                f"(out-of-balance ratio {ratio:.2e} > tolerance {solver.tolerance:g} after "
                f"{solver.max_iterations} iterations): the curve would not be quasi-static; "
                "raise solver.max_iterations, keep solver.mass_scaling on, or use a coarser "
                "solver.tolerance")
        if done:
            break

        # ---- adapt the increment: small where springs are cracking ------------------
        new_cracks = cracked - cracked_before
        cracked_before = cracked
        busy = CRACKING_FRACTION * max(n_softening_springs, 1)
        if new_cracks > busy or (post_peak and stress < previous_stress - 0.02 * peak_stress):
            increment = max(increment * 0.5, loading.min_strain_increment)
        elif new_cracks < 0.25 * busy:
            increment = min(increment * 1.5, loading.strain_increment)
        previous_stress = stress

    loop_time = time.perf_counter() - started
    curve = {name: np.array([r[name] for r in rows],
                            dtype=np.int64 if name in ("n_cracked", "iterations") else np.float64)
             for name in CURVE_COLUMNS}
    if unconverged:
        warnings.append(f"{unconverged} of {len(rows)} increments reached max_iterations "
                        "before the out-of-balance criterion")
    return SolveOutput(curve=curve, frames=keeper.final(), steps=total_steps,
                       spring_updates=total_steps * network.n_springs, loop_time_s=loop_time,
                       timestep=timestep, unconverged_increments=unconverged,
                       warnings=warnings)


def _progress_fraction(loading, strain, stress, peak_stress, post_peak, n_rows) -> float:
    if loading.deliver == "modulus":
        return min(n_rows / MODULUS_INCREMENTS, 1.0)
    by_strain = strain / loading.max_strain
    if not post_peak:
        return max(by_strain, 0.5 * min(strain / 0.0025, 0.95))
    end = PEAK_CONFIRM_FRACTION if loading.deliver == "peak" else loading.stop_stress_fraction
    drop = (peak_stress - stress) / max(peak_stress * (1 - end), 1e-12)
    return max(by_strain, 0.5 + 0.5 * min(max(drop, 0.0), 0.99))
