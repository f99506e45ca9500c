"""The `mesocrete` command: the science core without a server (DESIGN §6).

    mesocrete presets
    mesocrete mesh (SPEC.json | --preset NAME) [--seed N] [--cell-size MM] --out mesh.json
    mesocrete run  (SPEC.json | --preset NAME) [--seed N] [--cell-size MM] [--deliver D] --out DIR
    mesocrete study convergence (SPEC.json | --preset NAME) [--out DIR] [--quick]
                                [--processes N]
    mesocrete study seeds (SPEC.json | --preset NAME) [--seeds N] [--first-seed K]
                          [--deliver D] [--out DIR] [--processes N]
    mesocrete study size-effect (SPEC.json | --preset TPB) [--depths 50,100,200]
                                [--seeds N] [--out DIR] [--quick] [--processes N]
    mesocrete study size-effect --runs DIR/size-effect.json [--out DIR]

Exit codes: 0 success, 1 the computation failed, 2 bad input (unreadable or invalid
spec, unknown preset: a field-level message, never a traceback).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from pydantic import ValidationError

from .labtests import SUITE, lab_test
from .presets import preset, preset_description, preset_names
from .spec import SpecimenSpec
from .validation_messages import message as validation_message

EXIT_FAILED = 1
EXIT_BAD_INPUT = 2


class InputError(Exception):
    """Bad user input; the message is printed as is and the exit code is 2."""


def describe_validation_error(error: ValidationError) -> str:
    """One line per invalid field: `geometry.width_mm: Input should be greater than 0`."""
    lines = []
    for item in error.errors():
        location = ".".join(str(part) for part in item["loc"]) or "(spec)"
        message = validation_message(item)
        if item["type"] not in ("missing", "extra_forbidden") and "input" in item \
                and not isinstance(item["input"], (dict, list)):
            message += f" (got {item['input']!r})"
        lines.append(f"  {location}: {message}")
    return "\n".join(lines)


def spec_from_arguments(arguments: argparse.Namespace) -> SpecimenSpec:
    """The SpecimenSpec named by `spec` (a JSON file) or `--preset`, with the --seed and
    --cell-size overrides applied before validation. Raises InputError."""
    if (arguments.spec is None) == (arguments.preset is None):
        raise InputError("give either a SPEC.json file or --preset NAME")
    if arguments.preset is not None:
        try:
            data = preset(arguments.preset).model_dump(mode="json")
        except KeyError as error:
            raise InputError(str(error.args[0])) from None
        source = f"preset {arguments.preset.upper()}"
    else:
        path = Path(arguments.spec)
        try:
            data = json.loads(path.read_text())
        except OSError as error:
            raise InputError(f"cannot read {path}: {error.strerror}") from None
        except (json.JSONDecodeError, UnicodeDecodeError) as error:
            raise InputError(f"{path} is not valid JSON: {error}") from None
        if not isinstance(data, dict):
            raise InputError(f"{path}: a specimen spec is a JSON object, not {type(data).__name__}")
        source = str(path)

    geometry = data.setdefault("geometry", {})
    if not isinstance(geometry, dict):
        geometry = data["geometry"] = {}
    if getattr(arguments, "seed", None) is not None:
        geometry["seed"] = arguments.seed
    if getattr(arguments, "cell_size", None) is not None:
        geometry["cell_size_mm"] = arguments.cell_size
        geometry["n_cells"] = None
    try:
        return SpecimenSpec.model_validate(data)
    except ValidationError as error:
        raise InputError(f"invalid specimen spec ({source}):\n"
                         f"{describe_validation_error(error)}") from None


def add_spec_arguments(parser: argparse.ArgumentParser) -> None:
    """SPEC.json | --preset NAME, --seed, --cell-size (shared by `mesh` and `run`)."""
    parser.add_argument("spec", nargs="?", metavar="SPEC.json", help="specimen spec (JSON)")
    parser.add_argument("--preset", metavar="NAME",
                        help=f"preset instead of a file: {', '.join(preset_names())}")
    parser.add_argument("--seed", type=int, metavar="N", help="override geometry.seed")
    parser.add_argument("--cell-size", type=float, metavar="MM",
                        help="override geometry.cell_size_mm (mean cell size, mm)")


# --- presets ------------------------------------------------------------------------------

def _presets(arguments: argparse.Namespace) -> int:
    rows = [("name", "test", "width mm", "height mm", "cells", "what it is")]
    for name in preset_names():
        spec = preset(name)
        g = spec.geometry
        rows.append((name, spec.loading.test, f"{g.width_mm:g}", f"{g.height_mm:g}",
                     str(g.estimated_cells), preset_description(name)))
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]) - 1)]
    for row in rows:
        print("  ".join(cell.ljust(w) for cell, w in zip(row, widths)) + "  " + row[-1])
    print("\nAll: f_t 3.48 MPa, E 21876 MPa, ν 0.18, aggregates 6–20 mm (JSCE), "
          "area fraction 0.38. The splitting disc's diameter is its width; the bending "
          "beam's width is its length.")
    return 0


def _add_presets_command(subcommands) -> None:
    parser = subcommands.add_parser("presets", help="list the presets: paper specimens C1–C5 and the lab tests")
    parser.set_defaults(handler=_presets)


# --- mesh ---------------------------------------------------------------------------------

def print_mesh_report(spec: SpecimenSpec, stats: dict, file=None) -> None:
    """Achieved geometry beside the target: counts, area fraction, classes, warnings."""
    file = sys.stdout if file is None else file
    g = spec.geometry
    label = spec.name or "specimen"
    print(f"{label}: {g.width_mm:g} × {g.height_mm:g} mm, seed {g.seed}: "
          f"{stats['n_cells']} cells (mean size {stats['mean_cell_size_mm']:.3f} mm, "
          f"target {stats['target_cell_size_mm']:g}), {stats['n_facets']} facets, "
          f"{stats['n_aggregates']} aggregates", file=file)
    print(f"aggregate area fraction: {stats['achieved_area_fraction']:.3f} "
          f"(target {stats['target_area_fraction']:g})", file=file)
    if stats["classes"]:
        print("  diameter mm  percent  planned  placed", file=file)
        for c in stats["classes"]:
            print(f"  {c['diameter_mm']:>11g}  {c['percent']:>7g}  {c['planned']:>7d}  "
                  f"{c['placed']:>6d}", file=file)
    print(f"smallest cell: {stats['min_cell_area_ratio']:.3f} × the mean cell area", file=file)
    for warning in stats["warnings"]:
        print(f"warning: {warning}", file=file)


def _mesh(arguments: argparse.Namespace) -> int:
    # Imported here so that `mesocrete presets` and `--help` do not load numba.
    from .geometry import build_mesh
    from .io import write_mesh_json

    spec = spec_from_arguments(arguments)
    mesh = build_mesh(spec)
    print_mesh_report(spec, mesh.stats)
    path = write_mesh_json(mesh, arguments.out, compact=arguments.compact)
    print(f"wrote {path}")
    return 0


def _add_mesh_command(subcommands) -> None:
    parser = subcommands.add_parser(
        "mesh", help="build the Voronoi mesh with aggregates and write it as JSON")
    add_spec_arguments(parser)
    parser.add_argument("--out", required=True, metavar="mesh.json", help="output file")
    parser.add_argument("--compact", action="store_true",
                        help="flat-array layout (smaller; for large meshes)")
    parser.set_defaults(handler=_mesh)


# --- run ----------------------------------------------------------------------------------

def _run(arguments: argparse.Namespace) -> int:
    from tqdm import tqdm

    from .io.run_directory import write_run_directory
    from .simulation import simulate

    spec = spec_from_arguments(arguments)
    if arguments.deliver:
        spec = spec.with_deliver(arguments.deliver)
    bar = tqdm(total=1000, unit="‰", disable=arguments.quiet, dynamic_ncols=True,
               bar_format="{l_bar}{bar}| {elapsed}<{remaining} {postfix}")

    def on_progress(progress: dict) -> None:
        target = int(1000 * min(max(progress["fraction"], 0.0), 1.0))
        if target > bar.n:
            bar.update(target - bar.n)
        bar.set_postfix_str(f"{progress['stage']} ε={progress['strain']:.5f} "
                            f"σ={progress['stress_mpa']:.2f} MPa", refresh=False)

    try:
        result = simulate(spec, on_progress=on_progress)
    finally:
        bar.close()
    paths = write_run_directory(result, arguments.out)
    s = result.summary
    line = (f"{s['test']}: peak stress {s['peak_stress_mpa']:.2f} MPa at strain "
            f"{s['strain_at_peak']:.5f}; initial modulus {s['initial_modulus_mpa']:.0f} MPa")
    if s.get("poisson_ratio") is not None:
        line += f", Poisson's ratio {s['poisson_ratio']:.3f}"
    print(line)
    for field, label in lab_test(s["test"]).printed:
        if s.get(field) is not None:
            print(f"  {label}: {s[field]:.4g}")
    print(f"{s['n_cells']} cells, {s['steps']} steps in {s['wall_time_s']:.1f} s "
          f"({s['spring_updates_per_s'] / 1e6:.1f} M spring updates/s); energy balance "
          f"error {s['energy_balance_error']:.2e}")
    for name, label in (("peak", "at the peak"), ("last_frame", "in the last frame")):
        pattern = s["crack_pattern"][name]
        if pattern is not None:
            print(f"cracks {label} (strain {pattern['strain']:.5f}): {pattern['clusters']} "
                  f"separate, the longest spans {pattern['largest_extent']:.0%} of the "
                  f"specimen, in {pattern['height_coverage']:.0%} of its height")
        inside = (s.get("aggregate_cracks") or {}).get(name)
        if inside is not None:
            print(f"  through aggregates: {inside['cracked_aggregate_facets']} of "
                  f"{inside['cracked_facets']} cracked facets ({inside['aggregate_share']:.0%})")
    for warning in s["warnings"]:
        print(f"warning: {warning}")
    print(f"wrote {', '.join(str(p) for p in paths.values())}")
    return 0


def _add_run_command(subcommands) -> None:
    parser = subcommands.add_parser(
        "run", help="simulate uniaxial compression; write summary.json, curve.csv, "
                    "results.npz and report.html")
    add_spec_arguments(parser)
    parser.add_argument("--out", required=True, metavar="DIR", help="output directory")
    parser.add_argument("--deliver", choices=["modulus", "peak", "full"],
                        help="override loading.deliver")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(handler=_run)


# --- study -------------------------------------------------------------------------------

def _study_convergence(arguments: argparse.Namespace) -> int:
    from .studies.convergence import run_convergence_study
    from .studies.report import print_report, write_outputs

    _check_processes(arguments)
    spec = spec_from_arguments(arguments)

    def on_run(index, total, point, row) -> None:
        state = (f"{row['wall_time_s']:.1f} s, peak {row['peak_stress_mpa']:.3f} MPa"
                 if row["status"] == "ok" else f"failed: {row['message']}")
        print(f"[{index + 1}/{total}] {point.label}: {state}", flush=True)

    result = run_convergence_study(spec, quick=arguments.quick,
                                   on_run=None if arguments.quiet else on_run,
                                   processes=arguments.processes)
    print()
    print_report(result)
    paths = write_outputs(result, arguments.out)
    print(f"\nwrote {', '.join(str(p) for p in paths.values())}")
    return 0


def _check_processes(arguments: argparse.Namespace) -> None:
    if arguments.processes is not None and arguments.processes < 1:
        raise InputError("--processes must be at least 1")


def add_processes_argument(parser: argparse.ArgumentParser) -> None:
    """--processes of the studies that run locally (mesocrete.studies.local_runs)."""
    parser.add_argument("--processes", type=int, metavar="N",
                        help="processes for the runs too small for the solver's "
                             "threads, side by side, this one included (default: one per "
                             "core; 1: every run in this process, one after another)")


def _study_seeds(arguments: argparse.Namespace) -> int:
    from .studies.seeds import format_statistics, run_seed_study, write_seed_study

    if arguments.seeds < 1 or arguments.first_seed < 0:
        raise InputError("--seeds must be at least 1 and --first-seed at least 0")
    _check_processes(arguments)
    spec = spec_from_arguments(arguments).with_deliver(arguments.deliver)

    def on_run(index, total, seed, row) -> None:
        print(f"[{index + 1}/{total}] seed {seed}: strength {row['strength_mpa']:.2f} MPa at "
              f"strain {row['strain_at_peak']:.5f}, E {row['initial_modulus_mpa']:.0f} MPa "
              f"({row['wall_time_s']:.1f} s)", flush=True)

    seeds = range(arguments.first_seed, arguments.first_seed + arguments.seeds)
    study = run_seed_study(spec, seeds, on_run=None if arguments.quiet else on_run,
                           processes=arguments.processes)
    print(format_statistics(study))
    if arguments.out:
        paths = write_seed_study(study, arguments.out)
        print(f"wrote {', '.join(str(p) for p in paths.values())}")
    return 0


def _study_size_effect(arguments: argparse.Namespace) -> int:
    from .studies import size_effect

    _check_processes(arguments)
    if arguments.runs is not None:
        if arguments.spec is not None or arguments.preset is not None:
            raise InputError("--runs reads the runs of an earlier study: give no spec")
        try:
            study = size_effect.SizeEffectStudy.from_json(
                json.loads(Path(arguments.runs).read_text())["study"])
        except OSError as error:
            raise InputError(f"cannot read {arguments.runs}: {error.strerror}") from None
        except (ValueError, KeyError, TypeError) as error:
            raise InputError(f"{arguments.runs} is not a size-effect.json: {error}") from None
    else:
        try:
            depths = [float(text) for text in arguments.depths.split(",") if text.strip()]
        except ValueError:
            raise InputError(f"--depths must be comma-separated numbers (mm), not "
                             f"{arguments.depths!r}") from None
        if arguments.seeds < 1:
            raise InputError("--seeds must be at least 1")
        spec = spec_from_arguments(arguments)
        seeds = list(range(spec.geometry.seed, spec.geometry.seed + arguments.seeds))
        try:
            items = size_effect.study_runs(spec, depths, quick=arguments.quick, seeds=seeds)
        except (ValueError, ValidationError) as error:
            raise InputError(f"cannot scale this beam: {error}") from None

        def on_run(index, total, role, row) -> None:
            if role == size_effect.MATERIAL:
                state = (f"tension prism, seed {row['seed']}, {row['n_cells']} cells: E "
                         f"{row['elastic_modulus_mpa']:.0f} MPa, f_t "
                         f"{row['tensile_strength_mpa']:.3f} MPa")
            else:
                state = (f"beam d = {row['depth_mm']:g} mm ({row['deliver']}), seed "
                         f"{row['seed']}, "
                         f"{row['n_cells']} cells: P {row['peak_force_n']:.2f} N, σ_N "
                         f"{row['sigma_n_mpa']:.3f} MPa")
            print(f"[{index + 1}/{total}] {state} ({row['wall_time_s']:.1f} s)", flush=True)

        if not arguments.quiet:
            print(f"{len(items)} runs: the tension prism, then beams of depth "
                  f"{', '.join(f'{d:g}' for d in sorted(set(depths)))} mm, on seed"
                  f"{'s' if len(seeds) > 1 else ''} {', '.join(map(str, seeds))}", flush=True)
        study = size_effect.run_size_effect_study(
            spec, depths, quick=arguments.quick, seeds=seeds,
            on_run=None if arguments.quiet else on_run,
            processes=arguments.processes)
    table = size_effect.size_effect_table(study)
    print(size_effect.format_table(study, table))
    paths = size_effect.write_size_effect_study(study, table, arguments.out)
    print(f"wrote {', '.join(str(p) for p in paths.values())}")
    return 0


def parse_assignments(texts: list[str] | None) -> dict:
    """PATH=VALUE texts (--set) -> {path: value}, the value read as JSON where it is JSON
    (4.0, true, "x") and kept as text otherwise."""
    values = {}
    for assignment in texts or []:
        path, _, text = assignment.partition("=")
        try:
            values[path] = json.loads(text)
        except json.JSONDecodeError:
            values[path] = text
    return values


def _study_lab(arguments: argparse.Namespace) -> int:
    from .studies import lab_report, lab_suite

    material, overrides = {}, {}
    for path, value in parse_assignments(arguments.set).items():
        (material if path.startswith("materials.") else overrides)[path] = value
    tests = arguments.tests.split(",") if arguments.tests else list(lab_suite.DEFAULT_TESTS)
    try:
        specs = lab_suite.suite_specs(material, tests, overrides)
    except (ValueError, KeyError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2

    def on_run(name, summary):
        if not arguments.quiet:
            print(f"  {name:12s} {summary['n_cells']:6d} cells  peak "
                  f"{summary['peak_stress_mpa']:8.3f} MPa  {summary['wall_time_s']:7.1f} s",
                  flush=True)

    runs = lab_suite.run_suite(specs, on_run=on_run)
    for row in lab_suite.suite_table(runs):
        print(f"{row['name']:12s} {row['result']}: {row['value']:.4g}")
    validation = None
    if arguments.validate:
        sensitivities = None
        if "compression" in specs:
            sensitivities = lab_suite.sensitivity(specs["compression"], on_run=on_run)
        validation = lab_suite.validation_rows(runs, sensitivities)
        print(lab_suite.markdown_table(validation))
    if arguments.out:
        for path in lab_report.write_outputs(runs, arguments.out, validation).values():
            print(f"wrote {path}")
    return 0


def _add_study_command(subcommands) -> None:
    parser = subcommands.add_parser("study", help="parameter studies of one specimen")
    studies = parser.add_subparsers(dest="study", metavar="STUDY", required=True)
    convergence = studies.add_parser(
        "convergence", help="speed against error over cell size, load increment, "
                            "relaxation tolerance and time-step safety (see "
                            "mesocrete.studies.grid); writes convergence.csv/.json/.html/.txt")
    add_spec_arguments(convergence)
    convergence.add_argument("--out", default="convergence-study", metavar="DIR",
                             help="output directory (default: convergence-study)")
    convergence.add_argument("--quick", action="store_true",
                             help="three levels per factor instead of four or five")
    convergence.add_argument("--quiet", action="store_true", help="no line per run")
    add_processes_argument(convergence)
    convergence.set_defaults(handler=_study_convergence)

    seeds = studies.add_parser(
        "seeds", help="the same specimen over several geometry seeds (aggregate layouts): "
                      "mean, spread and standard error of strength, strain at peak and "
                      "modulus")
    add_spec_arguments(seeds)
    seeds.add_argument("--seeds", type=int, default=5, metavar="N",
                       help="how many seeds (default 5)")
    seeds.add_argument("--first-seed", type=int, default=0, metavar="K",
                       help="run seeds K … K+N−1 (default 0)")
    seeds.add_argument("--deliver", choices=["modulus", "peak", "full"], default="peak",
                       help="how far each run goes (default peak: enough for the strength)")
    seeds.add_argument("--out", metavar="DIR", help="also write seeds.csv and seeds.json")
    seeds.add_argument("--quiet", action="store_true", help="no line per run")
    add_processes_argument(seeds)
    seeds.set_defaults(handler=_study_seeds)

    from .studies.size_effect import DEFAULT_DEPTHS_MM

    size = studies.add_parser(
        "size-effect", help="geometrically similar notched beams (bending spec) of several "
                            "depths to their peaks: nominal strength against depth, beside a "
                            "cohesive-crack model fed with the model's own E, f_t and G_F and "
                            "Bažant's size-effect law fitted; writes size-effect.csv/.json/.html")
    add_spec_arguments(size)
    depths = ",".join(f"{d:g}" for d in DEFAULT_DEPTHS_MM)
    size.add_argument("--depths", default=depths, metavar="LIST",
                      help=f"beam depths d in mm (default {depths}); the middle one runs its "
                           "full curve for G_F")
    size.add_argument("--seeds", type=int, default=1, metavar="N",
                      help="run every specimen on the seeds K … K+N−1 (K: the spec's "
                           "geometry.seed; default 1 seed) and take the means")
    size.add_argument("--out", default="size-effect-study", metavar="DIR",
                      help="output directory (default: size-effect-study)")
    size.add_argument("--quick", action="store_true",
                      help="every run at twice the spec's cell size (a quarter of the "
                           "cells: a coarser material, for a first look)")
    size.add_argument("--runs", metavar="FILE",
                      help="no runs: the table and figure again from an earlier study's "
                           "size-effect.json")
    size.add_argument("--quiet", action="store_true", help="no line per run")
    add_processes_argument(size)
    size.set_defaults(handler=_study_size_effect)

    lab = studies.add_parser(
        "lab", help="the lab's tests of one concrete side by side ("
                    + ", ".join(f"{entry.name} {entry.preset}" for entry in SUITE.values())
                    + "), with --validate the validation table (docs/LAB_TESTS.md)")
    lab.add_argument("--set", action="append", metavar="PATH=VALUE",
                     help="a field for every test, e.g. materials.mortar.tensile_strength_mpa"
                          "=4.0 or geometry.seed=2 (repeatable)")
    lab.add_argument("--tests", metavar="LIST",
                     help="comma-separated subset of " + ",".join(SUITE))
    lab.add_argument("--validate", action="store_true",
                     help="also the validation table, with the f_t and E sensitivity runs")
    lab.add_argument("--out", metavar="DIR", help="write lab-suite.json/.html (and "
                                                  "lab-validation.md)")
    lab.add_argument("--quiet", action="store_true", help="no line per run")
    lab.set_defaults(handler=_study_lab)


# --- entry point --------------------------------------------------------------------------

def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="mesocrete",
        description="2D mesoscale concrete in uniaxial compression (Voronoi RBSM).")
    from . import __version__
    parser.add_argument("--version", action="version", version=f"mesocrete {__version__}")
    subcommands = parser.add_subparsers(dest="command", metavar="COMMAND")
    _add_presets_command(subcommands)
    _add_mesh_command(subcommands)
    _add_run_command(subcommands)
    _add_study_command(subcommands)
    return parser


def main(argv: list[str] | None = None) -> int:
    return dispatch(build_parser(), argv)


def dispatch(parser: argparse.ArgumentParser, argv: list[str] | None) -> int:
    """Run the parsed command's handler; its InputError is exit 2, RuntimeError exit 1,
    each printed on one line (also the service's CLI, backend/cli.py)."""
    arguments = parser.parse_args(argv)
    if getattr(arguments, "handler", None) is None:
        parser.print_help()
        return EXIT_BAD_INPUT
    try:
        return arguments.handler(arguments)
    except InputError as error:
        print(f"mesocrete {arguments.command}: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except RuntimeError as error:
        print(f"mesocrete {arguments.command}: failed: {error}", file=sys.stderr)
        return EXIT_FAILED


def exit_without_teardown(code: int) -> None:
    """End the process with `code` once the exit handlers have run, skipping the
    interpreter's teardown: freeing every module's objects and numba's and LLVM's
    compiled code took about 0.1 s after a seed study (0.4 s CPU under load), with
    nothing left to release that the operating system does not. Only for a process that
    ends here (`console`), never for a caller of main()."""
    import atexit

    atexit._run_exitfuncs()   # logging, multiprocessing's finalizers, weakref.finalize
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):   # a closed or broken pipe: nothing more to say
            code = code or EXIT_FAILED
    os._exit(code)


def console() -> None:
    """The `mesocrete` command (pyproject's entry point) and `python -m mesocrete.cli`."""
    exit_without_teardown(main())


if __name__ == "__main__":
    console()
