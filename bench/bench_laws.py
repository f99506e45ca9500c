"""Speed of the spring laws: the coupled law and the default (fracture) law against the
paper's, in the same run.

C3 (25 × 50 mm) and C2 (50 × 100 mm) loaded to the peak with each materials.model, by
the method 'auto' picks (compression: the rate method) and by the explicit method; the
figure is the solver's spring updates per second (summary spring_updates_per_s: passes
over all springs × springs / solve time), the median of repeated runs in one process
after a warm-up run of each law (compilation kept out), the laws taken in turn in every
round (paper, coupled, fracture, paper, ...) so that the machine's load changes hit them
alike (runs of half a second on a shared machine vary by up to 2×). Ratio: coupled / paper on the
same specimen and method, of the updates per second and (in the note) of the solve
time. The runs differ in more than the law (the coupled one needs other steps to its
own peak), so steps per run are listed too. The rate method calls the relaxation every
few steps, so its figure also counts the solver's own work per call (the same for both
laws); the explicit method's is nearer the spring kernel's. Last, C3's full curve by
'auto' with each law: the time a user waits (issue 33 asks the default law for at most
1.5× the paper law's).

    .venv/bin/python -m bench.bench_laws [--quick]
"""

from __future__ import annotations

import argparse
import statistics

from bench.table import Row, text

MODELS = ("paper", "coupled", "fracture")


#: solver.method of the timed runs: what 'auto' picks, and the explicit method
METHODS = ("auto", "explicit")


def _runs(name: str, method: str, repeats: int,
          deliver: str = "peak") -> dict[str, tuple[float, float, int]]:
    """model -> (median spring updates per second, median solve time, steps), the models
    run in turn in each of the repeats."""
    from mesocrete.presets import preset
    from mesocrete.simulation import simulate

    specs = {model: preset(name).with_values({"materials.model": model,
                                              "loading.deliver": deliver,
                                              "solver.method": method})
             for model in MODELS}
    rates = {model: [] for model in MODELS}
    walls = {model: [] for model in MODELS}
    steps = {}
    for _ in range(repeats):
        for model, spec in specs.items():
            summary = simulate(spec).summary
            rates[model].append(summary["spring_updates_per_s"])
            walls[model].append(summary["solve_time_s"])
            steps[model] = summary["steps"]
    return {model: (statistics.median(rates[model]), statistics.median(walls[model]),
                    steps[model]) for model in MODELS}


def rows(quick: bool, repeats: int = 5) -> list[Row]:
    from mesocrete.simulation import simulate, warm_up

    warm_up()
    for model in MODELS:   # compile (or load) both laws' kernels before timing
        simulate(_tiny(model))
    out = []
    for name in (("C3",) if quick else ("C3", "C2")):
        for method in METHODS:
            runs = _runs(name, method, repeats)
            baseline = runs["paper"][:2]
            for model in MODELS:
                rate, wall, steps = runs[model]
                out.append(Row(
                    "laws", f"{name} to the peak, {method} method, {model} law", rate / 1e6,
                    "M/s", rate / baseline[0],
                    f"spring updates per second, median of {repeats}; solve {wall:.2f} s "
                    f"({wall / baseline[1]:.2f}× the paper law's), {steps} steps; ratio vs "
                    "the paper law"))
    runs = _runs("C3", "auto", repeats, deliver="full")
    baseline = runs["paper"][1]
    for model in MODELS:
        rate, wall, steps = runs[model]
        out.append(Row("laws", f"C3 full curve, auto method, {model} law", wall, "s",
                       wall / baseline,
                       f"solve time, median of {repeats}; {steps} steps, {rate / 1e6:.1f} M "
                       "spring updates/s; ratio vs the paper law"))
    return out


def _tiny(model: str):
    from mesocrete.spec import SpecimenSpec

    return SpecimenSpec.model_validate({
        "geometry": {"width_mm": 8.0, "height_mm": 8.0, "cell_size_mm": 2.0},
        "aggregates": {"enabled": False}, "materials": {"model": model},
        "loading": {"deliver": "modulus", "n_frames": 1},
        "solver": {"method": "explicit"}})   # the method timed below ('auto': implicit)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    print(text(rows(parser.parse_args().quick)))
