"""How each material model departs from linear before C2's peak (issue 16): C2 (seed 0)
loaded to its peak with each materials.model, read at fractions of its own peak stress —
strain, secant modulus, dissipated energy and the springs flagged failed (`n_cracked`: for
the paper law past the tensile peak or out of cohesion, sliding alone does not count; for
the coupled law past its surface in any direction).

    .venv/bin/python scripts/prepeak_study.py [--preset C2] [--models paper,coupled]

Prints a markdown table (docs/SPRING_LAWS.md quotes it).
"""

from __future__ import annotations

import argparse

import numpy as np

from mesocrete.presets import preset
from mesocrete.simulation import simulate

FRACTIONS = (0.5, 0.7, 0.9, 1.0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="C2")
    parser.add_argument("--models", default="paper,coupled")
    arguments = parser.parse_args()
    print("| model | initial modulus (MPa) | σ/f_c | strain | secant (MPa) | dissipated "
          "(N·mm) | springs flagged failed |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for model in arguments.models.split(","):
        spec = preset(arguments.preset).with_values({"materials.model": model,
                                                     "loading.n_frames": 0,
                                                     "loading.deliver": "peak"})
        result = simulate(spec)
        curve = result.curve
        stress = curve["stress_mpa"]
        peak = float(stress.max())
        for fraction in FRACTIONS:
            k = int(np.argmax(stress >= fraction * peak))   # first increment at that stress
            print(f"| {model} | {result.summary['initial_modulus_mpa']:.0f} | {fraction:g} | "
                  f"{curve['strain'][k]:.5f} | {stress[k] / curve['strain'][k]:.0f} | "
                  f"{curve['dissipated_energy'][k]:.3g} | {int(curve['n_cracked'][k])} |",
                  flush=True)


if __name__ == "__main__":
    main()
