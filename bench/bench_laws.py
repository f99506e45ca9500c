"""Speed of the spring laws: the coupled law against the paper's, in the same run.

C3 (25 × 50 mm) and C2 (50 × 100 mm) loaded to the peak with each materials.model; the
figure is the solver's spring updates per second (summary spring_updates_per_s: passes
over all springs × springs / solve time), the median of repeated runs in one process
after a warm-up run of each law (compilation kept out). Ratio: coupled / paper on the
same specimen. The runs differ in more than the law (the coupled one needs other
increments to its own peak), so steps per run are listed too.

    .venv/bin/python -m bench.bench_laws [--quick]
"""

from __future__ import annotations

import argparse
import statistics

from bench.table import Row, text

MODELS = ("paper", "coupled")


def _runs(name: str, model: str, repeats: int) -> tuple[float, float, int]:
    from mesocrete.presets import preset
    from mesocrete.simulation import simulate

    spec = preset(name).with_values({"materials.model": model, "loading.deliver": "peak"})
    rates, walls, steps = [], [], 0
    for _ in range(repeats):
        summary = simulate(spec).summary
        rates.append(summary["spring_updates_per_s"])
        walls.append(summary["solve_time_s"])
        steps = summary["steps"]
    return statistics.median(rates), statistics.median(walls), steps


def rows(quick: bool, repeats: int = 3) -> list[Row]:
    from mesocrete.simulation import simulate, warm_up

    warm_up()
    for model in MODELS:   # compile (or load) both laws' kernels before timing
        simulate(_tiny(model))
    out = []
    for name in (("C3",) if quick else ("C3", "C2")):
        baseline = None
        for model in MODELS:
            rate, wall, steps = _runs(name, model, repeats)
            baseline = baseline or rate
            out.append(Row("laws", f"{name} to the peak, {model} law", rate / 1e6, "M/s",
                           rate / baseline,
                           f"spring updates per second, median of {repeats}; solve "
                           f"{wall:.1f} s, {steps} steps; ratio vs the paper law"))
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
