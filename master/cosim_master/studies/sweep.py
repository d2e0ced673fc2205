"""Parameter sweeps: the product of value lists, one run folder each, a summary table.

    sweep("scenarios/paper/bang-bang-12m.toml",
          {"unit.m": [800, 1200, 1600], "unit.k": [3, 6, 12]}, "results/sweep")

Each combination runs the scenario's base run in its own process (or on a Dask cluster) and
writes its results into a folder named after the values; the scenario's [[metrics]] are
tabulated in sweep.csv / sweep.md / sweep.json. A failed run is a row marked failed.
"""
import itertools
import math
import re
from pathlib import Path
from typing import Callable

from cosim_master.results.folder import atomic_write, strict_json
from cosim_master.results.report import markdown_html, write_study_report
from cosim_master.studies.runner import JobFailed, JobsInterrupted, run_jobs
from cosim_master.scenario.model import BASE_RUN
from cosim_master.scenario.reader import load_scenario


def _labels(combos: list) -> list:
    """One folder name per combination: "name=value_..." (numbers to 15 digits), characters other
    than letters, digits and . = _ + - replaced; a name that two combinations would still share
    gets the combination's number."""
    def label(settings):
        text = "_".join(f"{k.split('.')[-1]}={v:.15g}" if isinstance(v, (int, float)) and not isinstance(v, bool)
                        else f"{k.split('.')[-1]}={v}" for k, v in settings.items())
        return re.sub(r"[^A-Za-z0-9.=_+-]", "_", text).lstrip(".")[:150] or "run"
    names = [label(c) for c in combos]
    return [f"{n}-{i + 1}" if names.count(n) > 1 else n for i, n in enumerate(names)]


def _sweep_job(path, settings, folder, plots, overwrite):
    """Worker: one combination, streamed into its own locked folder; returns its row."""
    from cosim_master.running.execution import run
    from cosim_master.results.folder import ResultFolder, begin_results, metric_value, write_results
    from cosim_master.results.report import write_run_report
    scenario = load_scenario(path, settings=settings)
    with ResultFolder(folder, overwrite) as place:
        begin_results(scenario, place.path)
        result = run(scenario, BASE_RUN, folder=place.path)
        write_results(scenario, {BASE_RUN: result}, place.path, plots=plots)
        write_run_report(place.path)
    row = {"folder": str(folder), "completed": result.completed, "error": result.error,
           "stepping_s": result.stepping_time}
    for metric in scenario.metrics:
        row[metric.name] = metric_value(metric, result)
    return row


def sweep(path: Path | str, grid: dict, out: Path | str, processes: int = 2, dask: str | None = None,
          plots: bool = False, progress: Callable | None = None, overwrite: bool = False) -> list:
    """Run every combination of ``grid`` ({"instance.variable": [values]}) into folders below
    ``out`` (which the caller has checked and locked; ``overwrite`` lets a run replace an earlier
    run's folder); returns the rows."""
    fixed = {key: values[0] for key, values in grid.items() if len(values) == 1}   # e.g. simulation.step
    scenario = load_scenario(path, settings=fixed)      # validated once, up front
    for key, values in grid.items():                   # every value checked before anything runs
        for value in values:
            load_scenario(path, settings={**fixed, key: value})
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    combos = [dict(zip(grid, values)) for values in itertools.product(*grid.values())]
    labels = _labels(combos)
    jobs = [(i, _sweep_job, (str(path), c, out / labels[i], plots, overwrite)) for i, c in enumerate(combos)]
    try:
        results = run_jobs(jobs, processes=processes, dask=dask, progress=progress)
    except JobsInterrupted as stopped:      # the finished runs tabulated, the others marked
        results = {i: stopped.results.get(i, JobFailed("interrupted before it finished")) for i in range(len(jobs))}
        _write_table(_rows(combos, results, labels, out), list(grid), [m.name for m in scenario.metrics], out,
                     interrupted=True)
        raise
    rows = _rows(combos, results, labels, out)
    metrics = [m.name for m in scenario.metrics]
    _write_table(rows, list(grid), metrics, out)
    return rows


def _rows(combos, results, labels, out):
    rows = []
    for i, settings in enumerate(combos):
        r = results[i]
        if isinstance(r, JobFailed):
            r = {"folder": str(out / labels[i]), "completed": False, "error": str(r.error)}
        rows.append({**settings, **r})
    return rows


def _write_table(rows, keys, metrics, out, interrupted=False):
    columns = keys + metrics + ["completed", "stepping_s", "folder"]

    def cell(v):
        if isinstance(v, float):
            return "" if math.isnan(v) else f"{v:.6g}"
        return "" if v is None else str(v)

    lines = [",".join(columns)] + [",".join(cell(r.get(c)) for c in columns) for r in rows]
    atomic_write(out / "sweep.csv", "\n".join(lines) + "\n")
    md = ["| " + " | ".join(columns[:-1]) + " |", "|" + "---|" * (len(columns) - 1)]
    md += ["| " + " | ".join(cell(r.get(c)) for c in columns[:-1]) + " |" for r in rows]
    failed = [r for r in rows if not r.get("completed")]
    if failed:
        md += ["", "Failed runs:"] + [f"- {r['folder']}: {r.get('error')}" for r in failed]
    atomic_write(out / "sweep.md", "\n".join(md) + "\n")
    atomic_write(out / "sweep.json", strict_json(rows))
    done = sum(1 for r in rows if r.get("completed"))
    state = "Interrupted: " if interrupted else ""
    write_study_report(out, "Parameter sweep", f"{state}{done} of {len(rows)} runs completed; each run's folder has "
                       "its own report.html.", [(None, markdown_html("\n".join(md)))], figures=[])
