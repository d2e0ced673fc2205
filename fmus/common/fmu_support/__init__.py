"""The adapter between a plain model and FMI co-simulation, shared by every FMU of this project
and by both FMI versions: ``fmi2.Binding`` (pythonfmu) and ``fmi3.Binding`` (pythonfmu3) only
declare the variables and name the statuses; everything else is here, once.

A slave declares its variables (name, unit, start, description, dependencies) and implements
``build`` (parameters → model), ``initialize`` (inputs → initial state), ``advance`` (one
communication step) and ``outputs``. Values live in one list indexed by value reference;
outputs are computed at their first read after a step (or before the next input is set), not
in doStep. This module does the FMI side once: registration,
units and ModelStructure in the model description, outputs that follow inputs and
parameters during initialisation, mode checks, complete state get/set/serialize, and error reporting within
what pythonfmu 0.7.0 allows (it has no fmi2Error, and its fmi2Fatal path logs with a NULL
category that aborts some hosts): a bad set-up is logged as an error when initialisation ends
and every later step is refused with it (fmi2Discard); a bad step is logged and discarded.
"""
import ctypes
import math
import pickle
import sys
import traceback
from dataclasses import dataclass, fields
from operator import itemgetter
from pathlib import Path
from typing import Callable, Sequence


# SI base-unit exponents of every unit used by the project's FMUs
UNITS = {
    "1": {}, "m": {"m": 1}, "s": {"s": 1}, "kg": {"kg": 1}, "rad": {"rad": 1},
    "m/s": {"m": 1, "s": -1}, "m/s2": {"m": 1, "s": -2}, "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2}, "N": {"kg": 1, "m": 1, "s": -2}, "J": {"kg": 1, "m": 2, "s": -2},
    "Pa": {"kg": 1, "m": -1, "s": -2}, "kg/m3": {"kg": 1, "m": -3}, "m2": {"m": 2}, "m4": {"m": 4},
    "N/m": {"kg": 1, "s": -2}, "N.s/m": {"kg": 1, "s": -1}, "kg.m/s": {"kg": 1, "m": 1, "s": -1},
    "N.m": {"kg": 1, "m": 2, "s": -2},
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


COMPILED = "_kernel.so"     # a physics package's compiled step, as build-fmus names it
_LIBRARIES = {}


def compiled_library(package: str) -> ctypes.PyDLL | None:
    """The compiled step of physics ``package`` shipped in this FMU (``package/_kernel.so`` in
    a folder on sys.path: the FMU's resources folder), loaded once per process as a PyDLL; None
    when there is none or it does not load here (the slave then steps with numpy)."""
    for folder in sys.path:
        path = Path(folder or ".") / package / COMPILED
        if path.is_file():
            key = str(path.resolve())
            if key not in _LIBRARIES:
                try:
                    _LIBRARIES[key] = ctypes.PyDLL(key)
                except OSError:
                    _LIBRARIES[key] = None
            return _LIBRARIES[key]
    return None


def _raise_all(problems):
    if problems:
        raise ValueError("; ".join(problems))


def _as_slice(indices):
    """A slice for consecutive ``indices`` (a list), else the list."""
    if indices and indices == list(range(indices[0], indices[0] + len(indices))):
        return slice(indices[0], indices[0] + len(indices))
    return indices


def _drop_repeated_path(resources):
    """pythonfmu's wrapper puts the resources folder at the front of sys.path for every
    instance: keep one entry per folder, so sys.path does not grow with each instance."""
    if resources and sys.path.count(resources) > 1:
        sys.path.remove(resources)


class ModelSlave:
    """Base of the project's slaves: subclasses set PARAMETERS, INPUTS, OUTPUTS (tuples of Var)
    and the model's five methods; an FMU class is a slave with one binding (fmi2, fmi3) after it
    (``class FMU(Slave, Binding)``). The binding provides ``_declare`` (one variable),
    ``STATUS`` (log level → status), ``_step_result`` and ``_kind`` (a variable's type)."""

    PARAMETERS = ()
    INPUTS = ()
    OUTPUTS = ()
    ON_DEMAND = ()      # names of outputs computed by ``outputs_on_demand`` apart from ``outputs``

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        _drop_repeated_path(kwargs.get("resources"))
        self.flat = []                    # every variable's value, by value reference
        self._references = {}             # name → value reference
        self.values = Values(self.flat, self._references)
        self.model = None
        self._built_from = None
        self._initial_from = None
        self._initialized = False
        self._reported = None
        self._failed = None
        self._phase = "instantiated"     # → "initialization" → "step" → "terminated" (FMI 2.0 §4.2.4)
        self._time = 0.0                 # where the next step must start [s]
        for role, group in (("parameter", self.PARAMETERS), ("input", self.INPUTS), ("output", self.OUTPUTS)):
            for var in group:
                self._register(var, role)
        # value reference → (name, role) of every Real, for the checks of get_real/set_real
        roles = {v.name: role for role, group in (("parameter", self.PARAMETERS), ("input", self.INPUTS),
                                                   ("output", self.OUTPUTS)) for v in group if v.kind is float}
        self._reals = {vr: (v.name, roles[v.name]) for vr, v in self.vars.items() if v.name in roles}
        n_p, n_i = len(self.PARAMETERS), len(self.INPUTS)
        self._parameter_slice, self._input_slice = slice(0, n_p), slice(n_p, n_p + n_i)
        self._real_inputs = all(v.kind is float for v in self.INPUTS)
        eager = [self._references[v.name] for v in self.OUTPUTS if v.name not in self.ON_DEMAND]
        demand = [self._references[v.name] for v in self.OUTPUTS if v.name in self.ON_DEMAND]
        self._eager, self._demand = _as_slice(eager), _as_slice(demand)
        self._eager_set, self._demand_set = frozenset(eager), frozenset(demand)
        self._stale = self._stale_demand = False   # outputs not yet computed for the current state
        self._reads, self._writes = {}, {}          # value references asked for → prepared access

    # --- to be provided by the model's slave ------------------------------------------
    def build(self) -> None:
        """Create ``self.model`` from the parameters in ``self.values``; raise ValueError."""
        raise NotImplementedError

    def initialize(self) -> None:
        """Set the initial state from the current inputs; raise ValueError."""
        raise NotImplementedError

    def advance(self, t: float, h: float) -> None:
        """One communication step; raise StepRejected to refuse it (state unchanged)."""
        raise NotImplementedError

    def outputs(self) -> Sequence[float]:
        """The values of OUTPUTS but those in ON_DEMAND, in their declared order, from the
        model's state alone: they are computed when first read, perhaps after the host has
        set the next step's inputs, so they must not read ``self.values`` of an input."""
        raise NotImplementedError

    def outputs_on_demand(self) -> Sequence[float]:
        """The values of the ON_DEMAND outputs, in their declared order."""
        return ()

    def model_state(self) -> object:
        """The model's complete internal state as a picklable, independent copy."""
        raise NotImplementedError

    def restore_model_state(self, state: object) -> None:
        raise NotImplementedError

    # --- registration -----------------------------------------------------------------
    def _register(self, var, role):
        self._references[var.name] = len(self.flat)      # the binding's next value reference
        self.flat.append(var.kind(var.start))
        values = self.values
        if role == "output":
            self._declare(var, role, lambda n=var.name: self._output(n), None)
        else:
            self._declare(var, role, lambda n=var.name: values[n], lambda value, v=var, r=role: self._set(v, r, value))

    def _set(self, var, role, value):
        if role == "parameter" and self._initialized:
            self._misuse(f"parameter {var.name} is fixed: it cannot be set to {value!r} after initialisation; "
                         "the value is ignored")
            return
        self.values[var.name] = var.kind(value)
        self._writes.clear()

    def _output(self, name):
        """pythonfmu's per-variable getter: the same path as get_real."""
        return self.get_real([self._references[name]])[0]

    def _snapshot(self, variables):
        return tuple(self.flat[self._parameter_slice if variables is self.PARAMETERS else self._input_slice])

    def _prepare(self):
        """Build the model and its initial state if parameters or inputs changed; a ValueError
        names every bad value at once."""
        try:
            if self._built_from != self._snapshot(self.PARAMETERS):
                self._built_from = self._initial_from = None
                self._build_checked()
                self._built_from = self._snapshot(self.PARAMETERS)
            if self._initial_from != self._snapshot(self.INPUTS):
                _raise_all(self._not_finite(self.INPUTS, "input"))
                self.initialize()
                self._initial_from = self._snapshot(self.INPUTS)
                self._stale = self._stale_demand = True
                self._refresh()
        except ValueError as error:
            message = f"{self.instance_name}: {error}"
            if message != self._reported:             # once, however often the host asks
                self.log(message, self._status("error"))
                self._reported = message
            raise

    def checked(self, kind: type) -> object:
        """``kind`` (a parameter dataclass with ``problems()``) from the parameter values of the
        same names; ValueError naming every problem."""
        params = kind(**{f.name: self.values[f.name] for f in fields(kind)})
        _raise_all(params.problems())
        return params

    def _build_checked(self):
        """build(), with the non-finite parameters reported beside the model's own complaints."""
        problems = self._not_finite(self.PARAMETERS, "parameter")
        try:
            self.build()
        except ValueError as error:
            named = [p.split(" = ")[0].split()[-1] for p in problems]
            problems += [p for p in str(error).split("; ") if p.split(" = ")[0] not in named]
        except Exception:                    # a model that cannot even start from NaN
            if not problems:
                raise
        _raise_all(problems)

    def _not_finite(self, variables, what):
        return [f"{what} {var.name} = {self.values[var.name]!r} is not finite" for var in variables
                if var.kind is float and not math.isfinite(self.values[var.name])]

    # --- FMI calls ----------------------------------------------------------------------
    # pythonfmu turns an exception into fmi2Fatal and then releases the Python instance, so the
    # host's next call crashes inside the wrapper; FMI 2.0's fmi2Error cannot be reached, and
    # pythonfmu3 reaches fmi3Error only from doStep. So no call raises: misuse is logged as an
    # error (which names the call and the value), a refused step is refused (``_step_result``),
    # a bad read gives NaN, a bad write is ignored.
    def _misuse(self, message):
        self.log(f"{self.instance_name}: {message}", self._status("error"))

    def _status(self, level: str) -> object:
        return self.STATUS[level]

    def compiled_step(self, package: str, kernel: object, fallback: str) -> object:
        """The compiled step of physics ``package`` (``kernel``: its kernel module, None when
        it could not be imported), declared, when the parameter ``compiled`` asks for it and
        the FMU has one that loads here; else None, with a warning that the slave steps with
        ``fallback`` when one was asked for."""
        if kernel is None or not self.values["compiled"]:
            return None
        library = compiled_library(package)
        if library is None:
            self.warn(f"the compiled step ({COMPILED}) is not in this FMU or does not load here; stepping with "
                      f"{fallback} (same results, slower)")
            return None
        return kernel.declare(library)

    def warn(self, message: str) -> None:
        """Log a warning naming this instance."""
        self.log(f"{self.instance_name}: {message}", self._status("warning"))

    def _entry(self, vr, kind, writing=False):
        """(name, role) of the Real ``vr``; None (logged) for an unknown or non-Real one."""
        entry = self._reals.get(vr)
        if entry is None:
            var = self.vars.get(vr)
            what = f"is {self._kind(var)}, not Real" if var is not None else "does not exist"
            self._misuse(f"{'set' if writing else 'get'}{kind}: value reference {vr} {what}")
        elif writing and entry[1] == "output":
            self._misuse(f"setReal: {entry[0]} (value reference {vr}) is an output; it cannot be set")
            return None
        return entry

    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        if self._phase != "instantiated":
            self._misuse(f"setupExperiment called in {self._phase} mode; it belongs before initialisation")
            return
        self._time = float(start_time)

    def enter_initialization_mode(self) -> None:
        if self._phase != "instantiated":
            self._misuse(f"enterInitializationMode called in {self._phase} mode")
            return
        self._phase = "initialization"

    def _refresh(self, vrs=None):
        """Compute the stale outputs (those among ``vrs`` only, when given) for the current state.
        A failure is logged and leaves NaN: no FMI call raises."""
        if self._initial_from is None:      # no model yet (its set-up failed): nothing to show
            return
        groups = ((self._eager, self._eager_set, "_stale", self.outputs),
                  (self._demand, self._demand_set, "_stale_demand", self.outputs_on_demand))
        for where, members, flag, compute in groups:
            if not getattr(self, flag) or (vrs is not None and members.isdisjoint(vrs)):
                continue
            setattr(self, flag, False)
            try:
                values = list(compute())
                if len(values) != len(members):
                    raise ValueError(f"{compute.__name__}() gave {len(values)} values for {len(members)} outputs")
            except Exception:
                self._misuse(f"computing the outputs failed at t = {self._time:.9g} s\n" + traceback.format_exc())
                values = [math.nan] * len(members)
            if isinstance(where, slice):
                self.flat[where] = values
            else:
                for vr, value in zip(where, values):
                    self.flat[vr] = value

    def _read_plan(self, key):
        """(getter of the values of ``key`` from ``flat``, whether it reads outputs), or None when
        a value reference in it is not a Real (the slow path logs it)."""
        if any(vr not in self._reals for vr in key):
            return None
        pick = itemgetter(*key)
        getter = (lambda flat: [pick(flat)]) if len(key) == 1 else (lambda flat: list(pick(flat)))
        return getter, not (self._eager_set.isdisjoint(key) and self._demand_set.isdisjoint(key))

    def get_real(self, vrs: Sequence[int]) -> list:
        if self._phase in ("instantiated", "initialization"):
            try:
                self._prepare()
            except ValueError:      # logged; exiting initialisation refuses the steps
                pass
        key = tuple(vrs)
        plan = self._reads.get(key)
        if plan is None:
            plan = self._reads[key] = self._read_plan(key) or (None, True)
        getter, outputs = plan
        if outputs and (self._stale or self._stale_demand):
            self._refresh(key)
        if getter is None:
            return self._get_checked(key)
        return getter(self.flat)

    def _get_checked(self, vrs):
        result = []
        for vr in vrs:
            entry = self._reals.get(vr) or self._entry(vr, "Real")
            result.append(math.nan if entry is None else self.flat[vr])
        return result

    def set_real(self, vrs: Sequence[int], values: Sequence[float]) -> None:
        key = tuple(vrs)
        plan = self._writes.get(key)
        if plan is None:
            simple = all(self._reals.get(vr, ("", ""))[1] == "input" for vr in key)
            plan = self._writes[key] = _as_slice(list(key)) if simple else False
        if plan is False:
            self._set_checked(vrs, values)
        elif isinstance(plan, slice):
            self.flat[plan] = values
        else:
            flat = self.flat
            for vr, value in zip(plan, values):
                flat[vr] = value

    def _set_checked(self, vrs, values):
        for vr, value in zip(vrs, values):
            entry = self._reals.get(vr)
            if entry is None or entry[1] == "output":      # misuse: logged by _entry
                self._entry(vr, "Real", writing=True)
                continue
            if entry[1] == "parameter" and self._initialized:
                self._set(next(v for v in self.PARAMETERS if v.name == entry[0]), "parameter", value)
                continue
            self.flat[vr] = float(value)

    def _other(self, vrs, kind, values=None):
        """get/set of Integer, Boolean and String variables, with misuse logged, not raised."""
        result = []
        for i, vr in enumerate(vrs):
            var = self.vars.get(vr)
            if var is None or self._kind(var) != kind:
                what = f"is {self._kind(var)}, not {kind}" if var is not None else "does not exist"
                self._misuse(f"{'set' if values is not None else 'get'}{kind}: value reference {vr} {what}")
                result.append({"Integer": 0, "Boolean": False, "String": ""}[kind])
            elif values is not None:
                if var.setter is None:
                    self._misuse(f"set{kind}: {var.name} (value reference {vr}) cannot be set")
                else:
                    var.setter(values[i])
            else:
                result.append(var.getter())
        return result

    def get_integer(self, vrs: Sequence[int]) -> list:
        return [int(v) for v in self._other(vrs, "Integer")]

    def get_boolean(self, vrs: Sequence[int]) -> list:
        return [bool(v) for v in self._other(vrs, "Boolean")]

    def get_string(self, vrs: Sequence[int]) -> list:
        return [str(v) for v in self._other(vrs, "String")]

    def set_integer(self, vrs: Sequence[int], values: Sequence[int]) -> None:
        self._other(vrs, "Integer", values)

    def set_boolean(self, vrs: Sequence[int], values: Sequence[bool]) -> None:
        self._other(vrs, "Boolean", values)

    def set_string(self, vrs: Sequence[int], values: Sequence[str]) -> None:
        self._other(vrs, "String", values)

    def exit_initialization_mode(self) -> None:
        if self._phase != "initialization":
            self._misuse(f"exitInitializationMode called in {self._phase} mode, not in initialisation")
            return
        try:
            self._prepare()
        except ValueError as error:     # logged as an error; every step is refused with it
            self._failed = f"initialisation failed: {error}"
        self._initialized = True
        self._phase = "step"

    def terminate(self) -> None:
        self._phase = "terminated"

    def _step_refused(self, t, h):
        """Why doStep(t, h) may not run (logged), or None."""
        if self._phase != "step":
            when = "before initialisation has ended" if self._phase != "terminated" else "after terminate"
            return f"doStep at t = {t!r} s called {when}; step refused"
        if not (math.isfinite(h) and h > 0):
            return f"doStep at t = {t!r} s with step size h = {h!r}: h must be > 0 and finite; step refused"
        if not math.isfinite(t) or abs(t - self._time) > 1e-9 * max(1.0, abs(self._time)):
            return (f"doStep at t = {t!r} s, but this instance is at t = {self._time!r} s (a communication "
                    "point must be where the previous step ended); step refused")
        return None

    def do_step(self, current_time: float, step_size: float) -> object:
        refused = self._step_refused(current_time, step_size)
        if refused:
            self._misuse(refused)
            return self._step_result(False, error=True)
        if self._failed is not None:
            self._misuse(f"cannot step, {self._failed}")
            return self._step_result(False, error=True)
        flat = self.flat
        if not (self._real_inputs and math.isfinite(sum(flat[self._input_slice]))):
            for var in self.INPUTS:
                value = self.values[var.name]
                if var.kind is float and not math.isfinite(value):
                    self.log(f"input {var.name} = {value!r} at t = {current_time:.9g} s is not finite; "
                             "step refused", self._status("bad input"))
                    return self._step_result(False, error=True)
        try:
            self.advance(current_time, step_size)
        except StepRejected as error:
            self.log(f"{self.instance_name}: {error}", self._status("discard"))
            return self._step_result(False)
        except Exception:               # a bug: reported in full; the instance refuses every later step
            self._failed = f"the model failed at t = {current_time:.9g} s"
            self._misuse(f"unexpected failure at t = {current_time:.9g} s; every later step is refused\n"
                         + traceback.format_exc())
            return self._step_result(False, error=True)
        self._stale = self._stale_demand = True
        self._time = current_time + step_size
        return self._step_result(True)

    def _get_fmu_state(self):
        return {"flat": list(self.flat), "stale": (self._stale, self._stale_demand), "initialized": self._initialized,
                "phase": self._phase, "time": self._time, "failed": self._failed,
                "built_from": self._built_from, "initial_from": self._initial_from,
                "model": self.model_state() if self.model is not None else None}

    def _set_fmu_state(self, state):
        self.flat[:] = state["flat"]
        self._stale, self._stale_demand = state["stale"]
        if state["built_from"] is not None and self._built_from != state["built_from"]:
            self.build()
        self._built_from, self._initial_from = state["built_from"], state["initial_from"]
        if state["model"] is not None:
            self.restore_model_state(pickle.loads(pickle.dumps(state["model"])))
        self._initialized = state["initialized"]
        self._phase, self._time, self._failed = state["phase"], state["time"], state["failed"]

    @staticmethod
    def _fmu_state_to_bytes(state):
        return pickle.dumps(state)

    @staticmethod
    def _fmu_state_from_bytes(data):
        return pickle.loads(data)
