"""What a slave declares (``Var``), holds (``Values``) and raises (``StepRejected``,
``MissingDependency``), and the units of every variable of the project's FMUs."""
import sys
from dataclasses import dataclass
from typing import Callable


# SI base-unit exponents of every unit used by the project's FMUs
UNITS = {
    "1": {}, "m": {"m": 1}, "s": {"s": 1}, "kg": {"kg": 1}, "rad": {"rad": 1},
    "m/s": {"m": 1, "s": -1}, "m/s2": {"m": 1, "s": -2}, "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2}, "N": {"kg": 1, "m": 1, "s": -2}, "J": {"kg": 1, "m": 2, "s": -2},
    "Pa": {"kg": 1, "m": -1, "s": -2}, "kg/m3": {"kg": 1, "m": -3}, "m2": {"m": 2}, "m4": {"m": 4},
    "N/m": {"kg": 1, "s": -2}, "N.s/m": {"kg": 1, "s": -1}, "kg.m/s": {"kg": 1, "m": 1, "s": -1},
    "N.m": {"kg": 1, "m": 2, "s": -2}, "Hz": {"s": -1},
}


@dataclass(frozen=True)
class Var:
    """An FMU variable. kind: float, int or bool; depends: names of the inputs an output
    depends on in initialisation mode (None for a parameter or input). After initialisation
    outputs change only in doStep, so no output depends directly on an input there."""
    name: str
    unit: str = "1"
    start: object = 0.0
    description: str = ""
    kind: type = float
    depends: tuple = None


class Values:
    """Variable values by name, stored by value reference in one list (``flat``, the hot path's
    storage: pythonfmu numbers the variables 0, 1, … in registration order)."""
    __slots__ = ("flat", "index")

    def __init__(self, flat: list, index: dict):
        self.flat, self.index = flat, index

    def __getitem__(self, name: str):
        return self.flat[self.index[name]]

    def __setitem__(self, name: str, value) -> None:
        self.flat[self.index[name]] = value


@dataclass(frozen=True)
class DefaultExperiment:
    """The FMU's default experiment [s] (both bindings write it into the model description)."""
    start_time: float = None
    stop_time: float = None
    step_size: float = None
    tolerance: float = None


class StepRejected(Exception):
    """Raised by ``advance`` when a step must not be accepted; the message names the value."""


class MissingDependency(ValueError):
    """The Python that runs the FMU lacks a module its model needs (reported when
    initialisation ends, like a bad parameter)."""


def missing(unit: str, error: Exception) -> Callable:
    """A stand-in for what ``unit`` could not import: it raises MissingDependency naming the
    module and the fix. The message also goes to standard error at once, for hosts that show
    no FMU log before instantiation succeeds."""
    message = (f"{unit} cannot run: {error} (Python {sys.version.split()[0]}). The FMU needs numpy and scipy "
               "in the Python that runs it: install them there (python -m pip install numpy scipy), or point "
               "PYTHONPATH at a site-packages folder of the same Python version that has them; "
               "'gantry-cosim host-env' prints the LD_PRELOAD and PYTHONPATH lines a non-Python host needs.")
    print(message, file=sys.stderr, flush=True)

    def fail(*args, **kwargs):
        raise MissingDependency(message)
    return fail
