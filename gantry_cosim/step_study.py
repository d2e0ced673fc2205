"""gantry-cosim validate-steps: which communication step is safe, with evidence."""
import argparse
import itertools
import math
import sys
import time
from functools import partial
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from cosim_master import ScenarioError, load_scenario
from cosim_master.results.folder import atomic_write, strict_json
from cosim_master.results.report import table, write_study_report
from cosim_master.studies.runner import JobsInterrupted
from cosim_master.results.run_result import variable_units
from cosim_master.scenario.model import Validation
from cosim_master.results.energy import energy_error, energy_held
from cosim_master.studies.stability import long_run
from cosim_master.studies.validation import (DEFAULT_LADDER, Variant, check_study, estimate_errors, evaluate,
                                             read_reference, run_ladder)
from cosim_master.studies.validation_report import study_report

from .options import parse_settings, report, study_folder
from .references import REFERENCES


def _reference_job(name, path, step, stop, settings=None):
    """Worker: the reference at ``step`` (its own process)."""
    scenario = load_scenario(path, settings=settings, check_limits=False)
    return REFERENCES[name][0](scenario, step, stop)


def own_horizon_check(runs: list, variables: list, validation: Validation, tolerance: float,
                      stop: float, held: Callable | None = None) -> dict:
    """Without [validation] horizon each run is checked over its own length for growth faster
    than linear (stability.classify, from the growth rate of its envelope): of its energy balance
    when an energy is declared (``held``: a run's data → the energy it holds, results.energy.energy_held),
    else of its largest difference to the next finer run, counted only once that difference
    exceeds the tolerance (a tiny error may grow harmlessly)."""
    from cosim_master.studies.stability import classify
    from cosim_master.studies.validation import _by_variant, _on_grid
    for items in _by_variant(runs).values():
        items = [r for r in items if r.data is not None and len(r.data) > 2]
        for i, r in enumerate(items):
            t = r.data["time"]
            if validation.energy_tree is not None:
                series, significant = energy_error(validation.energy_tree, r.data), True
                holds = held(r.data) if held is not None else None
            elif i + 1 < len(items):
                holds = None
                finer = items[i + 1]
                rel = [np.abs(r.data[n] - _on_grid(finer.data, t, n)) / (np.max(np.abs(finer.data[n])) or 1.0)
                       for n in variables]
                series = np.max(rel, axis=0)
                significant = float(series[-1]) > tolerance
            else:
                continue
            found = classify(t, series, stop, r.completed, holds)
            verdict = found["verdict"] if significant or not r.completed else "stable"
            r.long_run = {**found, "verdict": verdict, "completed": r.completed, "end": float(t[-1]),
                          "error": r.error, "horizon": stop,
                          "measure": "energy balance" if validation.energy_tree is not None
                          else "difference to the next finer step"}
            r.unstable = r.unstable or verdict == "unstable"


def _duration(seconds):
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.1f} min"


def variants_of(algorithms: Sequence[str], extrapolations: Sequence[int]) -> list:
    out = []
    for algorithm, p in itertools.product(algorithms, extrapolations):
        if algorithm == "adaptive":
            if p == extrapolations[0]:
                out.append(Variant("adaptive", 0))
        else:
            out.append(Variant(algorithm, p))
    return out


def validate_steps(path: Path | str, steps: Sequence[float] = DEFAULT_LADDER,
                   algorithms: Sequence[str] = ("jacobi", "gauss-seidel"), extrapolations: Sequence[int] = (0,),
                   tolerance: float = 1e-2, stop: float | None = None, processes: int = 2,
                   reference_step: float | None = None, out: Path | str = "results/validation",
                   settings: dict | None = None, log: Callable = print) -> dict:
    """Run the study and write its report into ``out``; returns the report dict."""
    out = Path(out)
    smallest = min(steps) if steps and min(steps) > 0 else None    # a system (SSP, OSP) may give no step
    scenario = load_scenario(path, stop=stop, step=smallest, settings=settings,
                             check_limits=False)   # it measures them
    steps = sorted(steps, reverse=True)
    variants = variants_of(list(algorithms), list(extrapolations))
    check_study(steps, variants, tolerance, scenario)
    stop = scenario.simulation.stop
    name = scenario.validation.reference
    variables = scenario.validation.variables or list(scenario.outputs)
    extra, info = [], {"name": name or None}
    reference = None
    if name.endswith(".csv"):
        units = variable_units(scenario)
        reference = read_reference(Path(name), variables, units, scenario)
        info.update(description=f"the values in {name}", file=name)
    elif name:
        if name not in REFERENCES:
            raise ScenarioError([f"validation.reference = {name!r}: unknown; give a CSV file (time, "
                                 f"instance.variable columns) or one of {', '.join(REFERENCES)}"], scenario.source)
        provider, description, own_order, fraction = REFERENCES[name]
        h_ref = reference_step or min(steps) * fraction
        info.update(description=description, step=h_ref)
        extra.append(("reference", _reference_job, (name, str(path), h_ref, stop, settings)))
        if own_order is not None:
            extra.append(("reference_coarse", _reference_job, (name, str(path), 2 * h_ref, stop, settings)))
    fixed = [v for v in variants if v.algorithm != "adaptive"]
    adaptive = [v for v in variants if v.algorithm == "adaptive"]
    horizon = scenario.validation.horizon
    if horizon:                 # every step also runs to the horizon: bounded energy or not
        extra += [(("long", (v, h)), long_run, (str(path), settings or {}, v, h,
                                                horizon)) for v in fixed for h in steps]
    log(f"{scenario.name}: {len(fixed)} variant(s) × {len(steps)} steps"
        + (" + adaptive" if adaptive else "") + (f" + reference ({name})" if name else "")
        + f", {processes} processes")

    # the cost of a job is about proportional to its steps; the reference iterates (×3)
    weight = {("run", (v, h)): stop / h for v in fixed for h in steps}
    for key, _, args in extra:
        weight[("extra", key)] = (horizon / key[1][1] if isinstance(key, tuple) else 3 * stop / args[2])
    clock = {"started": time.perf_counter(), "done": 0.0}
    total_weight = sum(weight.values()) or 1.0

    def remaining():
        elapsed = time.perf_counter() - clock["started"]
        if clock["done"] <= 0:
            return f"{_duration(elapsed)} so far"
        return f"{_duration(elapsed)} so far, about {_duration(elapsed * (total_weight / clock['done'] - 1))} left"

    def progress(done, total, kind, key):
        clock["done"] += weight.get((kind, key), 0.0)
        if kind == "extra" and isinstance(key, tuple):
            what = f"{key[1][0].label} h = {key[1][1]:g} s over the {horizon:g} s horizon"
        else:
            what = "reference" if kind == "extra" else f"{key[0].label} h = {key[1]:g} s"
        log(f"  [{done}/{total}] {what} ({remaining()})")

    def heartbeat(done, total, elapsed):
        log(f"  [{done}/{total}] still running{' (the reference solve is the longest job)' if name else ''}: "
            f"{remaining()}")

    runs, extras, wall = run_ladder(path, steps, fixed, stop=stop, settings=settings, processes=processes,
                                    extra_jobs=extra, progress=progress, heartbeat=heartbeat)
    if adaptive:
        more, _, wall_adaptive = run_ladder(path, [scenario.simulation.step], adaptive, stop=stop,
                                            settings=settings, processes=1, progress=progress)
        runs += more
        wall += wall_adaptive
    reference = extras.get("reference", reference)
    if reference is not None and "reference_coarse" in extras:
        coarse = extras["reference_coarse"]
        window = reference["time"] <= (scenario.validation.until or np.inf) + 1e-12
        info["own_error"] = {v: float(np.max(np.abs(np.interp(reference["time"], coarse["time"], coarse[v])
                                                        - reference[v])[window])) for v in variables}
        info["own_error_note"] = (f"max |ref(2h) - ref(h)| at h = {info['step']:g} s: an upper estimate of the "
                                  "reference's own error at h for an order ≥ 1 scheme")
    v = scenario.validation
    held = partial(energy_held, scenario)          # the run's data → the energy it holds and receives [J]
    evaluate(runs, reference, variables, v.energy_tree, until=v.until, held=held)
    if reference is None:                          # reference-free: Richardson estimates decide
        estimate_errors(runs, variables, until=v.until)
        info["description"] = ("none: every error is a Richardson estimate from the neighbouring steps, "
                               "trusted only where the observed order has settled")
    for r in runs:
        verdict = extras.get(("long", (r.variant, r.step)))
        if verdict is None:
            continue
        if not isinstance(verdict, dict):          # its worker crashed
            verdict = {"verdict": "unstable", "completed": False, "end": 0.0, "error": str(verdict)}
        r.long_run = {k: verdict.get(k) for k in ("verdict", "energy_half", "energy_end", "growth_rate",
                                                   "growth_error", "doubling", "completed", "end", "error")} \
            | {"horizon": horizon}
        r.unstable = r.unstable or verdict["verdict"] == "unstable"
    if not horizon:
        own_horizon_check(runs, variables, v, tolerance, stop, held)
    for r in runs:
        if r.variant.algorithm == "adaptive" and r.data is not None and len(r.data) > 1:
            r.step = float(np.mean(np.diff(r.data["time"])))
    serial = sum(r.wall_time for r in runs if math.isfinite(r.wall_time))
    report = study_report(scenario, runs, variables, tolerance, info, wall, serial, out, until=scenario.validation.until)
    log((out / "study.md").read_text())
    return report


def _interrupted_study(results: dict, out: Path) -> None:
    """study.json and report.html of a study stopped by Ctrl-C or SIGTERM: the finished runs."""
    rows = [{"algorithm": r.variant.label, "step": r.step, "completed": r.completed, "error": r.error,
             "wall_time_s": r.wall_time} for (kind, _), r in results.items() if kind == "run" and hasattr(r, "variant")]
    atomic_write(out / "study.json", strict_json({"interrupted": True, "finished_runs": rows}))
    write_study_report(out, "Step-size study (interrupted)", f"Interrupted after {len(rows)} runs: no recommendation.",
                       [("Finished runs", table(["scheme", "step [s]", "completed", "wall [s]"],
                                                [[r["algorithm"], r["step"], r["completed"], f"{r['wall_time_s']:.3g}"]
                                                 for r in rows]))], figures=[])


def main_validate(args: argparse.Namespace) -> int:
    try:
        steps = [float(s) for s in args.steps.split(",")] if args.steps else list(DEFAULT_LADDER)
        extrapolations = [int(p) for p in args.extrapolation.split(",")]
        tolerance = float(args.tol)
    except ValueError as error:
        report(error)
        return 2
    folder = study_folder(args, "validation")
    if folder is None:
        return 2
    with folder:
        out = folder.path
        try:
            validate_steps(args.scenario, steps, args.algorithms.split(","), extrapolations, tolerance, args.stop,
                           args.processes, args.reference_step, out, settings=parse_settings(args.set))
        except ScenarioError as error:
            report(error)
            return 2
        except JobsInterrupted as stopped:
            _interrupted_study(stopped.results, out)
            print(f"interrupted: the finished runs are in {out / 'report.html'}", file=sys.stderr)
            return 130
    print(f"wrote {out / 'study.md'}, {out / 'study.json'}, {out / 'study.png'}")
    print(f"report: {out / 'report.html'}")
    return 0
