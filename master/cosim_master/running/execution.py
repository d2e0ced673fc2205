"""One run of a scenario, in four phases: open (the recorder's sinks and the FMUs), initialise
(coupled), step (``stepping.StepLoop``) and finish (every FMU freed, the CSV renamed, the
RunResult). A failure or an interrupt ends the run with the rows recorded so far, marked
incomplete; every FMU is terminated and freed (except after fmi2Fatal, when FMI forbids any
further call on it)."""
import os
import time as clock
from pathlib import Path
from typing import Callable

import numpy as np

from cosim_master.errors import CosimError, ScenarioError
from cosim_master.fmi.opening import open_slave
from cosim_master.interrupts import InterruptFlag
from cosim_master.results.folder import csv_name
from cosim_master.results.recording import CsvStream, Recorder, Table, Thinned, structured
from cosim_master.results.run_result import RunResult, variable_units
from cosim_master.running.schemes import make_algorithm
from cosim_master.running.session import coupled_system, initialise, recorded_reader
from cosim_master.running.stepping import StepLoop
from cosim_master.scenario.model import BASE_RUN, Scenario


class _Messages:
    """The warnings of a run: the master's and the FMUs' messages above OK, each passed on to
    ``log(instance, status, message)`` too."""

    def __init__(self, log):
        self.warnings, self.log = [], log

    def warn(self, message):
        self.warnings.append(message)
        if self.log:
            self.log("master", "warning", message)

    def fmu(self, instance, status, message):
        message = message.removeprefix(f"{instance}: ")
        entry = f"{instance} [{status}]: {message}"
        if status in ("warning", "discard", "error", "fatal") and entry not in self.warnings[-8:]:
            self.warnings.append(entry)                # an iterated step repeats its messages
        if self.log:
            self.log(instance, status, message)


def run(scenario: Scenario, run_name: str = BASE_RUN, progress: Callable | None = None, log: Callable | None = None,
        folder: Path | None = None, compiled: bool = True) -> RunResult:
    """Run one run (base or a variant) of ``scenario``; always returns a RunResult.

    progress(fraction, t) is called about a hundred times; log(instance, status, message)
    receives every FMU message and the master's warnings (instance "master"). With a
    ``folder``, rows stream to its ``*.incomplete.csv`` while the run goes (renamed to the
    final name when it completes) and ``data`` is a thinned copy of bounded size; without,
    every row is kept in ``data``. ``compiled``: let the compiled core take the fixed-step
    schemes it can (stepping.StepLoop).
    """
    sim = scenario.simulation
    messages = _Messages(log)
    units = variable_units(scenario)
    width = len(scenario.outputs) + 1
    memory = Thinned(width) if folder is not None else Table(width)
    file = Path(folder) / csv_name(run_name, completed=False) if folder is not None else None
    algorithm = make_algorithm(sim, messages.warn)
    slaves, recorder, loop, error = {}, None, None, None
    started = clock.perf_counter()
    stepping_from = None
    interrupt = InterruptFlag()
    try:
        with interrupt:
            # open
            sinks = [memory] + ([CsvStream(file, ["time"] + list(scenario.outputs), units)] if file else [])
            recorder = Recorder(scenario.outputs, lambda t: np.zeros(0), sinks)
            for name, spec in scenario.fmus.items():
                slaves[name] = open_slave(spec.path, name, spec.interface, messages.fmu)
                interrupt.check(f"while loading {name}")
            _check_capabilities(scenario, algorithm, slaves)
            # initialise
            system = coupled_system(scenario, slaves)
            recorder.read = recorded_reader(slaves, scenario.outputs, system)
            initialise(system, scenario, scenario.parameters_for(run_name), messages.warn)
            system.commit(sim.start, {n: system.read(n, sim.start) for n in system.outputs})
            recorder.record(sim.start)
            interrupt.check("during initialisation")
            # step
            stepping_from = clock.perf_counter()
            loop = StepLoop(system, algorithm, recorder, sim, interrupt, progress, compiled)
            loop.run()
    except CosimError as caught:
        if isinstance(caught, ScenarioError) and folder is None:
            raise
        error = str(caught)
    except KeyboardInterrupt:                  # a second Ctrl-C, or one outside the flag's reach
        error = "interrupted by the user"
    except Exception as caught:                # a bug or a broken FMU: reported, results kept
        error = f"unexpected failure: {type(caught).__name__}: {caught}"
    finally:
        stepping = clock.perf_counter() - stepping_from if stepping_from is not None else 0.0
        for slave in slaves.values():
            slave.close()
        if recorder is not None:
            try:
                recorder.close()
            except CosimError as caught:
                error = error or str(caught)
    # finish
    if file is not None and error is None:
        final = file.with_name(csv_name(run_name, completed=True))
        os.replace(file, final)
        file = final
    steps = (recorder.count - 1) if recorder is not None and recorder.count else 0
    return RunResult(scenario=scenario.name, run=run_name, data=structured(memory.rows(), scenario.outputs),
                     units=units, completed=error is None, error=error, warnings=messages.warnings, steps=steps,
                     iterations=loop.iterations if loop else 0, rejected=loop.rejected if loop else 0,
                     wall_time=clock.perf_counter() - started, stepping_time=stepping, algorithm=sim.algorithm,
                     step=sim.step, extrapolation=sim.extrapolation, file=file, stride=getattr(memory, "stride", 1))


def _check_capabilities(scenario, algorithm, slaves):
    """Refuse an algorithm that rolls the FMUs back when one of them cannot."""
    if algorithm.needs_state:
        missing = [n for n, s in slaves.items() if not s.can_get_state]
        if missing:
            raise ScenarioError([f"simulation.algorithm = {scenario.simulation.algorithm!r} needs "
                                 f"canGetAndSetFMUstate, which {', '.join(missing)} lack(s)"], scenario.source)
