"""An FMI 2.0 co-simulation FMU driven through fmpy, behind the small interface the
algorithms use (``set``, ``get``, ``do_step``, ``get_state``/``set_state``/``free_state``).

Every call's status is checked here; the FMU's log messages are collected per instance so
that an error names what the FMU said. After fmi2Fatal nothing more is called on the
instance (FMI 2.0 §2.1.3), not even terminate or free.
"""
import atexit
import ctypes
import os
import shutil
from ctypes import byref, c_double, c_uint
from pathlib import Path
from typing import Sequence

import fmpy
import numpy as np
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.logging import addLoggerProxy

from cosim_master.errors import SlaveError

_STATUS = ["ok", "warning", "discard", "error", "fatal", "pending"]
_LIVE = {}        # instance name → FmuSlave receiving its messages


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


_EXTRACTED = {}   # FMU file → (its modification time and size, the folder it is unpacked in)


def _extracted(path):
    """The folder ``path`` is unpacked in, once per process and file version: instances share
    it (one shared library loaded, not one per instance); removed when the process exits."""
    stat = os.stat(path)
    key = (stat.st_mtime_ns, stat.st_size)
    known = _EXTRACTED.get(path)
    if known is None or known[0] != key:
        _EXTRACTED[path] = (key, fmpy.extract(path))
    return _EXTRACTED[path][1]


@atexit.register
def _at_exit():
    _release_pythonfmu_libraries()
    for _, folder in _EXTRACTED.values():
        shutil.rmtree(folder, ignore_errors=True)


def _release_pythonfmu_libraries():
    """Work around an exit crash in pythonfmu 0.7.0's wrapper ("corrupted double-linked
    list", rc 134). Its library cannot be unloaded (C++ unique symbols), so it stays until the
    process exits; the C++ exit handlers then destroy its static ``pyState`` pointer, and
    afterwards the library's destructor (``finalizePythonInterpreter``) resets that destroyed
    pointer and frees its object a second time (found with valgrind). Calling
    ``finalizePythonInterpreter`` here, while Python still runs and no instance is left,
    empties the pointer first (an instance still alive holds its own reference), so both later
    steps find nothing to free. Only libraries still
    loaded are touched (RTLD_NOLOAD)."""
    try:
        with open("/proc/self/maps", encoding="utf-8") as maps:
            paths = {line.split(None, 5)[5].strip() for line in maps if len(line.split(None, 5)) == 6}
    except OSError:
        return
    for path in sorted(p for p in paths if p.endswith(fmpy.sharedLibraryExtension) and "/binaries/" in p):
        try:
            library = ctypes.CDLL(path, mode=os.RTLD_NOLOAD)
        except OSError:
            continue
        if hasattr(library, "finalizePythonInterpreter"):
            library.finalizePythonInterpreter()


def read_model(path: Path | str) -> "fmpy.model_description.ModelDescription":
    """fmpy's model description of an FMU (FMI 2.0 or 3.0)."""
    return fmpy.read_model_description(str(path))


def kind(variable: object) -> str:
    """A variable's type as one of the master's four kinds, FMI 2.0's names: Real, Integer,
    Boolean, String (FMI 3.0's Float64 is Real, its integer types are Integer)."""
    return _KINDS.get(variable.type, variable.type)


_KINDS = {"Real": "Real", "Float64": "Real", "Float32": "Real", "Boolean": "Boolean", "String": "String",
          "Integer": "Integer", "Enumeration": "Integer", "Int64": "Integer", "Int32": "Integer", "Int16": "Integer",
          "Int8": "Integer", "UInt64": "Integer", "UInt32": "Integer", "UInt16": "Integer", "UInt8": "Integer"}


def _unloadable(folder, identifier, platform=fmpy.platform):
    """Why the unpacked FMU in ``folder`` cannot be loaded safely here, or None: no binary for
    this platform, or a pythonfmu FMU without the Python module its wrapper runs (the wrapper
    then dereferences a null class and crashes the host)."""
    folder = Path(folder)
    binary = folder / "binaries" / platform / (identifier + fmpy.sharedLibraryExtension)
    if not binary.is_file():
        platforms = sorted(p.name for p in (folder / "binaries").iterdir()) if (folder / "binaries").is_dir() else []
        fix = "compile one from the C sources it carries (fmpy compile FILE.fmu)" \
            if any((folder / "sources").glob("*.c")) else f"rebuild it for {platform}"
        return f"has no binary for this platform ({platform}; it has {', '.join(platforms) or 'none'}): {fix}"
    module = folder / "resources" / "slavemodule.txt"
    if module.is_file():
        name = module.read_text(encoding="utf-8").strip()
        if not (folder / "resources" / f"{name}.py").is_file():
            return (f"is a pythonfmu FMU whose module resources/{name}.py is missing (named in "
                    "resources/slavemodule.txt): rebuild it")
    return None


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
    """One instance of an FMI 2.0 FMU (``fmi3.Fmu3Slave``: FMI 3.0). ``model`` is fmpy's
    ModelDescription; values are set and read by variable name. ``log`` receives (instance,
    status, message) of every FMU message."""
    PLATFORM = fmpy.platform
    FMI3 = False
    RAW = ("fmi2GetReal", "fmi2SetReal", "fmi2DoStep")     # the hot path's FMI functions, called directly
    # operation → (the FMI call, fmpy's method) of the FMU-state calls
    STATE_CALLS = {"get": ("fmi2GetFMUstate", "getFMUState"), "set": ("fmi2SetFMUstate", "setFMUState"),
                   "free": ("fmi2FreeFMUstate", "freeFMUState"),
                   "serialize": ("fmi2SerializeFMUstate", "serializeFMUstate"),
                   "deserialize": ("fmi2DeSerializeFMUstate", "deSerializeFMUstate")}

    def __init__(self, path, name, model=None, log=None):
        self.path, self.name = str(path), name
        self.model = model or read_model(self.path)
        if self.model.coSimulation is None:
            raise SlaveError(name, "load", None, [f"{path} is not a co-simulation FMU"])
        self.variables = {v.name: v for v in self.model.modelVariables}
        self.capabilities = self.model.coSimulation
        self.messages = []
        self.dead = False
        self._log = log
        self._unzipped = _extracted(self.path)
        problem = _unloadable(self._unzipped, self.capabilities.modelIdentifier, self.PLATFORM)
        if problem:
            raise SlaveError(name, "load", None, [f"{path} {problem}"])
        _LIVE[name] = self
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

    def _instantiate(self):
        self._fmu = FMU2Slave(guid=self.model.guid, unzipDirectory=self._unzipped,
                              modelIdentifier=self.capabilities.modelIdentifier, instanceName=self.name)
        self._call("instantiate", None, self._fmu.instantiate, callbacks=_CALLBACKS, loggingOn=True)
        functions = getattr(self._fmu, "_functions", {})   # fmpy's raw FMI functions, no per-call arrays
        self._raw = tuple(functions.get(f) for f in self.RAW)

    def receive(self, status: int, text: str) -> None:
        self.messages.append((status, text))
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
            self._fail(call, time, error.status, str(error))
        except Exception as error:             # instantiate raises a plain Exception
            said = [m.removeprefix(f"{self.name}: ") for _, m in self.messages[logged:]]
            raise SlaveError(self.name, call, time, said or [str(error)]) from None
        if any(status >= 3 for status, _ in self.messages[logged:]):
            self._fail(call, time, 3)
        return result

    def _fail(self, call, time, status, detail=None):
        """Raise the SlaveError of a call that returned ``status`` (> warning)."""
        fatal = status >= 4
        self.dead = self.dead or fatal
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
            refs = self._refs[key] = Refs([self.variables[n].valueReference for n in names])
        return refs

    def set_start_values(self, values: dict, time: float | None = None) -> None:
        """Set parameters or inputs of any type by name (before or during initialisation)."""
        for name, value in values.items():
            v = self.variables[name]
            setter = {"Real": self._fmu.setReal, "Integer": self._fmu.setInteger,
                      "Boolean": self._fmu.setBoolean, "String": self._fmu.setString}[v.type]
            value = {"Real": float, "Integer": int, "Boolean": bool, "String": str}[v.type](value)
            self._call(f"set {name} = {value!r}", time, setter, [v.valueReference], [value])

    def get_values(self, names: Sequence[str]) -> dict:
        """Values of any type by name, as a dict."""
        out = {}
        for name in names:
            v = self.variables[name]
            getter = {"Real": self._fmu.getReal, "Integer": self._fmu.getInteger,
                      "Boolean": self._fmu.getBoolean, "String": self._fmu.getString}[v.type]
            out[name] = self._call(f"get {name}", None, getter, [v.valueReference])[0]
        return out

    def set_real(self, refs: Refs, values: Sequence[float], time: float | None = None) -> None:
        """Set the Real variables of a ``refs`` handle (``values`` may be its ``view``, filled)."""
        if self.dead:
            self._alive(self.RAW[1], time)
        if values is not refs.view:
            refs.view[:] = values
        status = self._transfer(1, refs, time)
        if status > 1:
            self._fail(self.RAW[1], time, status)

    def get_real(self, refs: Refs, time: float | None = None) -> np.ndarray:
        """Values (a new array) of the Real variables of a ``refs`` handle."""
        if self.dead:
            self._alive(self.RAW[0], time)
        status = self._transfer(0, refs, time)
        if status > 1:
            self._fail(self.RAW[0], time, status)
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
            self._fail("fmi2DoStep", t, status)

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
        if _LIVE.get(self.name) is self:
            del _LIVE[self.name]
