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

import numpy as np

from .errors import ScenarioError
from .execution import run
from .results import atomic_write, strict_json
from .runner import JobFailed, run_jobs
from .scenario import ALGORITHMS, load_scenario

DEFAULT_LADDER = (0.04, 0.02, 0.01, 0.005, 0.0025, 0.00125, 0.000625)


@dataclass(frozen=True)
class Variant:
    algorithm: str
    extrapolation: int = 0

    @property
    def label(self):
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


def check_study(steps, variants, tolerance, scenario):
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
        if v.extrapolation not in (0, 1, 2):
            problems.append(f"--extrapolation: {v.extrapolation!r} must be 0, 1 or 2")
        if v.algorithm in ("iterative", "adaptive"):
            lacking = [n for n, f in scenario.fmus.items()
                       if f.model is not None and not f.model.coSimulation.canGetAndSetFMUstate]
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


def run_ladder(path, steps, variants, stop=None, settings=None, processes=2, extra_jobs=(), progress=None,
               dask=None):
    """Run every (variant, step); ``extra_jobs`` are (key, callable, args) run by the same runner
    (e.g. a reference solver). Returns (ladder runs, {key: extra result}, wall time [s])."""
    jobs = [(("extra", key), fn, args) for key, fn, args in extra_jobs]
    jobs += [(("run", (v, h)), _one_run, (str(path), h, v, stop, settings)) for v in variants for h in steps]
    started = time.perf_counter()
    results = run_jobs(jobs, processes=processes, dask=dask,
                       progress=(lambda done, total, key: progress(done, total, *key)) if progress else None)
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


def _on_grid(data, times, column):
    return np.interp(times, data["time"], data[column])


def evaluate(runs, reference, variables, energy_tree=None, blowup=10.0, until=None, energy_scale_tree=None):
    """Fill each run's metrics against ``reference`` (structured array with ``time``) over
    t ≤ ``until``, its energy drift (absolute, and relative to max |energy_scale|) and its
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
            energy = np.asarray(energy_tree.evaluate(lambda c: r.data[c]), float)[window]
            r.energy_drift = float(np.max(np.abs(energy - energy[0])))
            if energy_scale_tree is not None:
                scale = np.asarray(energy_scale_tree.evaluate(lambda c: r.data[c]), float)[window]
                r.energy_relative = r.energy_drift / (float(np.max(np.abs(scale))) or 1.0)
        r.unstable = (not r.completed) or (not finite) or diverged


def observed_orders(runs, variables):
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


def richardson(runs, variables, until=None):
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


def recommend(runs, variables, tolerance):
    """For each variant the largest step whose every compared variable has a max error at most
    ``tolerance`` × its reference magnitude, whose relative energy drift (when known) is within
    the tolerance too, stable and completed, and below which no step of the ladder is unstable
    (a scheme that breaks when the step is refined is not recommended); and the cheapest."""
    per_variant = {}
    for label, items in _by_variant(runs).items():
        ok = [r for r in items if not r.unstable and r.metrics
              and all(r.metrics[v]["relative"] <= tolerance for v in variables)
              and not r.energy_relative > tolerance
              and not any(q.unstable for q in items if q.step < r.step)]   # refining must not break it
        per_variant[label] = max(ok, key=lambda r: r.step) if ok else None
    candidates = [r for r in per_variant.values() if r is not None]
    cheapest = min(candidates, key=lambda r: r.wall_time) if candidates else None
    return per_variant, cheapest


def study_report(scenario, runs, variables, tolerance, reference_info, wall_time, serial_time, folder, until=None):
    """Write study.json, study.md and study.png into ``folder``; returns the JSON dict."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    orders = observed_orders(runs, variables)
    estimates = richardson(runs, variables, until)
    per_variant, cheapest = recommend(runs, variables, tolerance)
    table = []
    for r in sorted(runs, key=lambda r: (r.variant.label, -r.step)):
        table.append({"algorithm": r.variant.algorithm, "extrapolation": r.variant.extrapolation, "step": r.step,
                      "completed": r.completed, "unstable": r.unstable, "error": r.error,
                      "wall_time_s": r.wall_time, "stepping_time_s": r.stepping_time, "iterations": r.iterations,
                      "rejected_steps": r.rejected, "energy_drift_J": r.energy_drift,
                      "energy_drift_relative": r.energy_relative, "metrics": r.metrics,
                      "long_run": r.long_run,
                      "observed_order": orders.get(r.variant.label, {}).get(r.step, {}),
                      "richardson_error": estimates.get(r.variant.label, {}).get(r.step, {})})
    result = {
        "scenario": scenario.name, "source": str(scenario.source), "tolerance": tolerance,
        "tolerance_meaning": "max |y - y_ref| <= tol * max |y_ref| for every compared variable",
        "variables": variables, "until": until, "reference": reference_info, "runs": table,
        "recommended": {label: (None if r is None else {"step": r.step, "wall_time_s": r.wall_time,
                                                        "energy_drift_J": r.energy_drift,
                                                        "energy_drift_relative": r.energy_relative})
                        for label, r in per_variant.items()},
        "cheapest": None if cheapest is None else {"variant": cheapest.variant.label, "step": cheapest.step,
                                                  "wall_time_s": cheapest.wall_time},
        "wall_time_parallel_s": wall_time, "wall_time_serial_sum_s": serial_time,
    }
    atomic_write(folder / "study.json", strict_json(result))
    atomic_write(folder / "study.md", _markdown(result))
    _plot(runs, variables, folder / "study.png", tolerance)
    return result


def _markdown(result):
    lines = [f"# Step-size study: {result['scenario']}", "",
             f"Tolerance: {result['tolerance']:g} ({result['tolerance_meaning']}"
             + (f", over t ≤ {result['until']:g} s" if result.get("until") is not None else "") + ").",
             f"Reference: {result['reference'].get('description', 'none')}"
             + (f" at h = {result['reference']['step']:g} s" if result['reference'].get('step') else ""), ""]
    own = result["reference"].get("own_error")
    if own:
        lines += ["Reference's own error, max |ref(2h) − ref(h)|: "
                  + ", ".join(f"{v} {e:.2e}" for v, e in own.items()), ""]
    head = "| algorithm | step [s] | status | wall [s] | energy drift [J] (relative) | " + \
           " | ".join(f"{v} rel. err / order" for v in result["variables"]) + " |"
    lines += [head, "|" + "---|" * (5 + len(result["variables"]))]
    for r in result["runs"]:
        status = "unstable" if r["unstable"] else ("ok" if r["completed"] else "failed")
        long = r.get("long_run")
        if long is not None and long["verdict"] == "unstable":
            rate = long.get("growth_rate")
            status = (f"unstable over {long['horizon']:g} s" + (f" (growth {rate:.2g}/s)" if rate else "")
                      + (f", stopped at {long['end']:.4g} s" if not long["completed"] else ""))
        elif long is not None:
            status += f", stable over {long['horizon']:g} s (ΔE {long['energy_end']:.3g} J)"
        cells = []
        for v in result["variables"]:
            m = r["metrics"].get(v)
            order = r["observed_order"].get(v)
            cells.append("–" if m is None else f"{m['relative']:.2e}" + (f" / {order:.2f}" if order is not None
                                                                      and math.isfinite(order) else ""))
        drift, rel = r["energy_drift_J"], r["energy_drift_relative"]
        drift_text = "–" if drift is None or not math.isfinite(drift) else f"{drift:.3g}"
        if rel is not None and math.isfinite(rel):
            drift_text += f" ({rel:.1e})"
        lines.append(f"| {r['algorithm']} p={r['extrapolation']} | {r['step']:g} | {status} | {r['wall_time_s']:.2f} | "
                     f"{drift_text} | " + " | ".join(cells) + " |")
    lines += ["", "## Recommendation", ""]
    unstable = {f"{r['algorithm']} (p={r['extrapolation']})" if r["algorithm"] != "adaptive" else "adaptive"
                for r in result["runs"] if r["unstable"]}
    for label, rec in result["recommended"].items():
        reason = ("no step: it is unstable at some step of the ladder and so not robust to refining"
                  if label in unstable else "no step of the ladder meets the tolerance")
        lines.append(f"- {label}: " + (reason if rec is None else
                                       f"largest step meeting the tolerance: **{rec['step']:g} s** "
                                       f"(wall time {rec['wall_time_s']:.2f} s)"))
    if result["cheapest"]:
        c = result["cheapest"]
        lines.append(f"\nCheapest way to meet it: **{c['variant']} at {c['step']:g} s** ({c['wall_time_s']:.2f} s).")
    lines.append(f"\nWall time: {result['wall_time_parallel_s']:.1f} s in parallel processes, including the "
                 f"reference solve; the ladder's runs alone sum to {result['wall_time_serial_sum_s']:.1f} s.")
    return "\n".join(lines) + "\n"


def _plot(runs, variables, path, tolerance):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    for label, items in _by_variant(runs).items():
        good = [r for r in items if r.metrics and not r.unstable]
        if good:
            worst = [max(r.metrics[v]["relative"] for v in variables) for r in good]
            ax1.loglog([r.step for r in good], worst, "o-", label=label)
        finished = [r for r in items if math.isfinite(r.wall_time)]
        ax2.loglog([r.step for r in finished], [r.wall_time for r in finished], "s-", label=label)
    ax1.axhline(tolerance, color="k", lw=0.8, ls="--", label="tolerance")
    ax1.set_xlabel("communication step [s]")
    ax1.set_ylabel("largest relative error over the compared variables")
    ax2.set_xlabel("communication step [s]")
    ax2.set_ylabel("wall time [s]")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
