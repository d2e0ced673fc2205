"""cosim_master: a generic FMI 2.0 / 3.0 co-simulation master on fmpy.

    from cosim_master import load_scenario, run_scenario
    scenario = load_scenario("system.toml", step=0.0025)
    results = run_scenario(scenario)            # {"base": RunResult, <variant>: RunResult, ...}
    x = results["base"].data["unit.x"]          # a recorded "instance.variable" column

System description (scenario), algorithm (algorithms, adaptive), execution and recording
(execution, results, plotting) are separate modules.
"""
from pathlib import Path
from typing import Callable

from cosim_master import moved
from cosim_master.errors import CosimError, Interrupted, ScenarioError, SlaveError
from cosim_master.results.run_result import RunResult
from cosim_master.running.execution import run
from cosim_master.results.folder import ResultFolder, begin_results, output_folder, read_csv, write_results
from cosim_master.scenario.model import BASE_RUN, Scenario
from cosim_master.scenario.reader import load_scenario
from cosim_master.scenario.checks import parse_scenario

moved.install()          # the previous release's module paths (moved.MOVED)


def run_scenario(scenario: Scenario, runs: list | None = None, progress: Callable | None = None,
                 log: Callable | None = None, folder: Path | None = None) -> dict:
    """Run the base run and every variant (or the named ``runs``); returns {run: RunResult}.
    A failed run stops the rest; its partial result is included. With a ``folder``, rows
    stream to disk as the runs go (see ``run``)."""
    results = {}
    for name in runs or scenario.runs():
        results[name] = run(scenario, name, progress=(lambda f, t, n=name: progress(n, f, t)) if progress else None,
                            log=log, folder=folder)
        if not results[name].completed:
            break
    return results


__all__ = ["BASE_RUN", "CosimError", "Interrupted", "ResultFolder", "RunResult", "Scenario", "ScenarioError",
           "SlaveError", "begin_results", "load_scenario", "output_folder", "parse_scenario", "read_csv", "run",
           "run_scenario", "write_results"]
