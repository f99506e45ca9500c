"""numba's cache of the solver kernels follows edits of the spring laws (mechanics/jitcache.py).

numba keys a cached function on its own file only; the kernels inline laws.py, so without
jitcache an edit of laws.py alone would leave runs on the old laws. The test edits the
compressive yield force in a copy of the package and checks that a kernel that was
cached before the edit computes the new force after it.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import mesocrete

# One mortar spring pair, compressed 5× past its yield deformation δ_cmax = 0.002 mm:
# its normal force is the yield force, −kn·δ_cmax = −2 N for kn = 1000 N/mm.
PROBE = """
import json, sys
import numpy as np
import mesocrete
from mesocrete.mechanics import kernels
from mesocrete.mechanics.kernel_state import Energy, History, Response, Springs, Topology
from mesocrete.mechanics.laws import LAW_SOFTENING
assert mesocrete.__file__.startswith(sys.argv[1]), mesocrete.__file__
one = lambda v: np.array([v])
displacement = np.zeros((2, 3)); displacement[1, 0] = -0.01
zeros2 = np.zeros(2)
force_n = np.zeros(2)
kernels.spring_forces(
    displacement,
    Topology(one(0), one(1), np.array([[1.0, 0.0]]), np.zeros((2, 2)), np.zeros((2, 2)),
             np.array([0, 1, 2]), np.array([0, 0]), np.array([False, True])),
    Springs(law=np.array([LAW_SOFTENING], dtype=np.int8), kn=one(1000.0), ks=one(800.0),
            tensile_force=one(1.0), yield_deformation=one(0.002), crack_width_max=one(0.003),
            tan_friction=one(0.36), cohesion=one(2.0), tan_residual=one(0.18), slip_max=0.02,
            shear_strength=one(0.0), compressive_softening=one(0.0)),
    History(zeros2.copy(), zeros2.copy(), zeros2.copy(), zeros2.copy(),
            np.zeros(2, dtype=np.int8)),
    Response(force_n, zeros2.copy(), zeros2.copy(), zeros2.copy(), np.zeros((1, 4))),
    Energy(zeros2.copy(), np.zeros((2, 5)), zeros2.copy(), zeros2.copy(), np.zeros(1)), 0)
print(json.dumps(force_n.tolist()))
"""


def _probe(package_root: Path, cache: Path) -> list[float]:
    env = {**os.environ, "PYTHONPATH": str(package_root), "NUMBA_CACHE_DIR": str(cache)}
    done = subprocess.run([sys.executable, "-c", PROBE, str(package_root)], env=env,
                          cwd=package_root, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.slow       # compiles the kernels twice, in empty caches
def test_an_edit_of_the_laws_recompiles_the_kernels(tmp_path):
    root = tmp_path / "src"
    shutil.copytree(Path(mesocrete.__file__).parent, root / "mesocrete",
                    ignore=shutil.ignore_patterns("__pycache__"))
    cache = tmp_path / "numba-cache"

    assert _probe(root, cache) == [-2.0, -2.0]
    assert _probe(root, cache) == [-2.0, -2.0]  # from the cache this time
    laws = root / "mesocrete" / "mechanics" / "laws.py"
    text = laws.read_text()
    assert text.count("force = -kn * yield_deformation") == 1
    laws.write_text(text.replace("force = -kn * yield_deformation",
                                 "force = -0.5 * kn * yield_deformation"))

    assert _probe(root, cache) == [-1.0, -1.0]
    assert len(list(cache.glob("kernels-*"))) == 2  # one cache per version of the sources


WARMED = """
import json
from mesocrete.mechanics import implicit_kernels, kernels
from mesocrete.simulation import warm_up
warm_up()
print(json.dumps({name: len(kernel.signatures) for name, kernel in (
    ("relax", kernels.relax), ("trial_forces", implicit_kernels.trial_forces),
    ("stiffness_values", implicit_kernels.stiffness_values),
    ("path_work", implicit_kernels.path_work))}))
"""


def test_warm_up_runs_every_specialisation_of_the_explicit_kernels():
    """warm_up's runs name each (kinematics, coupled law) of kernels.RELAX, so that a new
    specialisation is not left to compile in a worker's first job."""
    from mesocrete.mechanics.kernels import RELAX
    from mesocrete.simulation import _WARM_UP_RUNS

    covered = {(run.get("solver.kinematics") == "large",
                run.get("materials.model") in ("coupled", "fracture"))
               for run in _WARM_UP_RUNS if run["solver.method"] != "implicit"}
    assert covered == set(RELAX)


def test_warm_up_readies_the_kernels_of_both_methods():
    """A worker warms up once (worker/__main__.py): its first implicit job must not compile."""
    done = subprocess.run([sys.executable, "-c", WARMED], capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr
    compiled = json.loads(done.stdout.strip().splitlines()[-1])
    assert all(count >= 1 for count in compiled.values()), compiled


# The laws imported first through a module that needs only their constants, a kernel by
# `from ... import`: each is defined under the digest folder all the same.
IMPORT_ORDER = """
import json
from mesocrete.mechanics.laws import MECHANISMS  # noqa: F401 - laws.py first, for a constant
from mesocrete.mechanics.kernels import stored_energies
from mesocrete.mechanics import implicit_kernels, jitcache, laws
print(json.dumps([jitcache.source_digest(), [kernel._cache._cache_path for kernel in (
    laws.spring_law, stored_energies, implicit_kernels.path_work)]]))
"""


def test_the_kernels_are_cached_under_the_digest_whatever_imports_them_first(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    done = subprocess.run([sys.executable, "-c", IMPORT_ORDER], env=env, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    digest, folders = json.loads(done.stdout.strip().splitlines()[-1])
    assert {Path(folder).parent for folder in folders} == {tmp_path / f"kernels-{digest}"}
