"""An FMI 2.0 co-simulation FMU driven through fmpy, behind the small interface the
algorithms use (``set``, ``get``, ``do_step``, ``get_state``/``set_state``/``free_state``).

Every call's status is checked here; the FMU's log messages are collected per instance so
that an error names what the FMU said. After fmi2Fatal nothing more is called on the
instance (FMI 2.0 §2.1.3), not even terminate or free.
"""
import threading
from ctypes import byref, c_double, c_uint
from pathlib import Path
from typing import Callable, NamedTuple, NoReturn, Sequence

import fmpy
import numpy as np
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.logging import addLoggerProxy

from cosim_master.errors import SlaveError
from cosim_master.fmi.interface import FmuInterface
from cosim_master.fmi.unpacked import unloadable, unpacked

_STATUS = ["ok", "warning", "discard", "error", "fatal", "pending"]
_LIVE = {}        # FMU instance name → FmuSlave receiving its messages
_NAMING = threading.Lock()


def _unique(name: str) -> str:
    """An FMU instance name no live instance of this process has (name, name#2, ...): runs in
    threads may name their instances alike, and messages are routed by this name."""
    candidate, n = name, 1
    while candidate in _LIVE:
        n += 1
        candidate = f"{name}#{n}"
    return candidate


def _dispatch(component, instance, status, category, message):
    slave = _LIVE.get(instance.decode("utf-8", "replace"))
    if slave is not None:
        slave.receive(status, message.decode("utf-8", "replace"))


# fmpy's logger proxy keeps one process-wide pointer to the Python logger, so there is one
# logger for every instance, alive as long as the process, dispatching by instance name.
_CALLBACKS = fmi2CallbackFunctions()
_CALLBACKS.logger = fmi2CallbackLoggerTYPE(_dispatch)
_CALLBACKS.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
_CALLBACKS.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
addLoggerProxy(byref(_CALLBACKS))


class FastPort(NamedTuple):
    """What a caller that drives the hot path itself (the compiled core) needs of an instance:
    the FMI component, the raw get-Real, set-Real and doStep functions, their FMI names in
    that order, and whether they take FMI 3.0's arguments. A status above warning that such a
    caller gets goes back through ``FmuSlave.fail``."""
    component: object
    get: object
    set: object
    step: object
    calls: tuple
    fmi3: bool


class Refs:
    """Value references of some Real variables with a preallocated ctypes buffer and a numpy
    view of it (hot path: values go in and out without conversion)."""
    __slots__ = ("vr", "n", "buffer", "view")

    def __init__(self, refs):
        self.n = len(refs)
        self.vr = (c_uint * self.n)(*refs)
        self.buffer = (c_double * self.n)()
        self.view = np.frombuffer(self.buffer) if self.n else np.zeros(0)


class FmuSlave:
    """One instance of an FMI 2.0 FMU (``fmi3_slave.Fmu3Slave``: FMI 3.0). ``interface`` is the
    FMU's FmuInterface (read from the file when not given); values are set and read by
    variable name. ``log`` receives (instance, status, message) of every FMU message."""
    PLATFORM = fmpy.platform
    FMI3 = False
    RAW = ("fmi2GetReal", "fmi2SetReal", "fmi2DoStep")     # the hot path's FMI functions, called directly
    # operation → (the FMI call, fmpy's method) of the FMU-state calls
    STATE_CALLS = {"get": ("fmi2GetFMUstate", "getFMUState"), "set": ("fmi2SetFMUstate", "setFMUState"),
                   "free": ("fmi2FreeFMUstate", "freeFMUState"),
                   "serialize": ("fmi2SerializeFMUstate", "serializeFMUstate"),
                   "deserialize": ("fmi2DeSerializeFMUstate", "deSerializeFMUstate")}

    def __init__(self, path: Path | str, name: str, interface: FmuInterface | None = None,
                 log: Callable | None = None):
        self.path, self.name = str(path), name
        self.interface = interface or FmuInterface.read(self.path)
        self.capabilities = self.interface.model.coSimulation
        if self.capabilities is None:
            raise SlaveError(name, "load", None, [f"{path} is not a co-simulation FMU"])
        self.messages = []
        self._logged_errors = 0              # errors logged since a call last looked (FMUs that cannot return one)
        self.dead = False
        self._log = log
        self._unzipped = unpacked(self.path)
        problem = unloadable(self._unzipped, self.capabilities.modelIdentifier, self.PLATFORM)
        if problem:
            raise SlaveError(name, "load", None, [f"{path} {problem}"])
        with _NAMING:
            self.instance_name = _unique(name)
            _LIVE[self.instance_name] = self
        self._instantiated = False
        try:
            self._instantiate()
        except SlaveError:
            self.close()
            raise
        self._instantiated = True
        self._mode = "instantiated"          # → "initialization" → "step"
        self._refs = {}
        self._reported = len(self.messages)
        self._component = self._fmu.component

    @property
    def fast_port(self) -> FastPort | None:
        """The raw hot-path functions (None when this fmpy gives none)."""
        if None in self._raw:
            return None
        return FastPort(self._component, *self._raw, self.RAW, self.FMI3)

    def _instantiate(self):
        self._fmu = FMU2Slave(guid=self.interface.model.guid, unzipDirectory=self._unzipped,
                              modelIdentifier=self.capabilities.modelIdentifier, instanceName=self.instance_name)
        self._call("instantiate", None, self._fmu.instantiate, callbacks=_CALLBACKS, loggingOn=True)
        functions = getattr(self._fmu, "_functions", {})   # fmpy's raw FMI functions, no per-call arrays
        self._raw = tuple(functions.get(f) for f in self.RAW)

    def receive(self, status: int, text: str) -> None:
        if self.instance_name != self.name and text.startswith(f"{self.instance_name}: "):
            text = f"{self.name}: " + text[len(self.instance_name) + 2:]      # the run's name for it
        self.messages.append((status, text))
        if status >= 3:
            self._logged_errors += 1
        if self._log is not None:
            self._log(self.name, _STATUS[status] if status < len(_STATUS) else str(status), text)

    def _alive(self, call, time):
        """FMI 2.0 allows no call after fmi2Fatal: refuse it here, naming the call."""
        if self.dead:
            raise SlaveError(self.name, call, time, ["the instance stopped after a fatal error"], fatal=True)

    def _call(self, call, time, function, *args, **kwargs):
        """One FMI call; a status above warning, or an error the FMU logged during the call
        (FMUs that cannot return fmi2Error log it), raises SlaveError."""
        self._alive(call, time)
        logged = len(self.messages)
        try:
            result = function(*args, **kwargs)
        except FMICallException as error:
            self.fail(call, time, error.status, str(error))
        except Exception as error:             # instantiate raises a plain Exception
            said = [m.removeprefix(f"{self.name}: ") for _, m in self.messages[logged:]]
            raise SlaveError(self.name, call, time, said or [str(error)]) from None
        self._logged_errors = 0
        if any(status >= 3 for status, _ in self.messages[logged:]):
            self.fail(call, time, 3)
        return result

    def check_logged(self, call: str, time: float | None) -> None:
        """Fail ``call`` if the FMU logged an error since the last check: FMUs that cannot
        return fmi2Error (pythonfmu) report misuse, e.g. a read of a value reference they do not
        have, only in their log, and the value they give is no value."""
        if self._logged_errors:
            self._logged_errors = 0
            self.fail(call, time, 3)

    def fail(self, call: str, time: float | None, status: int, detail: str | None = None) -> NoReturn:
        """Raise the SlaveError of ``call`` that returned ``status`` (> warning), with what the FMU said."""
        fatal = status >= 4
        self.dead = self.dead or fatal
        self._logged_errors = 0                    # what it logged is said with this failure
        recent = self.messages[self._reported:]
        self._reported = len(self.messages)
        said = [m for s, m in recent if s >= 2] or [m for _, m in recent]
        said = [m.removeprefix(f"{self.name}: ") for m in said]
        raise SlaveError(self.name, call, time, said or [detail or f"status {_STATUS[min(status, 5)]}"],
                         fatal=fatal) from None

    # --- variables --------------------------------------------------------------------------
    def refs(self, names: Sequence[str]) -> Refs:
        """A handle for the Real variables ``names`` (cached per tuple of names)."""
        key = tuple(names)
        refs = self._refs.get(key)
        if refs is None:
            refs = self._refs[key] = Refs([self.interface[n].value_reference for n in names])
        return refs

    def set_start_values(self, values: dict, time: float | None = None) -> None:
        """Set parameters or inputs of any type by name (before or during initialisation)."""
        for name, value in values.items():
            v = self.interface[name]
            setter = {"Real": self._fmu.setReal, "Integer": self._fmu.setInteger,
                      "Boolean": self._fmu.setBoolean, "String": self._fmu.setString}[v.type]
            value = {"Real": float, "Integer": int, "Boolean": bool, "String": str}[v.type](value)
            self._call(f"set {name} = {value!r}", time, setter, [v.value_reference], [value])

    def get_values(self, names: Sequence[str]) -> dict:
        """Values of any type by name, as a dict."""
        out = {}
        for name in names:
            v = self.interface[name]
            getter = {"Real": self._fmu.getReal, "Integer": self._fmu.getInteger,
                      "Boolean": self._fmu.getBoolean, "String": self._fmu.getString}[v.type]
            out[name] = self._call(f"get {name}", None, getter, [v.value_reference])[0]
        return out

    def set_real(self, refs: Refs, values: Sequence[float], time: float | None = None) -> None:
        """Set the Real variables of a ``refs`` handle (``values`` may be its ``view``, filled)."""
        if self.dead:
            self._alive(self.RAW[1], time)
        if values is not refs.view:
            refs.view[:] = values
        status = self._transfer(1, refs, time)
        if status > 1:
            self.fail(self.RAW[1], time, status)

    def get_real(self, refs: Refs, time: float | None = None) -> np.ndarray:
        """Values (a new array) of the Real variables of a ``refs`` handle."""
        if self.dead:
            self._alive(self.RAW[0], time)
        status = self._transfer(0, refs, time)
        if status > 1 or self._logged_errors:
            self.fail(self.RAW[0], time, max(status, 3))
        return refs.view.copy()

    def _transfer(self, which, refs, time):
        """The status of the raw get (0) or set (1) of ``refs``'s buffer (an fmpy without raw
        functions: its checked wrapper, which raises, so the status is 0)."""
        raw = self._raw[which]
        if raw is None:
            self._call(self.RAW[which], time, getattr(self._fmu, self.RAW[which]), self._component, refs.vr,
                       refs.n, refs.buffer)
            return 0
        return raw(self._component, refs.vr, refs.n, refs.buffer)

    # --- life cycle ---------------------------------------------------------------------------
    def setup(self, start: float, stop: float | None = None) -> None:
        self._call("fmi2SetupExperiment", start, self._fmu.setupExperiment, startTime=start, stopTime=stop)

    def enter_initialization(self, time: float) -> None:
        self._call("fmi2EnterInitializationMode", time, self._fmu.enterInitializationMode)
        self._mode = "initialization"

    def exit_initialization(self, time: float) -> None:
        try:
            self._call("fmi2ExitInitializationMode", time, self._fmu.exitInitializationMode)
        except SlaveError as error:
            if not error.fatal:          # it left initialisation (and logged why it cannot go on):
                self._mode = "step"      # close() terminates it before freeing, as FMI asks
            raise
        self._mode = "step"

    def do_step(self, t: float, h: float) -> None:
        """Advance from t by h; raises SlaveError on discard (the caller may retry) or worse."""
        if self.dead:
            self._alive("fmi2DoStep", t)
        step = self._raw[2]
        if step is None:
            return self._call("fmi2DoStep", t, self._fmu.doStep, currentCommunicationPoint=t, communicationStepSize=h)
        status = step(self._component, t, h, 1)
        if status > 1:
            self.fail("fmi2DoStep", t, status)

    @property
    def can_get_state(self) -> bool:
        return bool(self.capabilities.canGetAndSetFMUstate)

    def _state_call(self, operation, *args):
        call, method = self.STATE_CALLS[operation]
        return self._call(call, None, getattr(self._fmu, method), *args)

    def get_state(self) -> object:
        return self._state_call("get")

    def set_state(self, state: object) -> None:
        self._state_call("set", state)

    def free_state(self, state: object) -> None:
        self._state_call("free", state)

    def serialize_state(self, state: object) -> bytes:
        return bytes(self._state_call("serialize", state))

    def deserialize_state(self, data: bytes) -> object:
        return self._state_call("deserialize", data)

    def close(self) -> None:
        """Terminate (from step mode only, as FMI allows) and free the instance, both skipped
        after a fatal error (its unpacked files stay for the next instance)."""
        if self._instantiated and not self.dead:
            if self._mode == "step":
                try:
                    self._fmu.terminate()
                except FMICallException:
                    pass
            self._fmu.freeInstance()
        self._instantiated = False
        if _LIVE.get(getattr(self, "instance_name", None)) is self:
            del _LIVE[self.instance_name]
