"""The adapter between a plain model and FMI co-simulation, shared by every FMU of this project
and by both FMI versions: ``fmi2.Binding`` (pythonfmu) and ``fmi3.Binding`` (pythonfmu3) only
declare the variables and name the statuses, and ``compose`` makes an FMU class of a slave
with either. The hot path and the FMU state are in ``access``.

A slave declares its variables (name, unit, start, description, dependencies) and implements
``build`` (parameters → model), ``initialize`` (inputs → initial state), ``advance`` (one
communication step) and ``outputs``. This module does the FMI side once: registration,
outputs that follow inputs and parameters during initialisation, mode checks, and error
reporting within what pythonfmu 0.7.0 allows (it has no fmi2Error, and its fmi2Fatal path logs
with a NULL category that aborts some hosts): a bad set-up is logged as an error when
initialisation ends and every later step is refused with it (fmi2Discard); a bad step is
logged and discarded.
"""
import math
import sys
import traceback
from dataclasses import fields
from typing import Sequence

from .access import FastAccess
from .kernels import COMPILED, compiled_library
from .variables import MissingDependency, StepRejected, Values

_CLASSES = {}


def _raise_all(problems):
    if problems:
        raise ValueError("; ".join(problems))


def _drop_repeated_path(resources):
    """pythonfmu's wrapper puts the resources folder at the front of sys.path for every
    instance: keep one entry per folder, so sys.path does not grow with each instance."""
    if resources and sys.path.count(resources) > 1:
        sys.path.remove(resources)


class ModelSlave(FastAccess):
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
        self._refused_call = None         # a call refused since the last doStep, which refuses the next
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
        self._plan_access()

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
        except MissingDependency:
            raise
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
    # error (which names the call and the value), a bad read gives NaN, a bad write is ignored,
    # and the next doStep is refused naming it (``_step_result``: fmi2Discard, fmi3Error).
    def _misuse(self, message, answered_next_step=True):
        """Log a refused call as an error. pythonfmu returns OK from every call but doStep, so the
        next doStep is refused too (fmi2Discard, fmi3Error), naming this call: a host that logs
        nothing still learns that a value it set or read was not taken."""
        self.log(f"{self.instance_name}: {message}", self._status("error"))
        if answered_next_step and self._refused_call is None:
            self._refused_call = message.split("\n")[0]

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

    def _get_checked(self, vrs):
        result = []
        for vr in vrs:
            entry = self._reals.get(vr) or self._entry(vr, "Real")
            result.append(math.nan if entry is None else self.flat[vr])
        return result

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
        except MissingDependency:       # logged; a unit that can never run: Fatal, which every host fails on
            raise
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
        earlier, self._refused_call = self._refused_call, None
        refused = self._step_refused(current_time, step_size)
        if earlier is not None:
            self._misuse(f"doStep at t = {current_time!r} s refused: an earlier call was refused and its value not "
                         f"taken ({earlier})", answered_next_step=False)
        if refused:
            self._misuse(refused, answered_next_step=False)
        if earlier is not None or refused:
            return self._step_result(False, error=True)
        if self._failed is not None:
            self._misuse(f"cannot step, {self._failed}", answered_next_step=False)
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
                         + traceback.format_exc(), answered_next_step=False)
            return self._step_result(False, error=True)
        self._stale = self._stale_demand = True
        self._time = current_time + step_size
        return self._step_result(True)


def compose(slave: type, binding: type) -> type:
    """The FMU class of ``slave`` (a direct ModelSlave subclass) with ``binding`` (fmi2.Binding
    or fmi3.Binding), made once per process and binding: pythonfmu 0.7.0 runs the FMU's entry
    module again for every instance, and a class made each time would be a new class per
    instance (gantry_cosim/fmu_builder.py). The slave's attributes go into a Binding subclass,
    so the MRO is one class shorter than with the slave as a base: the wrapper leaks a little
    of every MRO it inspects, per instance."""
    made = _CLASSES.get((slave, binding))
    if made is None:
        if slave.__bases__ != (ModelSlave,):
            raise TypeError(f"{slave.__name__} must subclass ModelSlave directly")
        attributes = {k: v for k, v in vars(slave).items() if k not in ("__dict__", "__weakref__")}
        made = _CLASSES[(slave, binding)] = type(slave.__name__, (binding,), attributes)
    return made
