"""Model experiments behind docs/CALIBRATION.md: why the strain at peak misses the paper.

Each variant is a change of the model's *code* (not of a spec field), so it is applied
to a copy of the `mesocrete` package in a temporary folder and run there in a fresh
interpreter, with its own numba cache; the working tree is never touched.

    .venv/bin/python scripts/probe_peak_strain.py [--preset C2] [--seed 0] [VARIANT ...]
        [--materials JSON] [--full [--max-strain E]] [--census]

Variants (all by default):
  paper           the model as it is (paper eq. 1 and Fig. 10 as issue #4 reads them)
  poisson         shear springs at 0.48 × eq. 1: the lattice's macroscopic Poisson's
                  ratio rises from 0.05 to the input's 0.18–0.2
  parabola        compressive springs on a parabola that peaks at δ_cmax (Fig. 10 read
                  as a hardening curve) instead of linear to δ_cmax, plastic beyond
  poisson+parabola  both
  plateau-S       shear cohesion held over S mm of plastic slip (S = 0.01, 0.02, 0.05,
                  0.1), then lost over shear_slip_max_mm: an elastic-plastic shear
                  spring that softens only after a slip plateau
Prints one JSON line per variant: strength, strain at peak, initial modulus, Poisson's
ratio, secant modulus at the peak over the initial one (1 = linear up to the peak); with
--census also the damage on the way to the peak. `--materials '{"cohesion_factor": 1.5}'`
changes spec fields of `materials` as well (for every variant).
Runs to the peak (`deliver: "peak"`, the same path as a full run; C2 about 10 s per
variant on the 2-core machine, C1 about a minute), or with --full through the softening
branch, adding where the run stopped and the crack patterns of the fracture test
(mesocrete.cracks: first cracked frame above 60 % of the peak, and the last frame).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import mesocrete

# (file under mesocrete/, text to replace, replacement): each must match exactly once.
PATCHES: dict[str, list[tuple[str, str, str]]] = {
    "paper": [],
    "poisson": [(
        "mechanics/network.py",
        "    ks = length * thickness / (h1 * (1 + nu1) / e1 + h2 * (1 + nu2) / e2)\n",
        "    ks = 0.48 * length * thickness / (h1 * (1 + nu1) / e1 + h2 * (1 + nu2) / e2)\n",
    )],
    "parabola": [(
        "mechanics/laws.py",
        "        force = kn * elastic\n"
        "        if elastic < -yield_deformation:\n"
        "            plastic_n = delta_n + yield_deformation\n"
        "            force = -kn * yield_deformation\n",
        "        force = kn * elastic\n"
        "        d = -delta_n\n"
        "        cap = 0.5 * kn * yield_deformation\n"
        "        if d < yield_deformation:\n"
        "            cap = max(kn * d * (1.0 - d / (2.0 * yield_deformation)), 0.0)\n"
        "        if -force > cap:\n"
        "            force = -cap\n"
        "            plastic_n = delta_n + cap / kn\n",
    )],
}
PATCHES["poisson+parabola"] = PATCHES["poisson"] + PATCHES["parabola"]
for _plateau in ("0.01", "0.02", "0.05", "0.1"):
    PATCHES[f"plateau-{_plateau}"] = [
        ("mechanics/laws.py",
         "        slip_left = 1.0 - abs(plastic_s) / slip_max\n",
         f"        slip_left = 1.0 - max(abs(plastic_s) - {_plateau}, 0.0) / slip_max\n"),
        ("mechanics/laws.py",
         "        if not (failed & FAILED_SHEAR) and abs(plastic_s) >= slip_max:\n",
         f"        if not (failed & FAILED_SHEAR) and abs(plastic_s) >= slip_max + {_plateau}:\n"),
    ]

_RUN = r"""
import json, sys
import numpy as np
from mesocrete import preset
from mesocrete.cracks import crack_pattern, first_cracked_frame_before_peak
from mesocrete.simulation import simulate
from mesocrete.spec import SpecimenSpec
specimen, seed, mode, materials, full, max_strain = sys.argv[1:7]
data = preset(specimen).model_dump(mode="json")
data["geometry"]["seed"] = int(seed)
data["materials"].update(json.loads(materials))
if max_strain != "-":
    data["loading"]["max_strain"] = float(max_strain)
if full != "full":
    data["loading"]["deliver"] = "peak"
    data["loading"]["n_frames"] = 12
result = simulate(SpecimenSpec.model_validate(data))
s, curve = result.summary, result.curve
ending = None
if full == "full":
    early = first_cracked_frame_before_peak(result.frames, s["strain_at_peak"],
                                            s["peak_stress_mpa"])
    ending = {
        "final_strain": round(s["final_strain"], 5),
        "final_over_peak": round(s["final_stress_mpa"] / s["peak_stress_mpa"], 3),
        "cracks_before_peak": early and crack_pattern(result.mesh, early.crack_width).as_dict(),
        "cracks_at_end": s["crack_pattern"]["last_frame"],
        "wall_time_s": round(s["wall_time_s"], 1)}
census = []
for frame in result.frames:
    i = int(np.argmin(np.abs(curve["strain"] - frame.strain)))
    census.append({
        "strain": round(frame.strain, 5), "stress_mpa": round(frame.stress_mpa, 2),
        "cracked_facets": round(float(np.mean(frame.crack_width > 1e-6)), 4),
        "dissipated_over_work": round(float(
            curve["dissipated_energy"][i] / max(curve["external_work"][i], 1e-30)), 3)})
print(json.dumps({
    "strength_mpa": round(s["peak_stress_mpa"], 2),
    "strain_at_peak": round(s["strain_at_peak"], 5),
    "initial_modulus_mpa": round(s["initial_modulus_mpa"]),
    "poisson_ratio": round(s["poisson_ratio"], 3),
    "secant_over_initial": round(
        s["peak_stress_mpa"] / s["strain_at_peak"] / s["initial_modulus_mpa"], 3),
    "census": census if mode == "census" else None,
    "full_run": ending,
}))
"""


def patched_copy(variant: str, folder: Path) -> Path:
    root = folder / "src"
    shutil.copytree(Path(mesocrete.__file__).parent, root / "mesocrete",
                    ignore=shutil.ignore_patterns("__pycache__"))
    for name, old, new in PATCHES[variant]:
        path = root / "mesocrete" / name
        text = path.read_text()
        if text.count(old) != 1:
            raise SystemExit(f"{variant}: the code to patch in {name} has changed")
        path.write_text(text.replace(old, new))
    return root


def probe(variant: str, specimen: str, seed: int, census: bool = False,
          materials: dict | None = None, full: bool = False,
          max_strain: float | None = None) -> dict:
    with tempfile.TemporaryDirectory(prefix="mesocrete-probe-") as folder:
        root = patched_copy(variant, Path(folder))
        environment = {**os.environ, "PYTHONPATH": str(root),
                       "NUMBA_CACHE_DIR": str(Path(folder) / "numba-cache")}
        done = subprocess.run([sys.executable, "-c", _RUN, specimen, str(seed),
                               "census" if census else "-", json.dumps(materials or {}),
                               "full" if full else "peak",
                               "-" if max_strain is None else repr(max_strain)],
                              env=environment, cwd=root, capture_output=True, text=True)
        if done.returncode != 0:
            raise SystemExit(f"{variant} failed:\n{done.stderr}")
        measured = json.loads(done.stdout.strip().splitlines()[-1])
        for key in ("census", "full_run"):
            if measured[key] is None:
                del measured[key]
        return {"variant": variant, "specimen": specimen, "seed": seed,
                **({"materials": materials} if materials else {}), **measured}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("variants", nargs="*", metavar="VARIANT",
                        help="any of: " + ", ".join(PATCHES) + " (default: all)")
    parser.add_argument("--preset", default="C2")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--census", action="store_true",
                        help="also the damage at 12 strains up to the peak: the share of "
                             "facets open by more than 1 µm, dissipated energy / plate work")
    parser.add_argument("--materials", type=json.loads, default={}, metavar="JSON",
                        help="spec fields of `materials` to change, e.g. "
                             "'{\"cohesion_factor\": 1.5}'")
    parser.add_argument("--full", action="store_true",
                        help="run through the softening branch (the preset's loading) and "
                             "report where it stopped and the crack patterns")
    parser.add_argument("--max-strain", type=float, metavar="E",
                        help="with --full: loading.max_strain (default: the preset's)")
    args = parser.parse_args(argv)
    unknown = sorted(set(args.variants) - set(PATCHES))
    if unknown:
        parser.error(f"unknown variant(s) {', '.join(unknown)}; choose from {', '.join(PATCHES)}")
    for variant in args.variants or list(PATCHES):
        print(json.dumps(probe(variant, args.preset, args.seed, args.census, args.materials,
                               args.full, args.max_strain)), flush=True)


if __name__ == "__main__":
    main()
