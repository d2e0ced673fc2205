"""Long-run stability of coupling schemes: does a scheme's energy balance grow faster than linearly?

A study file names a scenario with an energy ([validation] energy, e.g. E − W_drive − W_buffer),
the cases (settings applied to it), the schemes (algorithm and extrapolation) and the steps,
and a horizon. Every (case, scheme, step) runs to the horizon in its own process; its energy
balance error e(t) = |E(t) − E(0)| decides by its growth rate (``growth_rate``): the rate λ at
which e's envelope grows faster than linear drift over the run's second half, with the fit's
standard error σ.

- ``unstable``: the run failed before the horizon, or λ > GROWTH_FLOOR and λ > 3σ (growth
  beyond linear drift, measured, not a ratio of two instants) with the energy the run created
  (the error's positive part: an instability creates energy, dissipation only removes it)
  growing too and the envelope's rises growing as well (``_accelerating``: not a drift with an
  offset), or the energy it created grew steadily more than BURST times beyond linear drift
  within a quarter of the run after the first
  (the error and its positive part both: a divergence that saturated before the second half, a
  payload thrown about on a slack rope), or it created and kept (over a fortieth of the run)
  more than KEPT of the energy the system holds ([validation] energy_held, from the
  parameters, plus the largest |energy_scale|, e.g. the drive's work): a divergence that
  saturated early, whatever the shape of its error;
- ``stable``: it completed without such growth. Its margin is the shortest time in which the
  error could double beyond its linear trend at the fit's upper bound λ + 3σ (none: no growth
  beyond linear within the fit's error).

The largest stable step of each scheme and case is the report's answer (docs/stability.md).
"""
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
from scipy.ndimage import minimum_filter1d

from cosim_master.errors import ScenarioError
from cosim_master.results.energy import energy_error, energy_held
from cosim_master.results.folder import atomic_write, strict_json
from cosim_master.results.report import markdown_html, write_study_report
from cosim_master.studies.runner import JobFailed, JobsInterrupted, run_jobs
from cosim_master.scenario.model import BASE_RUN
from cosim_master.scenario.reader import load_scenario
from cosim_master.studies.validation import Variant

GROWTH_FLOOR = 1e-4     # 1/s: slower growth (an e-folding in more than 10⁴ s, about 3 h) counts as drift
WINDOWS = 40            # envelope samples over a run
BURST = 3.0             # growth beyond linear drift within a quarter of a run that counts as divergence
KEPT = 0.1              # energy created and kept, as a fraction of the energy held, that counts as divergence


def scheme_label(scheme: Variant) -> str:
    """A scheme (a validation Variant: algorithm and extrapolation) as the report names it."""
    return f"{scheme.algorithm} p={scheme.extrapolation}"


@dataclass
class Study:
    scenario: Path
    horizon: float
    steps: list
    schemes: list
    cases: dict = field(default_factory=dict)      # name → {"instance.variable": value}


def load_study(path: Path | str) -> "Study":
    """Read a study file; raises ScenarioError naming the file, key and value of every problem."""
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ScenarioError(["study file not found"], path) from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise ScenarioError([f"not valid TOML: {error}"], path) from None
    problems = []
    scenario = raw.get("scenario")
    if not isinstance(scenario, str) or not (path.parent / scenario).is_file():
        problems.append(f"scenario = {scenario!r}: expected the path of a scenario file, relative to this one")
    horizon = raw.get("horizon")
    if not isinstance(horizon, (int, float)) or not horizon > 0:
        problems.append(f"horizon = {horizon!r}: expected a time > 0 [s]")
    steps = raw.get("steps")
    if not isinstance(steps, list) or not steps or not all(isinstance(h, (int, float)) and h > 0 for h in steps):
        problems.append(f"steps = {steps!r}: expected a list of steps > 0 [s]")
    schemes = []
    for i, item in enumerate(raw.get("schemes", [])):
        if not isinstance(item, dict) or not isinstance(item.get("algorithm"), str) or \
                not isinstance(item.get("extrapolation", 0), int) or set(item) - {"algorithm", "extrapolation"}:
            problems.append(f"schemes[{i}] = {item!r}: expected {{ algorithm = NAME, extrapolation = ORDER }}")
        else:
            schemes.append(Variant(item["algorithm"], item.get("extrapolation", 0)))
    if not schemes:
        problems.append("schemes: at least one { algorithm = NAME } is required")
    cases = raw.get("cases", {})
    if not isinstance(cases, dict) or not cases or not all(isinstance(v, dict) for v in cases.values()):
        problems.append(f"cases = {cases!r}: expected tables of settings, e.g. [cases.stiff] \"unit.k\" = 1e6")
    unknown = set(raw) - {"scenario", "horizon", "steps", "schemes", "cases"}
    if unknown:
        problems.append(f"unknown key(s) {', '.join(sorted(unknown))}")
    if problems:
        raise ScenarioError(problems, path)
    study = Study((path.parent / scenario).resolve(), float(horizon), [float(h) for h in steps], schemes,
                  {name: dict(values) for name, values in cases.items()})
    for case, settings in study.cases.items():            # every setting checked before anything runs
        for scheme in study.schemes:
            try:
                checked = load_scenario(study.scenario, settings=settings, stop=study.horizon, step=study.steps[0],
                                        algorithm=scheme.algorithm, extrapolation=scheme.extrapolation,
                                        check_limits=False)
            except ScenarioError as error:
                raise ScenarioError([f"cases.{case}, {scheme_label(scheme)}: {p}" for p in error.problems], path) from None
            if not checked.validation.energy:
                raise ScenarioError([f"scenario {study.scenario}: [validation] energy is required"], path)
    return study


def growth_rate(times: np.ndarray, error: np.ndarray, window: tuple = (0.5, 1.0)) -> tuple:
    """(λ, σ) [1/s]: the rate at which the error's envelope grows faster than linearly over the
    ``window`` (fractions of the run; default its second half), and its standard error. The
    envelope E_k is the largest |e| up to t_k at WINDOWS equal times; λ is the least-squares
    slope of ln(E_k / t_k) against t_k. Linear drift gives λ = 0, a bounded error λ < 0 (about
    −1/t), an error growing as e^{μt} λ → μ − 1/t. (nan, nan) for fewer than four samples in
    the window."""
    times = np.asarray(times, float)
    if len(times) < 8 or not times[-1] > times[0]:
        return math.nan, math.nan
    grid, envelope, inside = _envelope(times, error, window)
    if inside.sum() < 4 or envelope[inside][0] <= 1e-300:
        return (0.0, 0.0) if inside.sum() >= 4 else (math.nan, math.nan)
    return _slope(grid[inside], np.log(envelope[inside] / (grid[inside] - times[0])))


def _envelope(times: np.ndarray, error: np.ndarray, window: tuple) -> tuple:
    """(grid, envelope, inside): the largest |e| up to each of WINDOWS equal times, and which of
    those times lie in ``window`` (fractions of the run)."""
    grid = np.linspace(times[0], times[-1], WINDOWS + 1)[1:]
    envelope = np.maximum.accumulate(np.abs(np.asarray(error, float)))[np.searchsorted(times, grid, side="right") - 1]
    span = times[-1] - times[0]
    inside = (grid >= times[0] + window[0] * span - 1e-9 * span) & (grid <= times[0] + window[1] * span + 1e-9 * span)
    return grid, envelope, inside


def _slope(x: np.ndarray, y: np.ndarray) -> tuple:
    """(slope, its standard error) of the least-squares line through (x, y)."""
    (slope, _), residuals, *_ = np.polyfit(x, y, 1, full=True)
    spread = math.sqrt(float(residuals[0]) / (len(x) - 2)) if len(residuals) else 0.0
    return float(slope), spread / math.sqrt(float(np.sum((x - x.mean()) ** 2)))


def _accelerating(times: np.ndarray, error: np.ndarray, window: tuple = (0.5, 1.0)) -> bool:
    """Whether the error's envelope rises ever faster over ``window``: its rises between
    consecutive envelope samples, where it rose, grow (``_growing`` of the slope of their log).
    Linear drift rises evenly whatever its offset, while ``growth_rate`` sees growth in a drift
    that began as a small loss and crossed zero (E/t still climbing towards the drift's slope:
    1230 kg on 1.32 m of 7.7e7 N/m, Gauss–Seidel at 1.25 ms, from −0.006 J to +0.022 J over
    1000 s, λ = 5.3e-4 /s); a bounded error stops rising (fewer than four rises: no)."""
    times = np.asarray(times, float)
    if len(times) < 8 or not times[-1] > times[0]:
        return False
    grid, envelope, inside = _envelope(times, error, window)
    rise = np.diff(envelope[inside])
    rose = rise > 1e-12 * max(float(envelope[inside][-1]), 1e-300)
    if rose.sum() < 4:
        return False
    return _growing(*_slope(grid[inside][1:][rose], np.log(rise[rose])))


def _growing(rate: float, sigma: float) -> bool:
    """Whether a fitted growth rate λ ± σ is growth beyond linear drift: λ > GROWTH_FLOOR and λ > 3σ."""
    return math.isfinite(rate) and rate > GROWTH_FLOOR and rate > 3.0 * sigma


def _burst(times: np.ndarray, error: np.ndarray) -> bool:
    """Whether, within one of the run's last three quarters, both the error's envelope and the
    envelope of the energy the run created (the error's positive part: a coupling instability
    creates energy, dissipation only removes it) grew (``_growing``) more than BURST times
    beyond linear drift."""
    for start in (0.25, 0.5, 0.75):
        window = (start, start + 0.25)
        if all(_growing(rate, sigma) and rate * 0.25 * (times[-1] - times[0]) > math.log(BURST)
               for rate, sigma in (growth_rate(times, e, window) for e in (error, np.maximum(error, 0.0)))):
            return True
    return False


def _creating(times: np.ndarray, error: np.ndarray) -> bool:
    """Whether the energy the run created (the positive part of the signed error) grew beyond
    linear drift over the second half (``_growing``), or rose there from none: an error whose
    envelope grows only as a loss deepens is dissipation (the slack re-tensioning of a heavy
    payload, the master's extrapolation), not an instability."""
    created = np.maximum(error, 0.0)
    before = created[times <= times[0] + 0.5 * (times[-1] - times[0])]
    if created.max() > 0.0 and (len(before) == 0 or before.max() <= 0.0):
        return True
    return _growing(*growth_rate(times, created))


def _kept(error: np.ndarray) -> float:
    """The energy a run created and kept [J]: the largest least error within any WINDOWS-th of its
    samples (≥ 0). A stiff rope's exchange puts single-sample spikes of either sign into the
    balance (the cable's strain sampled against the girder point of the other unit, 1.8e3 J for
    5000 kg on 1e8 N/m); a divergence keeps what it created."""
    if not len(error):
        return 0.0
    return max(float(minimum_filter1d(error, max(1, len(error) // WINDOWS)).max()), 0.0)


def _overrun(kept: float, held: float | None) -> bool:
    """Whether a run kept more than KEPT of the energy ``held`` [J] (None or 0: not known)."""
    return held is not None and held > 0.0 and kept > KEPT * held


def classify(times: np.ndarray, error: np.ndarray, horizon: float, completed: bool,
             held: float | None = None) -> dict:
    """The verdict on a (signed) energy error series: {"verdict", "energy_half" (largest |e| up to T/2),
    "energy_end" (up to the end), "energy_kept" (created and kept, ``_kept``), "energy_held" (``held``, the
    energy the system holds and receives [J]; None: not known), "growth_rate" λ and "growth_error"
    σ [1/s] (``growth_rate``), "doubling" [s]: the margin of a stable run, the shortest time in
    which its error could double beyond linear drift at λ + 3σ (None: no growth beyond linear
    drift within the fit's error), "uncounted_growth": why a λ beyond linear drift did not count,
    "a loss" (no energy created, ``_creating``) or "even rises" (a drift with an offset,
    ``_accelerating``), else None}."""
    times, signed = np.asarray(times, float), np.asarray(error, float)
    error = np.abs(signed)
    end = times[-1] if len(times) else 0.0
    half = float(error[times <= 0.5 * end + 1e-9].max()) if len(times) else math.nan
    last = float(error.max()) if len(error) else math.nan
    kept = _kept(signed)
    rate, sigma = growth_rate(times, error)
    beyond = _growing(rate, sigma)
    creating = beyond and _creating(times, signed)
    accelerating = creating and _accelerating(times, signed)
    growing = accelerating or _burst(times, signed) or _overrun(kept, held)
    stable = completed and end >= horizon - 1e-9 and not growing
    upper = rate + 3.0 * sigma if math.isfinite(rate) else math.nan
    uncounted = None if not beyond or accelerating else ("even rises" if creating else "a loss")
    return {"verdict": "stable" if stable else "unstable", "energy_half": half, "energy_end": last,
            "energy_kept": kept, "energy_held": held, "uncounted_growth": uncounted,
            "growth_rate": None if not math.isfinite(rate) else rate,
            "growth_error": None if not math.isfinite(sigma) else sigma,
            "doubling": math.log(2.0) / upper if stable and upper > GROWTH_FLOOR else None}


def long_run(scenario: Path | str, settings: dict, scheme: Variant, step: float, horizon: float) -> dict:
    """Worker: one run of ``scenario`` (a path) to ``horizon`` with ``scheme`` at ``step``; returns
    its verdict (``classify``) and the energy balance error every 0.1 % of the horizon."""
    from cosim_master.running.execution import run
    sc = load_scenario(scenario, settings=settings, stop=horizon, step=step, algorithm=scheme.algorithm,
                       extrapolation=scheme.extrapolation, check_limits=False)
    result = run(sc, BASE_RUN)
    data = result.data
    error = energy_error(sc.validation.energy_tree, data)
    times = np.asarray(data["time"]) if len(data) else np.zeros(0)
    stride = max(1, len(times) // 1000)
    verdict = classify(times, error, horizon, result.completed, energy_held(sc, data))
    return {**verdict, "completed": result.completed,
            "end": float(times[-1]) if len(times) else 0.0, "error": result.error,
            "wall_s": result.stepping_time,
            "series": [times[::stride].tolist(), error[::stride].tolist()]}


def run_study(study: "Study", processes: int = 2, progress: Callable | None = None) -> list:
    """Every (case, scheme, step) of ``study``; returns the rows, in study order."""
    keys = [(case, scheme_label(scheme), step) for case in study.cases for scheme in study.schemes for step in study.steps]
    schemes = {scheme_label(s): s for s in study.schemes}
    jobs = [(key, long_run, (str(study.scenario), study.cases[key[0]], schemes[key[1]], key[2], study.horizon))
            for key in keys]
    try:
        results = run_jobs(jobs, processes=processes, progress=progress)
    except JobsInterrupted as stopped:          # the finished runs kept as rows, for a partial report
        stopped.rows = [_row(key, stopped.results[key]) for key in keys if key in stopped.results]
        raise
    return [_row(key, results[key]) for key in keys]


def _row(key, r):
    if isinstance(r, JobFailed):
        r = {"verdict": "unstable", "completed": False, "error": str(r.error), "series": [[], []]}
    return {"case": key[0], "scheme": key[1], "step": key[2], **r}


def largest_stable_steps(rows: list) -> dict:
    """{(case, scheme): largest step whose run, and every smaller step's, is stable (or None)}."""
    out = {}
    for case, scheme in dict.fromkeys((r["case"], r["scheme"]) for r in rows):
        mine = sorted((r for r in rows if r["case"] == case and r["scheme"] == scheme), key=lambda r: r["step"])
        best = None
        for r in mine:
            if r["verdict"] != "stable":
                break
            best = r["step"]
        out[(case, scheme)] = best
    return out


def growth_cell(r: dict) -> str:
    """A row's growth rate λ ± σ [1/s] as the reports print it ('' without one)."""
    rate, sigma = r.get("growth_rate"), r.get("growth_error")
    return "" if rate is None else f"{rate:.2g} ± {sigma or 0.0:.1g}"


def margin_cell(r: dict) -> str:
    """A stable row's margin as the reports print it: "no growth" (beyond linear drift, within
    the fit's error), or the doubling time."""
    if r.get("verdict") != "stable":
        return ""
    doubling = r.get("doubling")
    return "no growth" if doubling is None else f"doubles in ≥ {doubling:.3g} s"


def write_report(study: "Study", rows: list, out: Path, interrupted: bool = False) -> Path:
    """stability.json (strict JSON), stability.md and energy.png into ``out`` (``interrupted``:
    ``rows`` are the runs that finished before Ctrl-C or SIGTERM)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)

    atomic_write(out / "stability.json", strict_json({"horizon": study.horizon, "interrupted": interrupted,
                                                      "rows": rows}, indent=None))
    best = largest_stable_steps(rows)
    md = [f"Horizon {study.horizon:g} s; energy balance error |E − E0| up to T/2 and T; growth λ ± σ: the rate "
          f"at which the error's envelope grows faster than linearly over the second half; unstable: failed, or "
          f"λ > {GROWTH_FLOOR:g}/s and λ > 3σ with the energy the run created (the error's positive part) growing "
          f"too and the error's rises growing as well, or the error and the energy created both grew steadily "
          f"more than {BURST:g} times beyond linear drift within a later quarter of the run, or the run created and kept more than {KEPT:.0%} of the "
          f"energy the system holds and receives ([validation] energy_held and energy_scale); margin: the "
          f"shortest time the error of a stable run could take to double beyond linear drift (λ + 3σ).", "",
          "| case | scheme | step [ms] | verdict | e(T/2) [J] | e(T) [J] | growth λ ± σ [1/s] | margin | note |",
          "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        note = "" if r.get("completed") else f"stopped at {r.get('end', 0):.4g} s"
        if r["verdict"] == "stable" and r.get("uncounted_growth") == "a loss":
            note = "the error grows as a loss only: no energy created"
        elif r["verdict"] == "stable" and r.get("uncounted_growth") == "even rises":
            note = "a linear drift with an offset: the error's rises are even"
        elif r.get("completed") and _overrun(r.get("energy_kept") or 0.0, r.get("energy_held")):
            note = (f"created and kept {_g(r['energy_kept'])} J, more than {KEPT:.0%} of the "
                    f"{_g(r['energy_held'])} J held")
        md.append(f"| {r['case']} | {r['scheme']} | {r['step'] * 1e3:g} | {r['verdict']} | "
                  f"{_g(r.get('energy_half'))} | {_g(r.get('energy_end'))} | {growth_cell(r)} | "
                  f"{margin_cell(r)} | {note} |")
    md += ["", "Largest stable step (every smaller step of the study stable too):", "",
           "| case | scheme | largest stable step [ms] |", "|---|---|---|"]
    md += [f"| {case} | {scheme} | {'none' if h is None else f'{h * 1e3:g}'} |" for (case, scheme), h in best.items()]
    atomic_write(out / "stability.md", "\n".join(md) + "\n")
    _plot(rows, out / "energy.png")
    verdict = "; ".join(f"{case}, {scheme}: {'no stable step' if h is None else f'{h * 1e3:g} ms'}"
                        for (case, scheme), h in best.items())
    state = f"Interrupted after {len(rows)} runs: " if interrupted else ""
    write_study_report(out, "Stability study", f"{state}Largest stable step: {verdict}.",
                       [(None, markdown_html("\n".join(md)))])
    return out


def _g(v):
    return "" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.3g}"


def _plot(rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    cases = list(dict.fromkeys(r["case"] for r in rows))
    fig, axes = plt.subplots(len(cases), 1, figsize=(8, 2.6 * len(cases)), squeeze=False)
    for ax, case in zip(axes[:, 0], cases):
        for r in rows:
            if r["case"] == case and r["series"][0]:
                ax.semilogy(r["series"][0], np.abs(r["series"][1]) + 1e-6,
                            label=f"{r['scheme']}, {r['step'] * 1e3:g} ms")
        ax.set_title(case)
        ax.set_ylabel("|E − E0| [J]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, ncol=2)
    axes[-1, 0].set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
