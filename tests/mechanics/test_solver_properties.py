"""Solver properties beyond the exact elastic solution (issue 3): determinism across
thread counts, macroscopic elastic constants of the lattice, stability of the defaults."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from mesocrete import preset
from mesocrete.analysis import affine_poisson_estimate
from mesocrete.simulation import simulate
from mesocrete.spec import SpecimenSpec

from .conftest import small_spec

_DIGEST_SCRIPT = """
import hashlib, json, sys
import numpy as np
from mesocrete.spec import SpecimenSpec
from mesocrete.simulation import simulate
import numba
spec = SpecimenSpec.model_validate(json.loads(sys.argv[1]))
result = simulate(spec)
digest = hashlib.sha256()
for name in sorted(result.curve):
    digest.update(np.ascontiguousarray(result.curve[name]).tobytes())
for frame in result.frames:
    digest.update(frame.crack_width.tobytes()); digest.update(frame.displacement.tobytes())
print(json.dumps({"digest": digest.hexdigest(), "threads": numba.get_num_threads(),
                  "peak": result.summary["peak_stress_mpa"]}))
"""


def _run_with_threads(spec: SpecimenSpec, threads: int, parallel_min_edges: int = 0) -> dict:
    # parallel_min_edges=0: the parallel loops really run on `threads` threads (by default
    # a network this small is solved on one thread, see explicit.PARALLEL_MIN_EDGES).
    env = {**os.environ, "NUMBA_NUM_THREADS": str(threads),
           "MESOCRETE_PARALLEL_MIN_EDGES": str(parallel_min_edges)}
    out = subprocess.run([sys.executable, "-c", _DIGEST_SCRIPT, spec.model_dump_json()],
                         env=env, capture_output=True, text=True, timeout=600, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_results_are_bitwise_identical_on_one_and_two_threads():
    # Past the peak, so cracking and plasticity histories are part of the comparison.
    spec = small_spec(aggregates=True, loading={"deliver": "peak", "n_frames": 4},
                      plates={"restraint": "friction"})
    one, two = _run_with_threads(spec, 1), _run_with_threads(spec, 2)
    by_size = _run_with_threads(spec, 2, parallel_min_edges=10**9)   # the one-thread path
    assert (one["threads"], two["threads"]) == (1, 2)
    assert one["peak"] > 0
    assert one["digest"] == two["digest"] == by_size["digest"]


def test_macroscopic_elastic_constants_of_a_mortar_lattice():
    """The lattice's E and ν beside the input and DESIGN §4's affine estimate: with
    ks/kn = 1 − ν the lattice's ν is far below the input ν (reported, not hidden)."""
    spec = SpecimenSpec.model_validate({
        "geometry": {"width_mm": 40.0, "height_mm": 80.0, "cell_size_mm": 2.0, "seed": 1},
        "aggregates": {"enabled": False},
        "plates": {"restraint": "friction", "friction_coefficient": 0.0},
        "loading": {"deliver": "modulus"},
    })
    summary = simulate(spec).summary
    nu_input = spec.materials.mortar.poisson_ratio
    alpha = 1.0 - nu_input  # ks/kn of eq. 1: (1 − ν²)/(1 + ν)
    estimate = affine_poisson_estimate(alpha)
    modulus = summary["initial_modulus_mpa"]
    print(f"lattice E = {modulus:.0f} MPa (input {spec.materials.mortar.elastic_modulus_mpa:g}); "
          f"ν = {summary['poisson_ratio']:.4f} (input {nu_input}, affine estimate {estimate:.4f})")
    assert 0.7 < modulus / spec.materials.mortar.elastic_modulus_mpa < 1.3
    assert summary["poisson_ratio"] < 0.5 * nu_input
    assert summary["poisson_ratio"] == pytest.approx(estimate, rel=0.35)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["C1", "C2", "C3", "C4", "C5"])
def test_default_time_step_is_stable_on_the_paper_specimens(name):
    # the explicit method stated: its time step is what is checked ('auto' would be implicit)
    result = simulate(preset(name).with_values({"loading.deliver": "modulus",
                                                "solver.method": "explicit"}))
    curve = result.curve
    assert np.all(np.isfinite(curve["stress_mpa"]))
    assert result.summary["energy_balance_error"] < 0.01
    assert result.summary["time_step"] <= result.summary["stable_time_step"]
    assert curve["kinetic_energy"][-1] < 1e-3 * curve["external_work"][-1]
