"""The commands besides run and validate-steps: frame-info, list, animate, sweep, export,
stability, describe, host-env and paper-figures (each ``cmd_NAME(args) -> exit status``)."""
import argparse
import json
import sys
from pathlib import Path

from .options import (REPOSITORY, SCENARIOS, parse_settings, parse_value, processes_ok, report, report_folder,
                      study_folder)


def cmd_frame_info(args: argparse.Namespace) -> int:
    import numpy as np
    from crane_frame import FrameModel, GantryGeometry

    geometry = GantryGeometry(n_girder=args.n_girder, n_leg=args.n_leg)
    model = FrameModel(geometry.mesh(), m_T=args.m_T)
    mesh = model.mesh
    load = (args.m_T + args.m_p) * 9.81
    deflection = model.static_deflection(geometry.span / 2, [0.0, -load, 0.0])
    lengths = model.matrices.length
    mass = sum(mesh.sections[s].rho * mesh.sections[s].A * L for s, L in zip(mesh.section, lengths))
    freqs = model.frequencies_hz(10)
    print(f"nodes {len(mesh.nodes)}, elements {len(mesh.elements)} ({geometry.n_girder} girder, "
          f"{4 * geometry.n_leg} legs), free DOFs {model.n_modes}, frame mass {mass:.1f} kg")
    print("first natural frequencies [Hz]: " + ", ".join(f"{f:.3f}" for f in freqs))
    print(f"static midpoint deflection under m_T + m_p = {args.m_T + args.m_p:g} kg at midspan: "
          f"v = {deflection[1] * 1e3:.4f} mm")
    if args.json:
        data = mesh.to_json(frequencies_hz=freqs)
        data["static_midpoint_deflection"] = {"load_N": [0.0, -load, 0.0], "at_x": geometry.span / 2,
                                              "v_m": float(deflection[1])}
        try:
            Path(args.json).write_text(json.dumps(data, indent=1))
        except OSError as error:
            print(f"error: cannot write {args.json}: {error.strerror}", file=sys.stderr)
            return 2
        print(f"mesh written to {args.json}")
    return 0 if np.isfinite(freqs).all() else 1


def cmd_list(args: argparse.Namespace) -> int:
    from cosim_master import ScenarioError, load_scenario
    from cosim_master.studies.stability import load_study
    for path in sorted(SCENARIOS.rglob("*.toml")):
        try:
            if path.parent.name == "studies":
                study = load_study(path)
                detail = (f"stability study: {len(study.cases)} cases × {len(study.schemes)} schemes × "
                          f"{len(study.steps)} steps over {study.horizon:g} s (gantry-cosim stability {path.name})")
            else:
                s = load_scenario(path)
                detail = (f"{s.description}  [{s.simulation.algorithm}, h = {s.simulation.step:g} s, "
                          f"runs: {', '.join(s.runs())}]")
        except ScenarioError as error:
            detail = f"(not runnable: {error.problems[0]})"
        print(f"{path.relative_to(REPOSITORY)}\n    {detail}")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    from cosim_master import ScenarioError
    from cosim_master.studies.sweep import sweep
    grid = {}
    for item in args.set or []:
        key, sep, values = item.partition("=")
        if not sep or not values:
            print(f"error: --set {item!r}: expected instance.variable=v1,v2,...", file=sys.stderr)
            return 2
        grid[key.strip()] = [parse_value(v) for v in values.split(",")]
    if not grid:
        print("error: give at least one --set instance.variable=v1,v2,...", file=sys.stderr)
        return 2
    folder = study_folder(args, "sweep")
    if folder is None:
        return 2
    total = 1
    for values in grid.values():
        total *= len(values)
    with folder:
        out = folder.path
        print(f"{args.scenario}: {total} runs " + ("on the Dask scheduler " + args.dask if args.dask
                                                  else f"on {args.processes} processes") + f" -> {out}")
        try:
            rows = sweep(args.scenario, grid, out, processes=args.processes, dask=args.dask, plots=args.plots,
                         progress=lambda done, n, key: print(f"  [{done}/{n}]", flush=True),
                         overwrite=args.overwrite)
        except ScenarioError as error:
            report(error)
            return 2
        except KeyboardInterrupt:
            print(f"interrupted: the finished runs are in {out / 'sweep.md'} and {out / 'report.html'}",
                  file=sys.stderr)
            return 130
    print((out / "sweep.md").read_text())
    print(f"report: {out / 'report.html'}")
    return 0 if all(r.get("completed") for r in rows) else 1


def cmd_export(args: argparse.Namespace) -> int:
    from cosim_master import ScenarioError, load_scenario
    from cosim_master.interop.export import write_osp, write_ssp
    if not args.ssp and not args.osp:
        print("error: give --ssp FILE and/or --osp DIR", file=sys.stderr)
        return 2
    try:
        scenario = load_scenario(args.scenario, step=args.step, settings=parse_settings(args.set))
    except ScenarioError as error:
        report(error)
        return 2
    taken = [str(p) for p in ([Path(args.ssp)] if args.ssp else []) + ([Path(args.osp) / "OspSystemStructure.xml"]
                                                                       if args.osp else []) if p.exists()]
    if taken and not args.overwrite:
        print(f"error: {', '.join(taken)} exists; choose another name or pass --overwrite", file=sys.stderr)
        return 2
    if args.ssp:
        print(f"wrote {write_ssp(scenario, args.ssp)} (parameter set '{'scenario'}')")
    if args.osp:
        print(f"wrote {write_osp(scenario, args.osp)} and the FMUs beside it")
    return 0


def cmd_stability(args: argparse.Namespace) -> int:
    from cosim_master import ScenarioError
    from cosim_master.studies.runner import JobsInterrupted
    from cosim_master.studies.stability import load_study, run_study, write_report
    if not processes_ok(args):
        return 2
    try:
        study = load_study(args.study)
    except ScenarioError as error:
        report(error)
        return 2
    folder = report_folder(args, "stability", args.study)
    if folder is None:
        return 2
    with folder:
        out = folder.path
        total = len(study.cases) * len(study.schemes) * len(study.steps)
        print(f"{args.study}: {total} runs of {study.horizon:g} s on {args.processes} processes -> {out}")
        try:
            rows = run_study(study, processes=args.processes,
                             progress=lambda done, n, key: print(f"  [{done}/{n}] {key[0]}, {key[1]}, "
                                                                 f"{key[2] * 1e3:g} ms", flush=True))
        except JobsInterrupted as stopped:
            write_report(study, stopped.rows, out, interrupted=True)
            print(f"interrupted: the {len(stopped.rows)} finished runs are in {out / 'report.html'}", file=sys.stderr)
            return 130
        write_report(study, rows, out)
    print((out / "stability.md").read_text())
    print(f"report: {out / 'report.html'}")
    return 0


def cmd_describe(args: argparse.Namespace) -> int:
    from cosim_master.interop.describe import has_block, tables, update_readme
    from .fmu_builder import FMUS, SOURCE
    if args.update_readmes:
        built = Path(args.fmu or "build/fmus")
        for name, (adapter, _) in FMUS.items():
            readme = (SOURCE / adapter).parent / "README.md"
            fmu = built / f"{name}.fmu"
            if not fmu.exists():
                print(f"error: {fmu} not found: gantry-cosim build-fmus first", file=sys.stderr)
                return 2
            if has_block(readme, name):
                print(f"{readme} ({name}): {'updated' if update_readme(readme, name, fmu) else 'up to date'}")
        return 0
    if not args.fmu or not Path(args.fmu).is_file():
        print(f"error: {args.fmu!r}: give an FMU file (e.g. build/fmus/TrolleyPayload.fmu)", file=sys.stderr)
        return 2
    try:
        print(tables(args.fmu), end="")
    except Exception as error:                 # not an FMU, or a broken model description
        print(f"error: {args.fmu}: not a readable FMU ({error})", file=sys.stderr)
        return 2
    return 0


def cmd_host_env(args: argparse.Namespace) -> int:
    from .fmu_builder import host_environment
    for name, value in host_environment().items():
        print(f"export {name}={value}")
    return 0


def cmd_paper_figures(args: argparse.Namespace) -> int:
    from .paper import paper_figures
    paths = paper_figures(args.results, args.out)
    if not paths:
        print(f"error: no paper scenario results under {args.results}", file=sys.stderr)
        return 2
    return 0


def cmd_animate(args: argparse.Namespace) -> int:
    from .animation import AnimationError, animate

    def progress(done, total):
        if sys.stderr.isatty() or done == total or done % max(1, total // 10) == 0:
            end = "\n" if done == total else ""
            sys.stderr.write(f"\r  animate [{'#' * (30 * done // total):<30}] {done}/{total} frames{end}")
            sys.stderr.flush()
    try:
        path, frames = animate(args.folder, args.out, args.scale, args.fps, args.speed, args.view, progress)
    except AnimationError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(f"{frames} frames -> {path}")
    folder = Path(args.folder)
    if Path(path).parent.resolve() == folder.resolve():
        from cosim_master.results.folder import remember
        remember(folder, Path(path).name)            # --overwrite of the run removes it with the rest
        if (folder / "report.html").exists():
            from cosim_master.results.report import write_run_report
            print(f"report: {write_run_report(folder)}")     # now with the animation
    return 0
