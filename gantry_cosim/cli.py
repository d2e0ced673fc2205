"""gantry-cosim: build the FMUs, inspect the frame, run scenarios (see README.md)."""
import argparse
import os
import signal
import sys
import threading
from pathlib import Path

from cosim_master.interrupts import raise_interrupt
from cosim_master.scenario.model import ALGORITHMS, EXTRAPOLATION_ORDERS

from . import commands
from .options import Progress, log_message, parse_settings, report

def cmd_build_fmus(args: argparse.Namespace) -> int:
    from .fmu_builder import build_all
    build_all(args.out)
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    from cosim_master import (CosimError, ScenarioError, begin_results, load_scenario, output_folder, run_scenario,
                              write_results)
    from cosim_master.results.energy import describe
    from cosim_master.results.folder import space_needed
    from cosim_master.results.report import write_run_report
    status = 0
    if args.out and len(args.scenarios) > 1 and not _distinct_names(args):
        return 2
    for path in args.scenarios:
        try:
            scenario = load_scenario(path, step=args.step, algorithm=args.algorithm, settings=parse_settings(args.set),
                                     extrapolation=args.extrapolation, stop=args.stop,
                                     outputs=args.output.split(",") if args.output else None)
        except ScenarioError as error:
            report(error)
            _refused_summary(args, path, error)
            return 2
        try:
            folder = output_folder(scenario.name, Path(args.out) / scenario.name if args.out and len(args.scenarios) > 1
                                   else args.out, overwrite=args.overwrite)
        except CosimError as error:
            report(error)
            return 2
        with folder:
            too_big = None if args.force else space_needed(scenario, folder.path)
            if too_big:
                print(f"error: {scenario.name}: {too_big}; use a larger step, a shorter run or fewer [output] "
                      "variables, or --force to run anyway", file=sys.stderr)
                return 2
            print(f"{scenario.name}: {scenario.simulation.algorithm}, h = {scenario.simulation.step:g} s, "
                  f"{scenario.simulation.steps} steps, runs {', '.join(scenario.runs())} -> {folder.path}")
            try:
                begin_results(scenario, folder.path)
                results = run_scenario(scenario, progress=None if args.quiet else Progress(), log=log_message,
                                       folder=folder.path)
                extra = _estimate_error(args, path, scenario, results, folder.path) if args.estimate_error else None
                summary = write_results(scenario, results, folder.path, plots=not args.no_plots, extra=extra)
                page = write_run_report(folder.path)
            except CosimError as error:
                report(error)
                return 1
        for name, result in results.items():
            state = "completed" if result.completed else f"INCOMPLETE: {result.error}"
            speed = (f"{result.real_time_factor:.0f}x real time over {result.simulated_time:g} s"
                     if result.steps else "no step taken")
            print(f"  {name:<10} {result.steps} steps, {result.iterations} iterations, stepping "
                  f"{result.stepping_time:.3f} s ({speed}), {len(result.warnings)} warnings: {state}")
            if name in summary["energy_balance"]:
                print(f"  {'':<10} {describe(summary['energy_balance'][name])}")
        print(f"  wrote {', '.join(summary['files'])}")
        print(f"  report: {page}")
        if not summary["completed"]:
            status = 1
    return status


def _distinct_names(args) -> bool:
    """Several scenarios into one --out go to --out/NAME each: refuse two that share a name."""
    from cosim_master import ScenarioError, load_scenario
    seen = {}
    for path in args.scenarios:
        try:
            name = load_scenario(path, check_limits=False).name
        except ScenarioError:
            continue                        # reported when its turn comes
        if name in seen:
            print(f"error: {seen[name]} and {path} are both named {name!r}: their results would share "
                  f"{Path(args.out) / name}; give one another name", file=sys.stderr)
            return False
        seen[name] = path
    return True


def _refused_summary(args, path, error):
    """With an --out for a single scenario, a scenario refused before it ran still leaves a
    summary.json there ("completed": false, the problems), unless the folder holds results."""
    from cosim_master import CosimError, ResultFolder
    from cosim_master.results.folder import atomic_write, strict_json
    if not args.out or len(args.scenarios) > 1:
        return
    try:
        with ResultFolder(args.out, overwrite=args.overwrite) as place:
            atomic_write(place.path / "summary.json", strict_json(
                {"scenario": Path(path).stem, "source": str(path), "completed": False, "error": str(error),
                 "problems": getattr(error, "problems", [])}, indent=2))
    except CosimError:
        pass                                  # the folder is taken or unwritable: the message said enough


def _estimate_error(args, path, scenario, results, folder):
    """--estimate-error: the base run again at h/2 (into FOLDER/half-step) and the estimate of
    the base run's coupling error per recorded variable; the summary's "error_estimate"."""
    from cosim_master import BASE_RUN, ResultFolder, load_scenario, run
    from cosim_master.results.error_estimate import estimate, plot
    base = results.get(BASE_RUN)
    if base is None or not base.completed:
        return {"error_estimate": {"error": "the base run did not complete; nothing to estimate"}}
    h = scenario.simulation.step
    half = load_scenario(path, step=h / 2, algorithm=args.algorithm, settings=parse_settings(args.set),
                         extrapolation=args.extrapolation, stop=args.stop,
                         outputs=args.output.split(",") if args.output else None)
    print(f"  estimating the coupling error: the base run again at h/2 = {h / 2:g} s")
    with ResultFolder(Path(folder) / "half-step", overwrite=True) as place:
        fine = run(half, BASE_RUN, progress=None if args.quiet else (lambda f, t: Progress()("h/2", f, t)),
                   log=log_message, folder=place.path)
    if not fine.completed:
        return {"error_estimate": {"step": h, "error": f"the run at h/2 failed: {fine.error}"}}
    shown = scenario.validation.variables or list(scenario.outputs)     # the compared ones, if declared
    table, series = estimate(base, fine, shown)
    if not args.no_plots:
        plot(series, shown, table, h, Path(folder) / "error_estimate.png")
    for name, e in table.items():
        print(f"    {name:<22} estimated error {e['max']:.3g} ({100 * e['relative']:.3g} % of max |y|) "
              f"at t = {e['at_time']:.4g} s")
    return {"error_estimate": {"step": h, "method": "2 |y(h) - y(h/2)| (Richardson, order >= 1)",
                               "variables": table}}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="gantry-cosim", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("build-fmus", help="build every FMU: native (C) into OUT and OUT/fmi3, the pythonfmu "
                       "reference builds into OUT/python and OUT/python/fmi3")
    p.add_argument("--out", default="build/fmus", help="output folder (default build/fmus)")
    p.set_defaults(func=cmd_build_fmus)

    p = sub.add_parser("frame-info", help="summary of the default gantry mesh; --json writes it")
    p.add_argument("--json", help="write the mesh (nodes, elements, sections, supports) as JSON")
    p.add_argument("--n-girder", type=int, default=24)
    p.add_argument("--n-leg", type=int, default=8)
    p.add_argument("--m-T", type=float, default=50.0, dest="m_T", help="trolley mass [kg]")
    p.add_argument("--m-p", type=float, default=1200.0, dest="m_p", help="payload mass [kg]")
    p.set_defaults(func=commands.cmd_frame_info)

    p = sub.add_parser("list", help="show the shipped scenarios")
    p.set_defaults(func=commands.cmd_list)

    p = sub.add_parser("run", help="run scenario files or systems (SSP, OSP); write CSV, JSON summary and plots")
    p.add_argument("scenarios", nargs="+", help="scenario TOML files, SSP archives (or folders with "
                   "SystemStructure.ssd) or OspSystemStructure.xml files")
    p.add_argument("--step", type=float, help="communication step [s]")
    p.add_argument("--stop", type=float, help="end time [s]")
    p.add_argument("--output", metavar="INSTANCE.VAR,...", help="the recorded variables (default: the scenario's, "
                   "for a system every Real output)")
    p.add_argument("--algorithm", choices=ALGORITHMS)
    p.add_argument("--extrapolation", type=int, choices=EXTRAPOLATION_ORDERS)
    p.add_argument("--set", action="append", metavar="INSTANCE.VAR=VALUE",
                   help="override a parameter (or simulation.KEY, or a shared parameter NAME=VALUE)")
    p.add_argument("--out", help="result folder (default results/NAME, never overwritten)")
    p.add_argument("--overwrite", action="store_true", help="allow writing into a non-empty --out")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--force", action="store_true", help="run even when the results are estimated not to fit the "
                   "free space or the file-size limit")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--estimate-error", action="store_true",
                   help="run the base run again at h/2 and report the estimated coupling error per variable")
    p.set_defaults(func=cmd_run)
    p = sub.add_parser("animate", help="an animation of a crane run from its folder: frame, trolley, cable, "
                       "payload and a strip of theta, phi and the mid-girder deflection (GIF, or MP4 with ffmpeg)")
    p.add_argument("folder", help="a run folder (results/NAME)")
    p.add_argument("--out", help="output file, .gif or .mp4 (default FOLDER/animation.gif)")
    p.add_argument("--scale", type=float, help="exaggeration of the frame's deflection (default: the largest "
                   "drawn at 8 %% of the span)")
    p.add_argument("--fps", type=float, default=15.0, help="frames per second of film (default 15)")
    p.add_argument("--speed", type=float, default=1.0, help="simulated seconds per second of film (default 1)")
    p.add_argument("--view", choices=("3d", "side", "top"), default="3d")
    p.set_defaults(func=commands.cmd_animate)

    p = sub.add_parser("validate-steps", help="step-size study: errors, orders, cost, recommended step")
    p.add_argument("scenario")
    p.add_argument("--steps", help="comma-separated ladder [s] (default 0.04,...,0.000625)")
    p.add_argument("--algorithms", default="jacobi,gauss-seidel", help="comma-separated (jacobi, gauss-seidel, "
                   "iterative, adaptive)")
    p.add_argument("--extrapolation", default="0", help="comma-separated orders, e.g. 0,1")
    p.add_argument("--tol", default="1e-2", help="max error / max |reference| for every compared variable")
    p.add_argument("--stop", type=float, help="shorter end time [s]")
    p.add_argument("--processes", type=int, default=2)
    p.add_argument("--reference-step", type=float, help="reference step [s] (default per reference)")
    p.add_argument("--set", action="append", metavar="INSTANCE.VAR=VALUE", help="override a parameter")
    p.add_argument("--out", help="report folder (default results/validation/NAME, never overwritten)")
    p.add_argument("--overwrite", action="store_true", help="allow replacing the results in a non-empty --out")
    p.set_defaults(func=lambda args: __import__("gantry_cosim.step_study", fromlist=["x"]).main_validate(args))

    p = sub.add_parser("stability", help="long runs of coupling schemes: bounded energy balance or not, "
                                         "largest stable step (a study file, e.g. scenarios/studies/)")
    p.add_argument("study")
    p.add_argument("--processes", type=int, default=2)
    p.add_argument("--out", help="report folder (default results/stability/NAME, never overwritten)")
    p.add_argument("--overwrite", action="store_true", help="allow replacing the results in a non-empty --out")
    p.set_defaults(func=commands.cmd_stability)

    p = sub.add_parser("sweep", help="run the product of parameter values, tabulate the scenario's metrics")
    p.add_argument("scenario")
    p.add_argument("--set", action="append", metavar="INSTANCE.VAR=V1,V2,...", help="values of one parameter")
    p.add_argument("--processes", type=int, default=2)
    p.add_argument("--dask", metavar="SCHEDULER_ADDRESS", help="run on a Dask cluster (tcp://host:8786)")
    p.add_argument("--plots", action="store_true", help="write each run's plots too")
    p.add_argument("--out", help="folder (default results/sweep/NAME, never overwritten)")
    p.add_argument("--overwrite", action="store_true", help="allow replacing the results in a non-empty --out")
    p.set_defaults(func=commands.cmd_sweep)

    p = sub.add_parser("export", help="write the scenario as an SSP archive and/or an OSP system structure")
    p.add_argument("scenario")
    p.add_argument("--ssp", help="SSP file to write (SystemStructure.ssd + resources/*.fmu)")
    p.add_argument("--osp", help="folder for OspSystemStructure.xml and copies of the FMUs")
    p.add_argument("--overwrite", action="store_true", help="replace an existing SSP file or OSP structure")
    p.add_argument("--step", type=float, help="communication step [s]")
    p.add_argument("--set", action="append", metavar="INSTANCE.VAR=VALUE", help="override a parameter")
    p.set_defaults(func=commands.cmd_export)

    p = sub.add_parser("bench", help="benchmark: the master against a bare fmpy loop, the direct models, ecos and "
                       "libcosim; frame step against mesh size (full, reduced); memory; parallel ladder")
    p.add_argument("--out", default="results/bench")
    p.add_argument("--stop", type=float, default=20.0, help="simulated time [s]")
    p.add_argument("--quick", action="store_true", help="one repeat, the default mesh, no ladder (smoke tests)")
    p.set_defaults(func=lambda args: __import__("gantry_cosim.bench", fromlist=["x"]).main_bench(args))

    p = sub.add_parser("describe", help="an FMU's parameters, inputs and outputs (name, unit, default, meaning)")
    p.add_argument("fmu", nargs="?", help="FMU file (with --update-readmes: the folder of built FMUs)")
    p.add_argument("--update-readmes", action="store_true",
                   help="rewrite the generated parameter tables in fmus/*/README.md from the built FMUs")
    p.set_defaults(func=commands.cmd_describe)

    p = sub.add_parser("host-env", help="print the LD_PRELOAD and PYTHONPATH lines a non-Python host "
                                        "(OMSimulator, C++ engines) needs for the pythonfmu builds (build/fmus/python; "
                                        "the native FMUs need nothing)")
    p.set_defaults(func=commands.cmd_host_env)

    p = sub.add_parser("paper-figures", help="draw the paper's Figs 6-16 from the paper scenarios' results")
    p.add_argument("results", help="folder holding one result folder per paper scenario")
    p.add_argument("--out", help="figure folder (default RESULTS/figures)")
    p.set_defaults(func=commands.cmd_paper_figures)
    return parser


def main(argv: list | None = None) -> int:
    args = build_parser().parse_args(argv)
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, raise_interrupt)        # SIGTERM ends a command as Ctrl-C does
        signal.signal(signal.SIGINT, signal.default_int_handler)   # even if started with SIGINT ignored
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)         # a file-size limit fails the write (EFBIG)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except Exception as error:                 # a bug: one line for the user, the details on request
        if os.environ.get("GANTRY_COSIM_DEBUG") == "1":
            raise
        print(f"error: gantry-cosim {args.command} failed unexpectedly: {type(error).__name__}: {error}\n"
              "  (a bug: please report it with this line; GANTRY_COSIM_DEBUG=1 shows the traceback)",
              file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
