"""Writing a scenario's results: CSV per run, derived columns, JSON summary, PNG plots.

A run streams its rows to ``*.incomplete.csv``, renamed to the final name when it completes;
every other file is written to a temporary name and renamed, so no half-written file ever
exists under its final name. A result folder is locked while in use and never overwritten
silently: ``output_folder`` picks a fresh one or refuses.
"""
import fcntl
import json
import os
import resource
import shutil
from pathlib import Path
from typing import Iterator

import numpy as np

from cosim_master.errors import CosimError
from cosim_master.interrupts import InterruptFlag
from cosim_master.results.energy import balance
from cosim_master.results.recording import CsvStream, Thinned, header, read_chunks, space_problem
from cosim_master.results.run_result import RunResult
from cosim_master.scenario.model import BASE_RUN, Metric, Scenario



LOCK = ".cosim.lock"
MANIFEST = ".cosim-written"         # the names this tool wrote into a folder: what --overwrite removes
RESERVE = ".cosim-reserve"          # space held while a run writes, given back for its summary
RESERVED_BYTES = 2 ** 20


class FolderTaken(CosimError):
    """The folder is in use by another run, or holds results and may not be overwritten."""


class ResultFolder:
    """A results folder, locked (an flock on ``.cosim.lock``, released if the process dies)
    from creation until ``close``, so two runs never write into one folder. ``path`` is the
    folder."""

    def __init__(self, path: Path, overwrite: bool = False):
        self.path = Path(path)
        self._fd = None
        self._made = [f for f in [self.path, *self.path.absolute().parents] if not f.exists()]
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            self._fd = os.open(self.path / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as error:
            reason = error.strerror or type(error).__name__
            raise CosimError(f"cannot write results to {self.path}: {reason}; choose another --out") from None
        try:
            fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            owner = os.pread(self._fd, 32, 0).decode(errors="replace").strip() or "unknown"
            self._release(unlink=False)
            raise FolderTaken(f"{self.path} is in use by another run (process {owner}); wait for it to end "
                             f"or choose another --out") from None
        os.ftruncate(self._fd, 0)
        os.pwrite(self._fd, str(os.getpid()).encode(), 0)
        previous = self.entries()
        if previous and not overwrite:
            self._release()
            raise FolderTaken(f"{self.path} already holds results; choose another --out or pass --overwrite")
        ours = written(self.path)
        for entry in previous:               # --overwrite: what this tool wrote goes first, nothing else
            if entry.name in ours:
                shutil.rmtree(entry) if entry.is_dir() and not entry.is_symlink() else entry.unlink()
        self._kept = {e.name for e in self.entries()}      # the user's: never listed, never removed
        _reserve(self.path)

    def entries(self) -> list:
        """What the folder holds besides its lock, manifest and reserve."""
        return [e for e in self.path.iterdir() if e.name not in (LOCK, MANIFEST, RESERVE)]

    def _release(self, unlink: bool = True) -> None:
        if self._fd is not None:
            if unlink:
                (self.path / LOCK).unlink(missing_ok=True)
            os.close(self._fd)
            self._fd = None
            for folder in self._made:            # folders made here and left empty go again
                try:
                    folder.rmdir()
                except OSError:
                    break

    def close(self) -> None:
        if self._fd is not None:
            (self.path / RESERVE).unlink(missing_ok=True)
            try:
                remember(self.path, *(e.name for e in self.entries() if e.name not in self._kept))
            except OSError:
                pass                               # a full disk: the manifest stays as it was
        self._release()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _reserve(folder: Path) -> None:
    """Hold RESERVED_BYTES in ``folder`` (given back before the summary is written), so that a run
    that fills the disk still leaves a summary that says so."""
    try:
        fd = os.open(Path(folder) / RESERVE, os.O_WRONLY | os.O_CREAT, 0o644)
        try:
            os.posix_fallocate(fd, 0, RESERVED_BYTES)
        finally:
            os.close(fd)
    except OSError:
        (Path(folder) / RESERVE).unlink(missing_ok=True)


def written(folder: Path) -> set:
    """The names this tool wrote into ``folder`` (its manifest)."""
    try:
        return set(json.loads((Path(folder) / MANIFEST).read_text(encoding="utf-8")))
    except (OSError, ValueError):
        return set()


def remember(folder: Path, *names: str) -> None:
    """Add ``names`` to ``folder``'s manifest of what this tool wrote there (of the names it
    lists, those still there stay)."""
    folder = Path(folder)
    listed = {n for n in written(folder) | set(names) if (folder / n).exists() or n in names}
    atomic_write(folder / MANIFEST, json.dumps(sorted(listed)))


def output_folder(name: str, out: Path | str | None = None, overwrite: bool = False,
                  root: Path | str = "results") -> ResultFolder:
    """A locked folder for results: ``out`` (refused if it holds files or is in use, unless
    ``overwrite``, which removes the earlier result files), else results/NAME,
    results/NAME-2, ..., whichever is free first. Created and checked writable here, before
    anything runs."""
    if out is not None:
        return ResultFolder(out, overwrite)
    base = Path(root) / name
    candidate, n = base, 1
    while True:
        try:
            return ResultFolder(candidate)
        except FolderTaken:
            n += 1
        candidate = base.with_name(f"{base.name}-{n}")


BYTES_PER_VALUE = 24                 # a %.17g value and its comma, as the CSV writes them


def space_needed(scenario: Scenario, folder: Path) -> str | None:
    """Why the runs of ``scenario`` would not fit into ``folder`` (their CSV, estimated from the
    step count and the recorded columns, against the free space and the file-size limit), or None."""
    rows, width = scenario.simulation.steps + 1, len(scenario.outputs) + 1
    per_run = rows * width * BYTES_PER_VALUE
    total = per_run * len(scenario.runs())
    free = shutil.disk_usage(folder).free
    limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
    what = f"{rows} rows × {width} columns"
    if total + RESERVED_BYTES > free:
        return (f"the run would write about {total / 1e9:.3g} GB of CSV ({what} × {len(scenario.runs())} runs), more "
                f"than the {free / 1e9:.3g} GB free on {folder}'s file system")
    if limit != resource.RLIM_INFINITY and per_run > limit:
        return (f"one run's CSV would be about {per_run / 1e6:.3g} MB ({what}), more than the file-size limit "
                f"of {limit / 1e6:.3g} MB (ulimit -f)")
    return None


def begin_results(scenario: Scenario, folder: Path) -> None:
    """A provisional summary.json (``completed: false``), replaced when the run ends, so a
    killed run's folder says what happened."""
    summary = {"scenario": scenario.name, "source": str(scenario.source), "description": scenario.description,
               "completed": False,
               "error": "the run has not ended: it is still running, or it was killed; the rows computed "
                        "so far are in the *.incomplete.csv files",
               "pid": os.getpid()}
    atomic_write(Path(folder) / "summary.json", strict_json(summary, indent=2))


def strict_json(value: object, indent: int = 1) -> str:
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


def atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def csv_name(run: str, completed: bool) -> str:
    stem = "results" if run == BASE_RUN else f"results-{run}"
    return f"{stem}.csv" if completed else f"{stem}.incomplete.csv"


def to_csv(data: np.ndarray, units: dict) -> str:
    """CSV text with a header 'name [unit]' per column."""
    body = np.column_stack([data[n] for n in data.dtype.names]) if len(data) else np.zeros((0, len(data.dtype.names)))
    lines = [header(data.dtype.names, units)] + [",".join(f"{v:.17g}" for v in row) for row in body]
    return "\n".join(lines) + "\n"


def read_csv(path: Path | str) -> np.ndarray:
    """Read a CSV written by ``to_csv`` into a structured array (units dropped)."""
    with open(path, encoding="utf-8") as f:
        names = [h.split(" [")[0] for h in f.readline().strip().split(",")]
    values = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return np.rec.fromarrays(values.T, names=names)


def _runs_of(expression):
    return {column.rpartition(":")[0] or BASE_RUN for column in expression.columns}


def chunks(result: RunResult, rows: int = 8192) -> Iterator[np.ndarray]:
    """A run's rows in record-array chunks: read from its CSV when it streamed to disk (every
    row, in bounded memory), else sliced from ``data``."""
    if result.file is not None and Path(result.file).exists():
        yield from read_chunks(result.file, rows)
    else:
        for i in range(0, len(result.data), rows):
            yield result.data[i:i + rows]


def metric_value(metric: Metric, result: RunResult) -> float:
    """A [[metrics]] entry's value for one run, over every row (read in chunks from disk when
    the run streamed there); NaN for a run without rows after ``metric.after``."""
    low, high, total, count, last, peak = np.inf, -np.inf, 0.0, 0, np.nan, 0.0
    settled, outside = np.nan, False          # "settle": the first time after the last excursion
    first = None
    for chunk in chunks(result):
        first = chunk[:1] if first is None else first          # initial(): the run's first row
        values = np.asarray(metric.tree.evaluate(lambda c: chunk[c], lambda c: first[c]), float) * np.ones(len(chunk))
        times = chunk["time"]
        if metric.after is not None:
            keep = times >= metric.after - 1e-12
            values, times = values[keep], times[keep]
        if not len(values):
            continue
        if metric.reduce == "settle":
            out = np.flatnonzero(~(np.abs(values) <= metric.band))
            if len(out):
                outside = bool(out[-1] == len(values) - 1)
                settled = np.nan if outside else float(times[out[-1] + 1])
            elif outside or count == 0:              # back inside at this chunk, or inside from the start
                settled, outside = float(times[0]), False
        low, high = min(low, values.min()), max(high, values.max())
        total, count, last = total + values.sum(), count + len(values), values[-1]
        peak = max(peak, np.abs(values).max())
    if count == 0:
        return float("nan")
    return float({"max": high, "min": low, "mean": total / count, "final": last, "ptp": high - low,
                  "maxabs": peak, "settle": settled}[metric.reduce])


def _derived_rows(scenario, results):
    """Chunks (time, derived columns...) of the derived columns whose runs all ran, on the
    base run's time grid, to the shortest run's length; also the usable definitions."""
    usable = [d for d in scenario.derived if _runs_of(d.tree) <= set(results)]
    if not usable or BASE_RUN not in results:
        return usable, iter(())
    runs = sorted({BASE_RUN} | set().union(*(_runs_of(d.tree) for d in usable)))

    def generate():
        first = None
        for parts in zip(*(chunks(results[r]) for r in runs)):
            tables = dict(zip(runs, parts))
            first = first or {r: t[:1] for r, t in tables.items()}     # initial(): each run's first row
            n = min(len(t) for t in parts)

            def lookup(column, rows=None):
                run, _, name = column.rpartition(":")
                return (rows or tables)[run or BASE_RUN][name][:n]
            block = np.empty((n, len(usable) + 1))
            block[:, 0] = tables[BASE_RUN]["time"][:n]
            for j, d in enumerate(usable):
                block[:, j + 1] = np.asarray(d.tree.evaluate(lookup, lambda c: lookup(c, first)), float) * np.ones(n)
            yield block                     # zip ends with the shortest run
    return usable, generate()


def write_derived(scenario: Scenario, results: dict, folder: Path) -> dict:
    """derived.csv (every row) and a thinned copy {name: array} for plots; {} without any."""
    usable, blocks = _derived_rows(scenario, results)
    if not usable or BASE_RUN not in results:
        return {}
    names = ["time"] + [d.name for d in usable]
    units = {d.name: d.unit for d in usable} | {"time": "s"}
    path = Path(folder) / "derived.csv"
    tmp = path.with_name(path.name + ".tmp")
    stream, thinned = CsvStream(tmp, names, units, interval=float("inf")), Thinned(len(names))
    try:
        for block in blocks:
            for row in block:
                stream.add(row)
                thinned.add(row)
    except BaseException:                    # an error, or Ctrl-C pressed twice: no partial file left
        stream.close()
        tmp.unlink(missing_ok=True)
        raise
    stream.close()
    if thinned.seen == 0:
        tmp.unlink()
        return {}
    os.replace(tmp, path)
    rows = thinned.rows()
    return {name: rows[:, j] for j, name in enumerate(names)}


def what_ran(scenario: Scenario) -> dict:
    """{instance: its FMU file, model, model version, FMI version, generating tool and date,
    parameter values of the base run, and those that differ from the FMU's defaults}: what a report and an animation
    need to know of a run's units."""
    out = {}
    for name, spec in scenario.fmus.items():
        model, values = spec.interface.model, scenario.instance_values(name)
        defaults = spec.interface.parameter_starts()
        out[name] = {"file": str(spec.path), "model": model.modelName, "version": model.version or "",
                     "fmi_version": model.fmiVersion, "generation_tool": model.generationTool or "",
                     "generated": model.generationDateAndTime or "", "parameters": values,
                     "changed": {k: v for k, v in values.items() if defaults.get(k) != v}}
    return out


def write_results(scenario: Scenario, results: dict, folder: Path, plots: bool = True,
                  extra: dict | None = None) -> dict:
    """Write every run's CSV (unless it streamed there), derived.csv, summary.json (with the
    ``extra`` entries) and (optionally) the PNG plots. A Ctrl-C or SIGTERM meanwhile lets them
    finish, the plots skipped if not begun (``failed_writes`` says so), and goes on as a
    KeyboardInterrupt once the summary is written; a second one stops at once."""
    with InterruptFlag() as interrupt:
        summary = _written(scenario, results, Path(folder), plots, extra, interrupt)
    if interrupt.raised:
        raise KeyboardInterrupt
    return summary


def _written(scenario, results, folder, plots, extra, interrupt):
    """write_results' work, under its interrupt flag; returns the summary."""
    folder.mkdir(parents=True, exist_ok=True)
    for run, result in results.items():
        if result.file is None:
            atomic_write(folder / csv_name(run, result.completed), to_csv(result.data, result.units))
    failed_writes = []
    derived, figures = {}, []
    try:
        derived = write_derived(scenario, results, folder)
        if plots and interrupt.raised:
            failed_writes.append(f"{folder}: the plots, not drawn (interrupted by the user)")
        elif plots:
            from cosim_master.results.plotting import plot_figures, plot_recorded
            figures = plot_recorded(scenario, results, folder) + plot_figures(scenario, results, derived, folder)
    except OSError as error:                 # a full disk: the summary below still says what happened
        failed_writes.append(f"{error.filename or folder}: {space_problem(Path(error.filename or folder), error)}")
    (folder / RESERVE).unlink(missing_ok=True)       # the space held for this summary
    summary = {"scenario": scenario.name, "source": str(scenario.source), "description": scenario.description,
               "completed": all(r.completed for r in results.values()), "fmus": what_ran(scenario),
               "runs": {run: r.summary() for run, r in results.items()},
               "files": sorted(p.name for p in folder.iterdir()
                               if not p.name.endswith(".tmp") and p.name != LOCK) + ["summary.json"],
               "figures": [Path(f).name for f in figures], "failed_writes": failed_writes,
               "metrics": {run: {m.name: metric_value(m, r) for m in scenario.metrics}
                           for run, r in results.items()} if scenario.metrics else {},
               "energy_balance": {run: found for run, r in results.items()
                                  if (found := balance(scenario, r.data)) is not None}} | (extra or {})
    if "summary.json" in summary["files"][:-1]:
        summary["files"].pop()
    atomic_write(folder / "summary.json", strict_json(summary, indent=2))
    return summary
