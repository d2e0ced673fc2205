"""Writing a scenario's results: CSV per run, derived columns, JSON summary, PNG plots.

Files are written to a temporary name and renamed, so no half-written file ever exists under
its final name; an incomplete run's CSV is named ``*.incomplete.csv``. A result folder is
never overwritten silently: ``output_folder`` picks a fresh one or refuses.
"""
import json
import os
from pathlib import Path

import numpy as np

from .errors import CosimError
from .scenario import BASE_RUN


def output_folder(scenario_name, out=None, overwrite=False, root="results"):
    """The folder for a run's results: ``out`` (refused if it holds files, unless
    ``overwrite``), else results/NAME, results/NAME-2, ... whichever is free first. It is
    created and checked writable here, before anything runs."""
    if out is not None:
        out = Path(out)
        if out.is_dir() and any(out.iterdir()) and not overwrite:
            raise CosimError(f"{out} already holds results; choose another --out or pass --overwrite")
        return _writable(out)
    base = Path(root) / scenario_name
    candidate, n = base, 1
    while candidate.is_dir() and any(candidate.iterdir()):
        n += 1
        candidate = base.with_name(f"{base.name}-{n}")
    return _writable(candidate)


def _writable(folder):
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / ".write-test.tmp"
        probe.write_text("")
        probe.unlink()
    except OSError as error:
        reason = error.strerror or type(error).__name__
        raise CosimError(f"cannot write results to {folder}: {reason}; choose another --out") from None
    return folder


def strict_json(value, indent=1):
    """JSON text of ``value`` with every non-finite number as null (strict JSON has no NaN);
    numpy scalars and arrays become numbers and lists."""
    def clean(v):
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple, np.ndarray)):
            return [clean(x) for x in v]
        if isinstance(v, (bool, np.bool_)):
            return bool(v)
        if isinstance(v, (int, np.integer)):
            return int(v)
        if isinstance(v, (float, np.floating)):
            return float(v) if np.isfinite(v) else None
        return v
    return json.dumps(clean(value), indent=indent, allow_nan=False, default=str)


def _atomic_write(path, text):
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def csv_name(run, completed):
    stem = "results" if run == BASE_RUN else f"results-{run}"
    return f"{stem}.csv" if completed else f"{stem}.incomplete.csv"


def to_csv(data, units):
    """CSV text with a header 'name [unit]' per column."""
    header = ",".join(f"{n} [{units.get(n, '')}]" if units.get(n) else n for n in data.dtype.names)
    body = np.column_stack([data[n] for n in data.dtype.names]) if len(data) else np.zeros((0, len(data.dtype.names)))
    lines = [header] + [",".join(f"{v:.17g}" for v in row) for row in body]
    return "\n".join(lines) + "\n"


def read_csv(path):
    """Read a CSV written by ``to_csv`` into a structured array (units dropped)."""
    with open(path, encoding="utf-8") as f:
        names = [h.split(" [")[0] for h in f.readline().strip().split(",")]
    values = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return np.rec.fromarrays(values.T, names=names)


def _runs_of(expression):
    return {column.rpartition(":")[0] or BASE_RUN for column in expression.columns}


def derived_columns(scenario, results):
    """Derived columns on the base run's time grid (runs must share it); a column whose runs
    did not all run (a failure stopped them) is left out."""
    usable = [d for d in scenario.derived if _runs_of(d.tree) <= set(results)]
    if not usable or BASE_RUN not in results:
        return {}
    n = min(len(r.data) for r in results.values())
    if n == 0:                              # a run that failed before its first row
        return {}

    def lookup(column):
        run, _, name = column.rpartition(":")
        return results[run or BASE_RUN].data[name][:n]

    out = {"time": results[BASE_RUN].data["time"][:n]}
    for d in usable:
        out[d.name] = np.asarray(d.tree.evaluate(lookup), float) * np.ones(n)
    return out


def write_results(scenario, results, folder, plots=True):
    """Write every run's CSV, derived.csv, summary.json and (optionally) the PNG plots."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for run, result in results.items():
        _atomic_write(folder / csv_name(run, result.completed), to_csv(result.data, result.units))
    derived = derived_columns(scenario, results)
    if derived:
        names = list(derived)
        array = np.rec.fromarrays([derived[k] for k in names], names=names)
        units = {d.name: d.unit for d in scenario.derived} | {"time": "s"}
        _atomic_write(folder / "derived.csv", to_csv(array, units))
    figures = []
    if plots:
        from .plotting import plot_figures, plot_recorded
        figures = plot_recorded(scenario, results, folder) + plot_figures(scenario, results, derived, folder)
    summary = {"scenario": scenario.name, "source": str(scenario.source), "description": scenario.description,
               "completed": all(r.completed for r in results.values()),
               "runs": {run: r.summary() for run, r in results.items()},
               "files": sorted(p.name for p in folder.iterdir() if not p.name.endswith(".tmp")) + ["summary.json"],
               "figures": [Path(f).name for f in figures]}
    _atomic_write(folder / "summary.json", strict_json(summary, indent=2))
    return summary
