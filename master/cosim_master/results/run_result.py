"""What one run of a scenario gives: its rows, units, counts, timings and how it ended."""
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cosim_master.scenario.model import Scenario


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


def variable_units(scenario: Scenario) -> dict:
    """{"instance.variable": unit} of the recorded outputs, and "time": "s"."""
    units = {"time": "s"}
    for full in scenario.outputs:
        inst, var = full.split(".", 1)
        units[full] = scenario.fmus[inst].interface[var].unit
    return units
