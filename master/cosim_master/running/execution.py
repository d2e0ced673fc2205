"""Run a scenario: instantiate, initialise (coupled), step with an algorithm, record.

Time is counted in steps: t_k = start + k·h. A failure or an interrupt ends the run with the
rows recorded so far, marked incomplete; every FMU is terminated and freed (except after
fmi2Fatal, when FMI forbids any further call on it).
"""
import os
import signal
import time as clock
from contextlib import contextmanager
from typing import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cosim_master.running.core import CHUNK, Core
from cosim_master.running.core import library as core_library
from cosim_master.errors import CosimError, Interrupted, ScenarioError
from cosim_master.fmi.opening import open_slave
from cosim_master.protocols import Algorithm
from cosim_master.results.recording import CsvStream, Recorder, Table, Thinned, structured
from cosim_master.results.folder import csv_name
from cosim_master.scenario.model import BASE_RUN, INPUTS_AT, Scenario, Simulation
from cosim_master.running.schemes import make_algorithm
from cosim_master.running.system import CoupledSystem


@dataclass
class RunResult:
    """One run of a scenario. ``data`` is a structured array with a ``time`` column: every
    row, or with a ``file``, a thinned copy (every ``stride``-th row and the last)."""
    scenario: str
    run: str
    data: np.ndarray
    units: dict
    completed: bool
    error: str = None
    warnings: list = field(default_factory=list)
    steps: int = 0
    iterations: int = 0
    rejected: int = 0
    wall_time: float = 0.0
    stepping_time: float = 0.0
    algorithm: str = ""
    step: float = 0.0
    extrapolation: int = 0
    file: Path = None       # the CSV holding every row, when the run streamed to disk
    stride: int = 1         # data holds every stride-th row (1: all)

    @property
    def simulated_time(self) -> float:
        """Simulated time covered [s]: to the last recorded point (a failed run stops early)."""
        return float(self.data["time"][-1] - self.data["time"][0]) if len(self.data) else 0.0

    @property
    def real_time_factor(self) -> float:
        return self.simulated_time / self.stepping_time if self.stepping_time > 0 else float("nan")

    def summary(self) -> dict:
        return {"scenario": self.scenario, "run": self.run, "algorithm": self.algorithm, "step": self.step,
                "extrapolation": self.extrapolation, "completed": self.completed, "error": self.error,
                "steps": self.steps, "iterations": self.iterations, "rejected_steps": self.rejected,
                "simulated_time_s": self.simulated_time, "real_time_factor": self.real_time_factor,
                "wall_time_s": round(self.wall_time, 6), "stepping_wall_time_s": round(self.stepping_time, 6),
                "warnings": self.warnings, "columns": self.units}


def recorded_reader(slaves: dict, names: list, system: CoupledSystem | None = None) -> Callable:
    """A function t -> values of ``names`` ("instance.variable"). With a ``system``, slaves
    whose coupling outputs the algorithm reads give their values from that same read."""
    groups = {}
    for i, full in enumerate(names):
        inst, var = full.split(".", 1)
        groups.setdefault(inst, ([], []))
        groups[inst][0].append(i)
        groups[inst][1].append(var)
    shared, own = [], []
    for inst, (idx, variables) in groups.items():
        where = slice(idx[0], idx[-1] + 1) if idx == list(range(idx[0], idx[-1] + 1)) else np.array(idx)
        if system is not None and system.also_read(inst, variables):
            shared.append((inst, where))
        else:
            own.append((slaves[inst], where, slaves[inst].refs(variables)))
    values = np.empty(len(names))

    def read(t):
        for inst, idx in shared:
            values[idx] = system.recorded[inst][1]
        for slave, idx, refs in own:
            values[idx] = slave.get_real(refs, t)
        return values
    return read


def gauss_seidel_order(scenario: Scenario) -> list:
    """The scenario's order, else one derived from the connections: a topological order of
    "source before target", where a cycle is broken by taking first the instance whose
    connected outputs have the fewest direct dependencies on inputs (declared in
    ModelStructure), ties in file order."""
    if scenario.simulation.order:
        return list(scenario.simulation.order)
    names = list(scenario.fmus)
    edges = {(c.source[0], c.target[0]) for c in scenario.connections}

    def feedthrough(name):
        model = scenario.fmus[name].model
        index = {v.name: i for i, v in enumerate(model.modelVariables)}
        outputs = {u.variable.name: u.dependencies for u in model.outputs}
        used = {c.source[1] for c in scenario.connections if c.source[0] == name}
        return sum(1 for v in used if v in index and (outputs.get(v) is None or outputs.get(v)))

    order, remaining = [], list(names)
    while remaining:
        free = [n for n in remaining if not any((m, n) in edges for m in remaining if m != n)]
        pick = free[0] if free else min(remaining, key=lambda n: (feedthrough(n), names.index(n)))
        order.append(pick)
        remaining.remove(pick)
    return order


class _InterruptFlag:
    """Turns Ctrl-C into a flag checked between steps (never inside an FMU call)."""

    def __init__(self):
        self.raised = False
        self._previous = None

    def __enter__(self):
        try:
            self._previous = signal.signal(signal.SIGINT, self._handler)
        except ValueError:        # not the main thread: no handler, Ctrl-C behaves as usual
            self._previous = None
        return self

    def _handler(self, signum, frame):
        if self.raised:                       # a second Ctrl-C: the user insists
            raise KeyboardInterrupt
        self.raised = True

    def __exit__(self, *exc):
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)


def _exchange_initial_values(system, scenario, slaves, parameters, log_warning):
    """Set up and enter initialisation, then exchange at t0 until connected values agree."""
    sim = scenario.simulation
    for name, slave in slaves.items():
        slave.setup(sim.start, sim.stop)
        if parameters[name]:
            slave.set_start_values(parameters[name], sim.start)
        slave.enter_initialization(sim.start)
    previous = None
    for sweep in range(50):
        for name in system.order:
            feeds = system.feeds[name]
            if feeds:
                values = np.concatenate([system.read(src, sim.start)[index] for src, index, _, _ in feeds])
                slaves[name].set_real(system.input_refs[name], values.tolist(), sim.start)
        current = system.vector({n: system.read(n, sim.start) for n in system.outputs})
        if previous is not None and np.all(np.abs(current - previous)
                                           <= sim.initialization_tolerance * (1 + np.abs(current))):
            break
        previous = current
    else:
        log_warning("coupled initialisation did not settle in 50 sweeps")


def _initialize(system, scenario, slaves, parameters, log_warning):
    _exchange_initial_values(system, scenario, slaves, parameters, log_warning)
    for name in system.order:
        slaves[name].exit_initialization(scenario.simulation.start)
    _check_shared(scenario, slaves)


def _system(scenario, slaves):
    return CoupledSystem(slaves, scenario.connections, gauss_seidel_order(scenario), scenario.simulation.extrapolation,
                         {n: INPUTS_AT[f.inputs_at] for n, f in scenario.fmus.items()})


@contextmanager
def _loaded(scenario: Scenario):
    """The scenario's FMUs instantiated in their CoupledSystem; freed on exit."""
    slaves = {}
    try:
        for name, spec in scenario.fmus.items():
            slaves[name] = open_slave(spec.path, name, spec.model)
        yield _system(scenario, slaves)
    finally:
        for slave in slaves.values():
            slave.close()


@contextmanager
def initialized(scenario: Scenario, run_name: str = BASE_RUN) -> Iterator[CoupledSystem]:
    """The scenario's FMUs loaded and initialised in their CoupledSystem, its coupling outputs
    committed at the start; freed on exit (for hosts of their own, e.g. the benchmark's bare loop)."""
    with _loaded(scenario) as system:
        _initialize(system, scenario, system.slaves, scenario.parameters_for(run_name), lambda m: None)
        system.commit(scenario.simulation.start, {n: system.read(n) for n in system.outputs})
        yield system


def coupled_initial_inputs(scenario: Scenario, run_name: str = BASE_RUN) -> dict:
    """{instance: {input: value}} of every connected input after the coupled initialisation
    (the fixed point an exported system starts from)."""
    with _loaded(scenario) as system:
        slaves = system.slaves
        _exchange_initial_values(system, scenario, slaves, scenario.parameters_for(run_name), lambda m: None)
        out = {name: {} for name in slaves}
        for c in scenario.connections:
            out[c.target[0]][c.target[1]] = slaves[c.target[0]].get_values([c.target[1]])[c.target[1]]
        for name in system.order:            # fmi2Terminate is not allowed in initialisation mode
            slaves[name].exit_initialization(scenario.simulation.start)
        return out


def _check_shared(scenario, slaves):
    """Refuse FMUs whose copies of a shared parameter disagree (naming both values)."""
    problems = []
    for shared in scenario.shared:
        values = {f"{i}.{v}": slaves[i].get_values([v])[v] for i, v in shared.targets}
        first = next(iter(values.items()), None)
        for key, value in values.items():
            if value != first[1]:
                problems.append(f"parameters.{shared.name}: {first[0]} = {first[1]!r} but {key} = {value!r}")
    if problems:
        raise ScenarioError(problems, scenario.source)


def _check_interrupt(interrupt, when):
    if interrupt.raised:
        raise Interrupted(f"interrupted by the user {when}")


def step_loop(system: CoupledSystem, algorithm: Algorithm, recorder: Recorder, sim: Simulation,
              interrupt: "_InterruptFlag | None" = None, progress: Callable | None = None, tally: list | None = None,
              compiled: bool = True) -> tuple:
    """Advance an initialised ``system`` from sim.start to sim.stop with ``algorithm``, recording
    every communication point; returns (iterations, rejected steps). The loop alone owns time,
    interrupts, progress and recording: a fixed-step algorithm's points are start + k·h, an
    error-controlled one advances by the step it took and ends exactly at stop. ``tally`` (a
    list [iterations]) counts as it goes, so a run that fails keeps its count. ``compiled``:
    hand Jacobi and Gauss–Seidel with held inputs to the compiled core when it can take them
    (master/core.py; the same numbers)."""
    tally = [0] if tally is None else tally
    if compiled and algorithm.fixed_step and Core.eligible(system, algorithm, recorder.names):
        lib = core_library()
        if lib is not None:
            return _compiled_loop(Core(system, algorithm, recorder.names, lib), recorder, sim, interrupt, progress,
                                  tally)
    rejected, k, t, h = 0, 0, sim.start, sim.step
    end = sim.stop - 1e-12 * max(1.0, abs(sim.stop))
    reported = 0
    if hasattr(algorithm, "prepare"):
        algorithm.prepare(system)
    while t < end:
        if interrupt is not None and interrupt.raised:
            raise Interrupted(f"interrupted by the user at t = {t:.9g} s")
        if not algorithm.fixed_step:
            h = min(h, sim.stop - t)
        info = algorithm.step(system, t, h)
        tally[0] += info.iterations
        rejected += info.rejected
        k += 1
        if algorithm.fixed_step:
            t = sim.start + k * sim.step
        else:
            t = sim.stop if sim.stop - (t + info.step) <= 1e-12 * max(1.0, abs(sim.stop)) else t + info.step
            h = info.next_step or h
        recorder.record(t)
        reported = _progress(progress, sim, t, reported)
    return tally[0], rejected


def _progress(progress, sim, t, reported):
    """Call progress(fraction, t) when t has passed another percent of the run; the percent
    reported so far."""
    percent = int(100 * (t - sim.start) / (sim.stop - sim.start))
    if progress and percent > reported:
        progress((t - sim.start) / (sim.stop - sim.start), t)
        return percent
    return reported


def _compiled_loop(core, recorder, sim, interrupt, progress, tally):
    """step_loop's fixed-step path in the compiled core, CHUNK steps per call."""
    end = sim.stop - 1e-12 * max(1.0, abs(sim.stop))
    total = max(int((end - sim.start) / sim.step) - 1, 0)
    while sim.start + total * sim.step < end:          # the Python loop's count, exactly
        total += 1
    k, reported = 0, 0
    while k < total:
        if interrupt is not None and interrupt.raised:
            raise Interrupted(f"interrupted by the user at t = {sim.start + k * sim.step:.9g} s")
        rows, failure = core.run(sim.start, sim.step, k, min(CHUNK, total - k))
        recorder.record_rows(rows)
        k += len(rows)
        tally[0] += len(rows)
        t = sim.start + k * sim.step
        if len(rows):
            core.commit(t)
        if failure is not None:
            name, call, status = failure
            core.system.slaves[name]._fail(call, t, status)
        reported = _progress(progress, sim, t, reported)
    return tally[0], 0


def variable_units(scenario: Scenario) -> dict:
    """{"instance.variable": unit} of the recorded outputs, and "time": "s"."""
    units = {"time": "s"}
    for full in scenario.outputs:
        inst, var = full.split(".", 1)
        variable = next(v for v in scenario.fmus[inst].model.modelVariables if v.name == var)
        units[full] = variable.unit or (variable.declaredType.unit if variable.declaredType else "") or ""
    return units


def run(scenario: Scenario, run_name: str = BASE_RUN, progress: Callable | None = None, log: Callable | None = None,
        folder: Path | None = None, compiled: bool = True) -> RunResult:
    """Run one run (base or a variant) of ``scenario``; always returns a RunResult.

    progress(fraction, t) is called about a hundred times; log(instance, status, message)
    receives every FMU message and the master's warnings (instance "master"). With a
    ``folder``, rows stream to its ``*.incomplete.csv`` while the run goes (renamed to the
    final name when it completes) and ``data`` is a thinned copy of bounded size; without,
    every row is kept in ``data``. ``compiled``: let the compiled core take the fixed-step
    schemes it can (step_loop).
    """
    sim = scenario.simulation
    warnings = []

    def warn(message):
        warnings.append(message)
        if log:
            log("master", "warning", message)

    def fmu_log(instance, status, message):
        message = message.removeprefix(f"{instance}: ")
        entry = f"{instance} [{status}]: {message}"
        if status in ("warning", "discard", "error", "fatal") and entry not in warnings[-8:]:
            warnings.append(entry)                # an iterated step repeats its messages
        if log:
            log(instance, status, message)

    units = variable_units(scenario)
    width = len(scenario.outputs) + 1
    memory = Thinned(width) if folder is not None else Table(width)
    file = Path(folder) / csv_name(run_name, completed=False) if folder is not None else None
    algorithm = make_algorithm(sim, warn)
    parameters = scenario.parameters_for(run_name)
    slaves, recorder, error = {}, None, None
    iterations, rejected, tally = 0, 0, [0]
    started = clock.perf_counter()
    t0 = None
    interrupt = _InterruptFlag()
    try:
        with interrupt:
            sinks = [memory]
            if file is not None:
                sinks.append(CsvStream(file, ["time"] + list(scenario.outputs), units))
            recorder = Recorder(scenario.outputs, lambda t: np.zeros(0), sinks)
            for name, spec in scenario.fmus.items():
                slaves[name] = open_slave(spec.path, name, spec.model, fmu_log)
                _check_interrupt(interrupt, f"while loading {name}")
            if algorithm.needs_state:
                missing = [n for n, s in slaves.items() if not s.can_get_state]
                if missing:
                    raise ScenarioError([f"simulation.algorithm = {sim.algorithm!r} needs canGetAndSetFMUstate, "
                                         f"which {', '.join(missing)} lack(s)"], scenario.source)
            system = _system(scenario, slaves)
            recorder.read = recorded_reader(slaves, scenario.outputs, system)
            _initialize(system, scenario, slaves, parameters, warn)
            system.commit(sim.start, {n: system.read(n, sim.start) for n in system.outputs})
            recorder.record(sim.start)
            _check_interrupt(interrupt, "during initialisation")
            t0 = clock.perf_counter()
            iterations, rejected = step_loop(system, algorithm, recorder, sim, interrupt, progress, tally, compiled)
    except CosimError as caught:
        if isinstance(caught, ScenarioError) and folder is None:
            raise
        error = str(caught)
        iterations = tally[0]                  # the steps taken before the failure
    except KeyboardInterrupt:                  # a second Ctrl-C, or one outside the flag's reach
        error = "interrupted by the user"
        iterations = tally[0]
    except Exception as caught:                # a bug or a broken FMU: reported, results kept
        error = f"unexpected failure: {type(caught).__name__}: {caught}"
        iterations = tally[0]
    finally:
        stepping = clock.perf_counter() - t0 if t0 is not None else 0.0
        for slave in slaves.values():
            slave.close()
        if recorder is not None:
            try:
                recorder.close()
            except CosimError as caught:
                error = error or str(caught)
    if file is not None and error is None:
        final = file.with_name(csv_name(run_name, completed=True))
        os.replace(file, final)
        file = final
    data = structured(memory.rows(), scenario.outputs)
    steps = (recorder.count - 1) if recorder is not None and recorder.count else 0
    return RunResult(scenario=scenario.name, run=run_name, data=data, units=units, completed=error is None,
                     error=error, warnings=warnings, steps=steps, iterations=iterations,
                     rejected=rejected, wall_time=clock.perf_counter() - started, stepping_time=stepping,
                     algorithm=sim.algorithm, step=sim.step, extrapolation=sim.extrapolation,
                     file=file, stride=getattr(memory, "stride", 1))
