"""The rate method (mechanics/rate.py): its loading period against an exact eigensolver,
the elastic answer it must reach, its energy balance with every term, determinism on one
and two threads, every lab test, and the quasi-static measures it records."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from mesocrete import preset
from mesocrete.mechanics.rate import KINETIC_LIMIT, loading_mode
from mesocrete.mechanics.stiffness import assemble_stiffness, free_dofs, stable_time_step
from mesocrete.simulation import simulate

from .conftest import small_spec
from .test_solver_properties import _run_with_threads


@pytest.mark.parametrize("mass_scaling", [True, False])
def test_the_period_is_that_of_the_mode_the_loading_excites(aggregate_network, mass_scaling):
    """Against shift-invert Lanczos on K x = λ M x (the masses the integrator uses): the
    period is within 2 % of the eigenmode that takes the largest share of the drive's
    load (Rayleigh's quotient: never longer than it), and that mode carries most of it."""
    spec, _, network = aggregate_network
    spec = spec.with_values({"solver.mass_scaling": mass_scaling})
    timestep = stable_time_step(network, spec, damping=spec.solver.rate_damping)
    mode = loading_mode(network, timestep)
    periods, participation = _eigenmodes(network, timestep, 6)
    excited = int(np.argmax(participation))
    assert participation[excited] > 0.5
    assert periods[excited] * 0.98 <= mode.period <= periods[excited] * (1 + 1e-9)
    assert mode.period_steps == pytest.approx(mode.period / timestep.dt)


def test_the_lowest_mode_of_a_slender_specimen_is_a_sway_the_loading_does_not_excite():
    """C5 (H/D = 8): the lowest mode takes none of the drive's load; the period the
    speed is set from is the excited one's, 4 times shorter."""
    from mesocrete.geometry import build_mesh
    from mesocrete.mechanics.network import build_network

    spec = preset("C5").resolved()
    network = build_network(build_mesh(spec), spec)
    timestep = stable_time_step(network, spec, damping=spec.solver.rate_damping)
    periods, participation = _eigenmodes(network, timestep, 4)
    excited = int(np.argmax(participation))
    assert participation[0] < 1e-3 and participation[excited] > 0.5
    assert periods[0] > 3 * periods[excited]
    assert loading_mode(network, timestep).period == pytest.approx(periods[excited], rel=0.02)


def _eigenmodes(network, timestep, count):
    """The `count` longest periods of the free bodies and the share of the drive's load
    (a uniform acceleration along it) each mode takes (mass-normalised participation)."""
    dofs = free_dofs(network)
    stiffness = assemble_stiffness(network)[dofs][:, dofs].tocsc()
    mass = timestep.mass.reshape(-1)[dofs]
    values, vectors = spla.eigsh(stiffness, k=count, M=sp.diags(mass).tocsc(), sigma=0.0,
                                 which="LM")
    order = np.argsort(values)
    values, vectors = values[order], vectors[:, order]
    direction = np.asarray(network.drive[0], dtype=float).copy()
    direction[2] = 0.0
    load = mass * np.tile(direction, len(dofs) // 3)
    participation = np.array([(v @ load) ** 2 / (v @ (mass * v)) for v in vectors.T])
    return 2.0 * math.pi / np.sqrt(values), participation / float(load @ (load / mass))


def test_the_speed_follows_the_specimen_not_the_cells():
    """The base speed is rate_speed × the first-cracking control per loading period: a
    finer mesh of the same specimen has more steps per period and a proportionally
    smaller step, and about the same control per period (the first-cracking control moves
    with the resolution as the stress concentrations do: 8 % from 4 to 2 mm cells)."""
    from mesocrete.geometry import build_mesh
    from mesocrete.mechanics.network import build_network
    from mesocrete.mechanics.rate import RateMethod
    from mesocrete.mechanics.state import SolverState

    methods = {}
    for cell in (4.0, 2.0):
        spec = small_spec(aggregates=False, geometry={"cell_size_mm": cell},
                          solver={"method": "rate"})
        mesh = build_mesh(spec)
        network = build_network(mesh, spec)
        methods[cell] = method = RateMethod(network, spec, SolverState.zeros(network))
        per_period = method.base_speed * method.mode.period_steps
        assert per_period == pytest.approx(spec.solver.rate_speed * method.first_cracking,
                                           rel=1e-3)        # the speed's 4 digits
    coarse, fine = methods[4.0], methods[2.0]
    assert fine.mode.period_steps > 1.6 * coarse.mode.period_steps   # more steps per period
    assert fine.first_cracking == pytest.approx(coarse.first_cracking, rel=0.15)


def test_stiff_aggregates_do_not_slow_the_speed_to_their_interfaces_first_cracks():
    """The speed's first-cracking control is that of the same mesh with the aggregates'
    elastic constants set to the mortar's: the paper's specimens (aggregate E = mortar E)
    are their own speed network; with grains 10 × as stiff the interfaces crack at a
    tenth of it, which set the speed 10 × lower (123 150 steps to the peak, 13 821 now),
    while halving the speed still moves the peak by less than 0.2 % and the kinetic
    energy stays below 1 % of the stored one to the peak."""
    from mesocrete.geometry import build_mesh
    from mesocrete.mechanics.network import build_network
    from mesocrete.mechanics.rate import first_cracking_control, speed_network

    from ..stability.cases import base_spec

    paper = base_spec()
    mesh = build_mesh(paper)
    network = build_network(mesh, paper)
    assert speed_network(mesh, network, paper) is network
    stiff = base_spec(materials={"aggregate_elastic_modulus_mpa": 10 * 21876.0},
                      solver={"method": "rate"})
    stiff_network = build_network(mesh, stiff)
    reference = speed_network(mesh, stiff_network, stiff)
    own = first_cracking_control(stiff_network, assemble_stiffness(stiff_network))
    homogeneous = first_cracking_control(network, assemble_stiffness(network))
    assert first_cracking_control(reference, assemble_stiffness(reference)) == homogeneous
    assert homogeneous > 5 * own            # 10.6 × on this mesh

    runs = {factor: simulate(stiff.with_values({"solver.rate_speed":
                                                 factor * stiff.solver.rate_speed}))
            for factor in (1.0, 0.5)}
    assert runs[1.0].summary["first_cracking_control_mm"] == pytest.approx(homogeneous)
    peak = {factor: run.summary["peak_stress_mpa"] for factor, run in runs.items()}
    assert abs(peak[1.0] / peak[0.5] - 1) < 2e-3
    for run in runs.values():
        assert run.summary["quasi_static"]["max_kinetic_ratio_to_peak"] < KINETIC_LIMIT


def test_an_elastic_rate_run_reaches_the_exact_elastic_stiffness(mortar_network):
    from .conftest import exact_elastic

    spec, _, network = mortar_network
    result = simulate(spec.with_values({"solver.method": "rate", "loading.deliver": "modulus",
                                        "materials.mortar.tensile_strength_mpa": 50.0}))
    curve = result.curve
    _, reaction, _ = exact_elastic(network, 1e-3)
    exact_modulus = reaction / 1e-3 * spec.geometry.height_mm / spec.geometry.width_mm
    # the last modulus point, where the start from rest has long decayed
    secant = curve["stress_mpa"][-1] / curve["strain"][-1]
    assert secant == pytest.approx(exact_modulus, rel=5e-3)
    assert curve["kinetic_ratio"][-1] < KINETIC_LIMIT


def test_an_elastic_network_follows_its_static_solution_at_every_point(mortar_network):
    """While nothing cracks, the bodies follow the elastic field at the plates' speed
    (RateMethod._follow_speed): every curve point of an elastic run, from the first on,
    is the static solution (secant modulus exact, the plates' reactions balanced), the
    local damping takes nothing and the energy balance closes with the kinetic energy of
    the steady motion booked as the plates' work."""
    from .conftest import exact_elastic

    spec, _, network = mortar_network
    result = simulate(spec.with_values({"solver.method": "rate", "loading.deliver": "peak",
                                        "loading.max_strain": 0.002,
                                        "materials.mortar.tensile_strength_mpa": 50.0}))
    curve = result.curve
    assert curve["n_cracked"][-1] == 0 and len(curve["strain"]) > 50
    _, reaction, _ = exact_elastic(network, 1e-3)
    exact_modulus = reaction / 1e-3 * spec.geometry.height_mm / spec.geometry.width_mm
    secant = curve["stress_mpa"] / curve["strain"]
    assert np.abs(secant / exact_modulus - 1.0).max() < 1e-8
    assert curve["reaction_imbalance"].max() < 1e-8
    work = curve["external_work"][-1]
    assert curve["damping_energy"][-1] < 1e-8 * work
    held = curve["elastic_energy"][-1] + curve["kinetic_energy"][-1]
    assert held == pytest.approx(work, rel=1e-9)
    # the steady motion's own kinetic energy, K/U = (v / u ω)², under the start's cap
    assert curve["kinetic_ratio"].max() < KINETIC_LIMIT


def test_energy_balance_with_every_term_and_the_dampings_share():
    spec = small_spec(aggregates=True, loading={"deliver": "peak"},
                      plates={"restraint": "friction"}, solver={"method": "rate"})
    result = simulate(spec)
    curve, summary = result.curve, result.summary
    work = curve["external_work"][-1]
    held = (curve["elastic_energy"][-1] + curve["dissipated_energy"][-1]
            + curve["kinetic_energy"][-1] + curve["damping_energy"][-1])
    assert held == pytest.approx(work, rel=1e-3)
    assert summary["energy_balance_error"] < 1e-3
    # a rate run is not settled: its damping takes a share of the work, small because the
    # specimen is loaded slowly against its own loading period
    assert 0 < curve["damping_energy"][-1] < 0.05 * work
    assert summary["quasi_static"]["damping_share_of_work"] == pytest.approx(
        curve["damping_energy"][-1] / work)
    assert summary["method"] == "rate"


def test_rate_results_are_bitwise_identical_on_one_and_two_threads():
    spec = small_spec(aggregates=True, loading={"deliver": "peak", "n_frames": 4},
                      plates={"restraint": "friction"}, solver={"method": "rate"})
    one, two = _run_with_threads(spec, 1), _run_with_threads(spec, 2)
    assert (one["threads"], two["threads"]) == (1, 2)
    assert one["peak"] > 0
    assert one["digest"] == two["digest"]


def test_the_curve_records_the_quasi_static_measures_and_the_summary_counts_flags():
    spec = small_spec(aggregates=True, loading={"deliver": "peak"},
                      plates={"restraint": "friction"}, solver={"method": "rate"})
    result = simulate(spec)
    curve, quality = result.curve, result.summary["quasi_static"]
    for column in ("kinetic_ratio", "out_of_balance", "reaction_imbalance", "flagged"):
        assert len(curve[column]) == len(curve["strain"])
    expected = (curve["kinetic_ratio"] > quality["kinetic_limit"]) \
        | (curve["reaction_imbalance"] > quality["imbalance_limit"])
    assert np.array_equal(curve["flagged"].astype(bool), expected)
    assert quality["flagged_points"] == int(expected.sum())
    peak = int(np.argmax(curve["stress_mpa"]))
    assert quality["max_kinetic_ratio_to_peak"] == pytest.approx(
        curve["kinetic_ratio"][: peak + 1].max())
    # quasi-static up to the peak: kinetic energy below 1 % of the stored energy
    assert quality["max_kinetic_ratio_to_peak"] < KINETIC_LIMIT
    assert result.summary["loading_period_steps"] > 0


def test_explicit_runs_keep_their_columns():
    spec = small_spec(loading={"deliver": "modulus"}, solver={"method": "explicit"})
    assert "kinetic_ratio" not in simulate(spec).curve


HEADLINE = {"DT": "tensile_strength_mpa", "BR": "splitting_strength_mpa",
            "TPB": "flexural_strength_mpa", "BX": "biaxial_strength_ratio"}


#: Coarse versions of the lab presets (the biaxial one smaller and to a strain of 0.003:
#: its 1:1 curve plateaus, and the rate method's steps per period are few there).
LAB_CASES = {"DT": {"geometry.cell_size_mm": 5.0}, "BR": {"geometry.cell_size_mm": 5.0},
             "TPB": {"geometry.cell_size_mm": 6.0},
             "BX": {"geometry.cell_size_mm": 5.0, "geometry.width_mm": 50.0,
                    "geometry.height_mm": 50.0, "loading.max_strain": 0.003}}


@pytest.mark.parametrize("name", list(LAB_CASES))
def test_every_lab_test_runs_with_the_rate_method(name):
    """A coarse version of each lab preset to its peak: the rate method drives every
    plate arrangement (glued plates, strips, three-point bending, the biaxial servo) with
    its energy balance closed and its headline result."""
    spec = preset(name).with_values({**LAB_CASES[name], "loading.deliver": "peak",
                                     "loading.n_frames": 0, "solver.method": "rate"})
    summary = simulate(spec).summary
    assert summary["method"] == "rate"
    # the stability suite's bound (tests/stability/cases.py): a brittle peak's burst of
    # kinetic energy is booked at the half step (DT: 1.3e-3)
    assert summary["energy_balance_error"] < 1e-2
    assert summary[HEADLINE[name]] > 0
    assert summary["quasi_static"]["flagged_points"] >= 0


@pytest.mark.parametrize("name", ["DT", "BR"])
def test_rate_strength_near_the_explicit_one_in_tension_and_splitting(name):
    """The rate method's strength against the explicit preset's on the coarse DT and BR:
    measured +1.0 % and +2.0 % at 3 mm cells (docs/SOLVER.md: why 'auto' keeps these
    tests explicit); within 4 % here, and in far fewer steps."""
    spec = preset(name).with_values({"geometry.cell_size_mm": 5.0, "loading.deliver": "peak",
                                     "loading.n_frames": 0})
    explicit = simulate(spec.with_values({"solver.method": "explicit"})).summary
    rate = simulate(spec.with_values({"solver.method": "rate"})).summary
    assert rate["peak_stress_mpa"] == pytest.approx(explicit["peak_stress_mpa"], rel=0.04)
    assert rate["steps"] < explicit["steps"]


def test_cmod_control_runs_with_the_rate_method():
    spec = preset("TPB").with_values({"geometry.cell_size_mm": 6.0, "loading.control": "cmod",
                                      "loading.deliver": "peak", "loading.n_frames": 0,
                                      "solver.method": "rate"})
    result = simulate(spec)
    cmod = result.curve["cmod_mm"]
    # the mouth opens steadily: the servo follows the target
    assert cmod[-1] > cmod[0] > 0
    assert np.all(np.diff(cmod) > -0.05 * cmod[-1])
    assert result.summary["flexural_strength_mpa"] > 0


def test_a_biaxial_rate_run_with_plate_friction_reports_the_stress_its_servo_holds():
    """The rate method reports the mean of the load on the driven and the held side
    (balanced_reaction), the held side summed over every plate along the load. The
    biaxial servo plate carries friction along it at μ > 0; left out (before 0.13.0),
    half of it showed up in σ1: σ2/σ1 about 0.95 all along, at a set ratio of 1. At
    balance the servo holds σ2 = stress_ratio × σ1."""
    spec = preset("BX").with_values({
        "geometry.cell_size_mm": 5.0, "geometry.width_mm": 50.0, "geometry.height_mm": 50.0,
        "loading.max_strain": 0.004, "loading.n_frames": 0, "plates.friction_coefficient": 0.1,
        "solver.method": "rate"})
    curve = simulate(spec).curve
    loaded = curve["stress_mpa"] > 0.5 * curve["stress_mpa"].max()
    error = np.abs(curve["lateral_stress_mpa"][loaded] / curve["stress_mpa"][loaded] - 1)
    print(f"|σ2/σ1 − 1| over {loaded.sum()} points: median {np.median(error):.1e}, "
          f"largest {error.max():.1e}")
    assert np.median(error) < 1e-3
