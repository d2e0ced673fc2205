"""Run exported systems in other co-simulation engines: libcosim (libcosimpy), ecos (ecospy) and
OMSimulator's command line (an executable named by the caller, e.g. $OMSIMULATOR).

All three are Jacobi engines with a fixed step. ``variables`` are "instance.variable" names; each
function returns a structured array with ``time`` and those columns, one row per step from
t0 + h to the end (libcosim's observers hold no value before the first step). Requires the extra ``interop``
(pip install -e '.[interop]'); ecos also needs Debian's libtbb12.
"""
import contextlib
import csv
import subprocess
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from cosim_master.environment import environment


def _table(times, rows, variables):
    data = np.column_stack([times, np.array(rows)])
    return np.rec.fromarrays(data.T, names=["time"] + list(variables))


def run_libcosim(path: Path | str, variables: list, steps: int, step: float | None = None) -> np.recarray:
    """An OspSystemStructure.xml or .ssp file in libcosim, ``steps`` steps."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver

    path = str(path)
    if path.endswith(".ssp"):
        execution = CosimExecution.from_ssp_file(ssp_path=path, step_size=int(round(step * 1e9)))  # ns
    else:
        execution = CosimExecution.from_osp_config_file(osp_path=path)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    refs = []
    for full in variables:
        instance, name = full.split(".", 1)
        index = execution.slave_index_from_instance_name(instance)
        reference = next(v.reference for v in execution.slave_variables(slave_index=index)
                         if v.name.decode() == name)
        refs.append((index, reference))
    rows, times = [], []
    for _ in range(steps):
        execution.step()
        rows.append([observer.last_real_values(slave_index=i, variable_references=[r])[0] for i, r in refs])
        times.append(execution.status().current_time * 1e-9)
    return _table(times, rows, variables)


@contextlib.contextmanager
def scratch_tmpdir() -> Iterator[None]:
    """TMPDIR pointed at a folder removed afterwards: ecos unpacks an SSP into TMPDIR and leaves it."""
    with tempfile.TemporaryDirectory(prefix="gantry-cosim-ecos-") as folder, environment({"TMPDIR": folder}):
        yield


def run_ecos(path: Path | str, variables: list, steps: int, step: float,
             parameter_set: str = "scenario") -> np.recarray:
    """An .ssp file in ecos, ``steps`` steps of ``step`` seconds, with its parameter set."""
    from ecospy.EcosSimulation import EcosSimulation

    rows, times = [], []
    with scratch_tmpdir(), EcosSimulation(ssp_path=str(path), step_size=step) as sim:
        sim.init(parameter_set=parameter_set)
        identifiers = [v.replace(".", "::", 1) for v in variables]
        for _ in range(steps):
            sim.step()
            rows.append([sim.get_real(i) for i in identifiers])
            times.append(sim.get_time())
        sim.terminate()
    return _table(times, rows, variables)


def agreement(data: np.ndarray, reference: np.ndarray, variables: list) -> dict:
    """max |a − b| / max |b| per variable over the times both hold (max |a − b| over the run ÷ max |b|)."""
    ta = np.round(np.asarray(data["time"]) * 1e9).astype(np.int64)
    tb = np.round(np.asarray(reference["time"]) * 1e9).astype(np.int64)
    _, ia, ib = np.intersect1d(ta, tb, return_indices=True)
    return {v: float(np.max(np.abs(data[v][ia] - reference[v][ib])) / np.max(np.abs(reference[v][ib])))
            for v in variables}


def run_omsimulator(path: Path | str, variables: list, stop: float, executable: Path | str,
                    env: dict | None = None, timeout: float = 600) -> tuple:
    """An .ssp file through OMSimulator's command line to ``stop``: the step is the one in the
    file's annotation. ``env`` is its whole environment: none by default (as `env -i`: the
    native FMUs need nothing), or for pythonfmu builds what `gantry-cosim host-env` prints.
    The result file has a row before and after each step; the last row of each time is kept."""
    path = Path(path).resolve()
    result = path.with_suffix(".oms.csv")
    out = subprocess.run([str(executable), str(path), f"--stopTime={stop!r}", f"--resultFile={result}"],
                         cwd=path.parent, env=dict(env or {}), capture_output=True, text=True, timeout=timeout)
    if out.returncode != 0 or not result.exists():
        raise RuntimeError(f"OMSimulator failed (rc {out.returncode}): {out.stdout[-2000:]}{out.stderr[-2000:]}")
    with result.open() as f:
        rows = list(csv.reader(f))
    header = [h.strip().strip('"') for h in rows[0]]
    model = header[1].split(".")[0] if len(header) > 1 else ""
    columns = [header.index(f"{model}.{model}.{v}") for v in variables]
    last = {}
    for row in rows[1:]:
        last[float(row[0])] = [float(row[c]) for c in columns]
    times = sorted(t for t in last if t > 0)
    return _table(times, [last[t] for t in times], variables), out.stdout
