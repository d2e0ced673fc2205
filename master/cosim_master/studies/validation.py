"""Step-size study: is a communication step small enough, and what does a smaller one cost?

A scenario's base run is repeated over a ladder of steps for several algorithms (in parallel
processes). Each run is compared with a reference solution (max and RMS error per variable,
relative to the reference's largest magnitude), the observed order between neighbouring
steps is computed, and a Richardson estimate gives an error without any reference:
e(h/2) ≈ |y_h − y_{h/2}| / (2^p − 1). Energy drift, cost and stability are reported, and for
each algorithm the largest step that meets the tolerance is recommended.
"""
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from cosim_master.errors import ScenarioError
from cosim_master.results.energy import energy_error
from cosim_master.running.execution import run
from cosim_master.running.schemes import make_algorithm
from cosim_master.scenario.model import ALGORITHMS, EXTRAPOLATION_ORDERS, Scenario, Simulation
from cosim_master.scenario.reader import load_scenario
from cosim_master.studies.runner import JobFailed, run_jobs

# An estimate must be this far within the tolerance: the Richardson estimate assumes the order
# observed between neighbours, which varies by up to ±0.5 where it counts as settled; on the
# two-mass benchmark estimates were 0.56-1.05 times the true errors.
ESTIMATE_SAFETY = 1.5
DEFAULT_LADDER = (0.04, 0.02, 0.01, 0.005, 0.0025, 0.00125, 0.000625)


@dataclass(frozen=True)
class Variant:
    algorithm: str
    extrapolation: int = 0

    @property
    def label(self) -> str:
        return f"{self.algorithm} (p={self.extrapolation})" if self.algorithm != "adaptive" else "adaptive"


@dataclass
class LadderRun:
    variant: Variant
    step: float
    completed: bool
    error: str
    wall_time: float
    stepping_time: float
    iterations: int
    rejected: int
    data: np.ndarray = None
    metrics: dict = field(default_factory=dict)    # variable → {max, rms, relative}
    energy_drift: float = float("nan")
    energy_relative: float = float("nan")
    unstable: bool = False
    long_run: dict = None                          # the horizon check (stability.classify), if asked
    asymptotic: bool = True                        # reference-free: the observed order is settled here


def check_study(steps: Sequence[float], variants: list, tolerance: float, scenario: Scenario) -> None:
    """Problems with a study's request, all at once (raises ScenarioError before anything runs)."""
    problems = []
    if len(steps) < 3:
        problems.append(f"--steps: {len(steps)} step(s) given; a ladder needs at least three to show an order")
    problems += [f"--steps: {h!r} must be > 0" for h in steps if not h > 0]
    if not tolerance > 0:
        problems.append(f"--tol = {tolerance!r}: must be > 0")
    for v in variants:
        if v.algorithm not in ALGORITHMS:
            problems.append(f"--algorithms: unknown algorithm {v.algorithm!r} ({', '.join(ALGORITHMS)})")
        if v.extrapolation not in EXTRAPOLATION_ORDERS:
            problems.append(f"--extrapolation: {v.extrapolation!r} must be 0, 1 or 2")
        if v.algorithm in ALGORITHMS and make_algorithm(Simulation(algorithm=v.algorithm)).needs_state:
            lacking = [n for n, f in scenario.fmus.items()
                       if f.interface is not None and not f.interface.model.coSimulation.canGetAndSetFMUstate]
            if lacking:
                problems.append(f"--algorithms: {v.algorithm} needs FMU state rollback, which "
                                f"{', '.join(lacking)} cannot do (canGetAndSetFMUstate=false)")
    span = scenario.simulation.stop - scenario.simulation.start
    for h in steps:
        if h > 0 and abs(span / h - round(span / h)) > 1e-9 * span / h:
            problems.append(f"--steps: {h!r} does not divide the interval [{scenario.simulation.start}, "
                            f"{scenario.simulation.stop}]")
    if problems:
        raise ScenarioError(problems, scenario.source)


def _one_run(path, step, variant, stop, settings):
    """Worker: one run of the ladder (its own process)."""
    scenario = load_scenario(path, step=step, algorithm=variant.algorithm, extrapolation=variant.extrapolation,
                             stop=stop, settings=settings, check_limits=False)
    result = run(scenario)
    return LadderRun(variant=variant, step=step, completed=result.completed, error=result.error,
                     wall_time=result.wall_time, stepping_time=result.stepping_time, iterations=result.iterations,
                     rejected=result.rejected, data=result.data)


def run_ladder(path: Path | str, steps: Sequence[float], variants: list, stop: float | None = None,
               settings: dict | None = None, processes: int = 2, extra_jobs: tuple = (),
               progress: Callable | None = None, dask: str | None = None, heartbeat: Callable | None = None) -> tuple:
    """Run every (variant, step); ``extra_jobs`` are (key, callable, args) run by the same runner
    (e.g. a reference solver). Returns (ladder runs, {key: extra result}, wall time [s])."""
    jobs = [(("extra", key), fn, args) for key, fn, args in extra_jobs]
    jobs += [(("run", (v, h)), _one_run, (str(path), h, v, stop, settings)) for v in variants for h in steps]
    started = time.perf_counter()
    results = run_jobs(jobs, processes=processes, dask=dask,
                       progress=(lambda done, total, key: progress(done, total, *key)) if progress else None,
                       heartbeat=heartbeat)
    runs, extras = [], {}
    for (kind, key), result in results.items():
        if kind == "extra":
            if isinstance(result, JobFailed) and not (isinstance(key, tuple) and key[0] == "long"):
                raise result.error                 # a broken reference; a crashed long run is a verdict
            extras[key] = result
        elif isinstance(result, JobFailed):      # a crash of the worker is an unstable or broken run
            runs.append(LadderRun(variant=key[0], step=key[1], completed=False, error=str(result.error),
                                  wall_time=float("nan"), stepping_time=float("nan"), iterations=0, rejected=0))
        else:
            runs.append(result)
    return runs, extras, time.perf_counter() - started


def read_reference(path: Path | str, variables: list, units: dict, scenario: Scenario) -> np.ndarray:
    """A reference solution from a CSV file: a first column ``time`` and columns named
    ``instance.variable``, each optionally followed by `` [unit]``. Returns a record array with
    ``time`` and the compared ``variables`` (interpolated onto any run's points by the study).
    Refuses, naming the file and what is wrong: a missing column, a unit other than the
    variable's, non-finite values, time not increasing or not covering the run."""
    where = f"validation.reference = {str(path)!r}"
    try:
        with open(path, encoding="utf-8") as f:
            header = [h.strip() for h in f.readline().strip().split(",")]
        values = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except (OSError, ValueError) as error:
        raise ScenarioError([f"{where}: cannot be read as CSV ({error})"], scenario.source) from None
    names = [h.split(" [")[0].strip() for h in header]
    given = {n: h.split(" [", 1)[1].rstrip("]").strip() for n, h in zip(names, header) if " [" in h}
    problems = []
    if not names or names[0].lower() != "time":
        problems.append(f"{where}: the first column must be time (found {header[0] if header else 'nothing'!r})")
    missing = [v for v in variables if v not in names]
    if missing:
        problems.append(f"{where}: no column for {', '.join(missing)} (columns: {', '.join(names[1:])})")
    for v in variables:
        if v in given and units.get(v) and given[v] != units[v]:
            problems.append(f"{where}: column {v} is in {given[v]!r}, the variable in {units[v]!r}")
    if not problems and values.shape[1] != len(names):
        problems.append(f"{where}: {values.shape[1]} values per row but {len(names)} columns in the header")
    if problems:
        raise ScenarioError(problems, scenario.source)
    data = np.rec.fromarrays(values.T, names=["time"] + names[1:])
    t = data["time"]
    sim = scenario.simulation
    end = min(sim.stop, scenario.validation.until or sim.stop)
    if len(t) < 2 or not np.all(np.diff(t) > 0):
        problems.append(f"{where}: time must increase from row to row")
    elif t[0] > sim.start + 1e-9 or t[-1] < end - 1e-9:
        problems.append(f"{where}: covers [{t[0]:g}, {t[-1]:g}] s, not the compared [{sim.start:g}, {end:g}] s")
    bad = [v for v in variables if not np.all(np.isfinite(data[v]))]
    if bad:
        problems.append(f"{where}: non-finite values in {', '.join(bad)}")
    if problems:
        raise ScenarioError(problems, scenario.source)
    return data


def estimate_errors(runs: dict, variables: list, until: float | None = None) -> dict:
    """Reference-free: each run's error estimated by Richardson extrapolation from its coarser
    neighbour (``richardson``), filled into ``metrics`` (marked ``estimated``) relative to the
    run's largest magnitude. A run is ``asymptotic`` when the orders observed around it lie in
    [0.5, 4] and, where two can be observed, differ by at most 0.5: only there is the estimate
    trustworthy. A variable that does not change with the step (differences below 1e-12 of its
    magnitude) passes."""
    estimates = richardson(runs, variables, until)
    for label, items in _by_variant(runs).items():
        items = [r for r in items if r.data is not None and r.completed]
        for i, r in enumerate(items):
            est = estimates.get(label, {}).get(r.step)
            orders = [o for j in (i - 1, i) if (o := _pair_orders(items, j, variables)) is not None]
            if not est or not orders:
                r.asymptotic = False
                continue
            settled = all(o[v] is None or 0.5 <= o[v] <= 4.0 for o in orders for v in variables)
            if len(orders) == 2:
                settled = settled and all(None in (orders[0][v], orders[1][v]) or
                                          abs(orders[0][v] - orders[1][v]) <= 0.5 for v in variables)
            r.asymptotic = settled
            for v in variables:
                scale = float(np.max(np.abs(r.data[v]))) or 1.0
                r.metrics[v] = {"max": est[v], "relative": est[v] / scale, "scale": scale, "estimated": True}


def _pair_orders(items, j, variables):
    """{variable: order} observed from the differences (items[j-1], items[j]) and (items[j],
    items[j+1]); None for a variable that does not change with the step; None if j has no
    two neighbours."""
    if j < 1 or j + 1 >= len(items):
        return None
    a, b, c = items[j - 1], items[j], items[j + 1]
    out = {}
    for v in variables:
        d1 = float(np.max(np.abs(_on_grid(a.data, b.data["time"], v) - b.data[v])))
        d2 = float(np.max(np.abs(_on_grid(b.data, c.data["time"], v) - c.data[v])))
        scale = float(np.max(np.abs(c.data[v]))) or 1.0
        out[v] = None if max(d1, d2) <= 1e-12 * scale else _order(d1, d2, a.step, b.step)
        if out[v] is not None and not math.isfinite(out[v]):
            out[v] = -1.0                               # one difference vanished: not settled
    return out


def _on_grid(data, times, column):
    return np.interp(times, data["time"], data[column])


def evaluate(runs: list, reference: np.ndarray, variables: list, energy_tree: object = None, blowup: float = 10.0,
             until: float | None = None, held: Callable[[np.ndarray], float | None] | None = None) -> None:
    """Fill each run's metrics against ``reference`` (structured array with ``time``) over
    t ≤ ``until``, its energy drift (absolute, and relative to the energy the run holds and
    receives, ``held(data)`` [J]: results.energy.energy_held; none when it is None or 0) and its
    stability flag. A run is unstable if it failed, produced non-finite values or an error
    above ``blowup`` times the variable's reference magnitude (over the whole run)."""
    for r in runs:
        if r.data is None or len(r.data) < 2:
            r.unstable = True
            continue
        t = r.data["time"]
        window = t <= until + 1e-12 if until is not None else np.ones(len(t), bool)
        finite = all(np.all(np.isfinite(r.data[v])) for v in variables)
        diverged = False
        for v in variables:
            if reference is not None:
                ref = _on_grid(reference, t, v)
                scale = float(np.max(np.abs(reference[v]))) or 1.0
                diff = r.data[v] - ref
                diverged = diverged or float(np.max(np.abs(diff))) > blowup * scale
                diff = diff[window]
                r.metrics[v] = {"max": float(np.max(np.abs(diff))), "rms": float(np.sqrt(np.mean(diff**2))),
                                "relative": float(np.max(np.abs(diff)) / scale), "scale": scale}
        if energy_tree is not None:
            r.energy_drift = float(np.max(np.abs(energy_error(energy_tree, r.data)[window])))
            holds = held(r.data[window]) if held is not None else None
            if holds:
                r.energy_relative = r.energy_drift / holds
        r.unstable = (not r.completed) or (not finite) or diverged


def observed_orders(runs: dict, variables: list) -> dict:
    """{label: {step: {variable: order}}}: log(e(h)/e(h')) / log(h/h') between neighbours."""
    out = {}
    for label, items in _by_variant(runs).items():
        items = [r for r in items if r.metrics and not r.unstable]
        orders = {}
        for a, b in zip(items, items[1:]):
            orders[b.step] = {v: _order(a.metrics[v]["max"], b.metrics[v]["max"], a.step, b.step)
                              for v in variables if v in a.metrics}
        out[label] = orders
    return out


def _order(e1, e2, h1, h2):
    if not (e1 > 0 and e2 > 0):
        return float("nan")
    return math.log(e1 / e2) / math.log(h1 / h2)


def richardson(runs: dict, variables: list, until: float | None = None) -> dict:
    """{label: {step: {variable: estimated max error}}} from neighbouring steps only: the
    difference of the runs at 2h and h, divided by 2^p − 1 with p the order observed between
    the nearest pair of such differences (1 when it cannot be observed)."""
    out = {}
    for label, items in _by_variant(runs).items():
        items = [r for r in items if r.data is not None and r.completed]
        est = {}
        diffs = []
        for a, b in zip(items, items[1:]):
            t = a.data["time"]
            window = t <= until + 1e-12 if until is not None else np.ones(len(t), bool)
            diffs.append((b.step, {v: float(np.max(np.abs(a.data[v] - _on_grid(b.data, t, v))[window]))
                                   for v in variables}))
        for i, (step, d) in enumerate(diffs):
            est[step] = {}
            j = i if i > 0 else i + 1                     # order from the nearest pair of differences
            for v in variables:
                p = (_order(diffs[j - 1][1][v], diffs[j][1][v], diffs[j - 1][0], diffs[j][0])
                     if j < len(diffs) else float("nan"))
                p = p if math.isfinite(p) and p > 0.3 else 1.0
                est[step][v] = d[v] / (2 ** p - 1)
        out[label] = est
    return out


def _by_variant(runs):
    groups = {}
    for r in sorted(runs, key=lambda r: (r.variant.label, -r.step)):
        groups.setdefault(r.variant.label, []).append(r)
    return groups


def recommend(runs: dict, variables: list, tolerance: float) -> tuple:
    """For each variant the largest step whose every compared variable has a max error at most
    ``tolerance`` × its reference magnitude, whose relative energy drift (when known) is within
    the tolerance too, stable and completed, and below which no step of the ladder is unstable
    (a scheme that breaks when the step is refined is not recommended); and the cheapest."""
    per_variant = {}
    for label, items in _by_variant(runs).items():
        ok = [r for r in items if not r.unstable and r.metrics and r.asymptotic
              and all(r.metrics[v]["relative"] * (ESTIMATE_SAFETY if r.metrics[v].get("estimated") else 1.0)
                      <= tolerance for v in variables)
              and not r.energy_relative > tolerance
              and not any(q.unstable for q in items if q.step < r.step)]   # refining must not break it
        per_variant[label] = max(ok, key=lambda r: r.step) if ok else None
    candidates = [r for r in per_variant.values() if r is not None]
    cheapest = min(candidates, key=lambda r: r.wall_time) if candidates else None
    return per_variant, cheapest
