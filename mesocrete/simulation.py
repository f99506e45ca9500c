"""simulate(spec): the whole run — geometry, network, solver, summary.

The one entry point the CLI and the worker call. Talks to the world only through the
on_progress callback (STYLE principle 6).
"""

from __future__ import annotations

import time

from . import __version__, analysis
from .cracks import summary_aggregate_cracks, summary_patterns
from .geometry import build_mesh
from .labtests import lab_test
from .mechanics.network import build_network
from .mechanics.result import SimulationResult
from .mechanics import threading_layers
from .mechanics.solver import ProgressCallback, SolverError, solve
from .spec import SpecimenSpec

__all__ = ["simulate", "warm_up", "SolverError"]


def simulate(spec: SpecimenSpec, *,
             on_progress: ProgressCallback | None = None) -> SimulationResult:
    started = time.perf_counter()
    if on_progress is not None:
        on_progress({"fraction": 0.0, "strain": 0.0, "stress_mpa": 0.0, "elapsed_s": 0.0,
                     "eta_s": None, "stage": "mesh"})
    mesh = build_mesh(spec)
    network = build_network(mesh, spec)
    mesh_time = time.perf_counter() - started
    threading_layers.configure()
    output = solve(mesh, network, spec, on_progress=on_progress)
    wall = time.perf_counter() - started
    summary = _summary(spec, mesh, network, output, wall, mesh_time)
    return SimulationResult(spec=spec, mesh=mesh, curve=output.curve, frames=output.frames,
                            summary=summary)


def _summary(spec: SpecimenSpec, mesh, network, output, wall: float, mesh_time: float) -> dict:
    """The run's summary, one section per function; the sections' order is the keys'
    order (the archive, the API and the golden files read it as is)."""
    curve = output.curve
    peak_stress, strain_at_peak, peak_index = analysis.peak(curve)
    return {
        **_peak_summary(spec, curve, peak_stress, strain_at_peak, peak_index),
        **test_results(spec, curve),
        **_curve_summary(curve),
        **_mesh_summary(mesh, network),
        **_solver_summary(output),
        **_timing_summary(output, wall, mesh_time),
        **_energy_summary(mesh, output, peak_index),
        **_provenance_summary(spec, mesh, output),
        **_aggregate_fracture_summary(spec, mesh, output, peak_index),
    }


def _peak_summary(spec: SpecimenSpec, curve: dict, peak_stress: float, strain_at_peak: float,
                  peak_index: int) -> dict:
    return {
        "test": spec.loading.test,
        "peak_stress_mpa": peak_stress,
        "strain_at_peak": strain_at_peak,
        "peak_force_n": float(curve["force_n"][peak_index]) if peak_index >= 0 else 0.0,
    }


def _curve_summary(curve: dict) -> dict:
    return {
        "initial_modulus_mpa": analysis.initial_modulus(curve),
        "poisson_ratio": analysis.poisson_ratio(curve),
        "final_strain": float(curve["strain"][-1]),
        "final_stress_mpa": float(curve["stress_mpa"][-1]),
    }


def _mesh_summary(mesh, network) -> dict:
    return {
        "n_cells": mesh.n_cells,
        "n_facets": mesh.n_facets,
        "n_springs": network.n_springs,
        "n_aggregates": mesh.n_aggregates,
        "aggregate_area_fraction": mesh.stats.get("achieved_area_fraction", 0.0),
        "target_aggregate_area_fraction": mesh.stats.get("target_area_fraction", 0.0),
    }


def _solver_summary(output) -> dict:
    timestep = output.timestep
    return {
        "n_increments": int(len(output.curve["strain"])),
        "method": output.method,
        "steps": output.steps,
        **output.solver_stats,
        "time_step": timestep.dt if timestep else None,
        "stable_time_step": timestep.stable_limit if timestep else None,
        "mass_scaled": timestep.mass_scaled if timestep else None,
    }


def _timing_summary(output, wall: float, mesh_time: float) -> dict:
    return {
        "wall_time_s": wall,
        "mesh_time_s": mesh_time,
        "solve_time_s": output.loop_time_s,
        "solve_time_by_question_s": output.time_by_question_s,
        "spring_updates_per_s": output.spring_updates / max(output.loop_time_s, 1e-9),
    }


def _energy_summary(mesh, output, peak_index: int) -> dict:
    curve = output.curve
    return {
        "energy_balance_error": analysis.energy_balance_error(curve),
        "crack_pattern": summary_patterns(mesh, output.frames),
        "energy": {name: float(curve[name][-1]) for name in
                   ("external_work", "elastic_energy", "dissipated_energy",
                    "kinetic_energy", "damping_energy")},
        # by mechanism (analysis.dissipation_split), at the end and at the peak
        "dissipation": {**analysis.dissipation_split(curve),
                        "at_peak": (analysis.dissipation_split(curve, peak_index)
                                    if peak_index >= 0 else None)},
    }


def _provenance_summary(spec: SpecimenSpec, mesh, output) -> dict:
    return {
        "unconverged_increments": output.unconverged_increments,
        "warnings": list(mesh.stats.get("warnings", [])) + output.warnings,
        "deliver": spec.loading.deliver,
        "seed": spec.geometry.seed,
        "version": __version__,
        "spec_hash": spec.spec_hash(),
    }


def _aggregate_fracture_summary(spec: SpecimenSpec, mesh, output, peak_index: int) -> dict:
    """Only with aggregate fracture on: integration points inside aggregates past their
    strength (as n_cracked), and the cracked facets inside aggregates at the peak and in
    the last frame."""
    if not spec.materials.aggregate_fracture:
        return {}
    cracked = output.curve["n_cracked_aggregate"]
    return {
        "n_cracked_aggregate": int(cracked[-1]),
        "n_cracked_aggregate_at_peak": int(cracked[peak_index]) if peak_index >= 0 else 0,
        "aggregate_cracks": summary_aggregate_cracks(mesh, output.frames),
    }


def test_results(spec: SpecimenSpec, curve: dict) -> dict:
    """The results of the spec's own test (its lab test's `results`), beside the common
    ones; a test that needs a reference run (the biaxial test's uniaxial strength of the
    same specimen) gets its peak stress."""
    test = lab_test(spec.loading.test)
    reference = test.reference(spec)
    strength = simulate(reference).summary["peak_stress_mpa"] if reference is not None else None
    return test.results(spec, curve, strength)


#: A specimen small enough to run in well under a second once compiled.
_WARM_UP_SPEC = {
    "geometry": {"width_mm": 8.0, "height_mm": 8.0, "cell_size_mm": 2.0},
    "aggregates": {"enabled": False},
    "materials": {"model": "paper"},   # the paper law's kernels; the loop adds the others
    "loading": {"deliver": "modulus", "n_frames": 1},
}


#: The runs that compile every kernel: one per solution method with its own kernels (the
#: rate method runs the explicit one's) and one per other specialisation of the explicit
#: kernels (kernels.RELAX: the coupled law, large kinematics; a test checks that every one
#: is here). In an order that two processes share out evenly, each taking the next as it
#: finishes (compile times measured one after another: implicit 28 s, large and coupled
#: 23 s, explicit 15 s, coupled 21 s, large 14 s).
_WARM_UP_RUNS = (
    {"solver.method": "implicit"},
    {"solver.method": "explicit", "materials.model": "coupled", "solver.kinematics": "large"},
    {"solver.method": "explicit"},
    {"solver.method": "explicit", "materials.model": "coupled"},
    {"solver.method": "explicit", "solver.kinematics": "large"},
)


def _warm_up_run(changes: dict) -> None:
    simulate(SpecimenSpec.model_validate(_WARM_UP_SPEC).with_values(changes))


def warm_up(processes: int = 1) -> float:
    """Compile (or load from the numba cache) every kernel; returns the seconds it took.

    Call once per process (a worker at start-up) so that no job pays for compilation.
    processes > 1: the kernels are first compiled into the cache by that many processes
    side by side (numba compiles on one core), then loaded here; only worth it while the
    cache is cold (`make test` on a fresh clone).
    """
    started = time.perf_counter()
    if processes > 1:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        # spawn: a fresh interpreter per process, whatever numba state this one has
        with ProcessPoolExecutor(processes, mp_context=multiprocessing.get_context("spawn")) \
                as pool:
            list(pool.map(_warm_up_run, _WARM_UP_RUNS))
    for changes in _WARM_UP_RUNS:
        _warm_up_run(changes)
    return time.perf_counter() - started
