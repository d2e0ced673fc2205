"""An FMI 3.0 co-simulation FMU driven through fmpy's FMI 3 API, behind the interface of
``slave.FmuSlave`` (the algorithms cannot tell the versions apart): Float64 for Real, the
start and stop time passed on entering initialisation (FMI 3.0 has no setupExperiment), and
fmi3Error, which FMI 3.0 FMUs can return, reported like any status above warning."""
from ctypes import byref, c_bool, c_double
from typing import Sequence

import fmpy
from fmpy.fmi3 import FMU3Slave

from cosim_master.fmi.fmi2_slave import FmuSlave

_SETTERS = {"Float64": "setFloat64", "Float32": "setFloat32", "Int32": "setInt32", "Int64": "setInt64",
            "Boolean": "setBoolean", "String": "setString"}
_CONVERT = {"Real": float, "Integer": int, "Boolean": bool, "String": str}


class Fmu3Slave(FmuSlave):
    """One instance of an FMI 3.0 co-simulation FMU."""
    PLATFORM = fmpy.platform_tuple
    FMI3 = True
    RAW = ("fmi3GetFloat64", "fmi3SetFloat64", "fmi3DoStep")
    STATE_CALLS = {"get": ("fmi3GetFMUState", "getFMUState"), "set": ("fmi3SetFMUState", "setFMUState"),
                   "free": ("fmi3FreeFMUState", "freeFMUState"),
                   "serialize": ("fmi3SerializeFMUState", "serializeFMUState"),
                   "deserialize": ("fmi3DeserializeFMUState", "deserializeFMUState")}

    def _instantiate(self):
        self._fmu = FMU3Slave(guid=self.interface.model.guid, unzipDirectory=self._unzipped,
                              modelIdentifier=self.capabilities.modelIdentifier, instanceName=self.instance_name)
        self._call("fmi3InstantiateCoSimulation", None, self._fmu.instantiate, loggingOn=True,
                   logMessage=lambda environment, status, category, message: self.receive(
                       status, message.decode("utf-8", "replace")))
        self._raw = tuple(self._fmu._functions.get(f) for f in self.RAW)
        self._step_flags = (c_bool(), c_bool(), c_bool(), c_double())
        self._experiment = (0.0, None)

    def set_start_values(self, values: dict, time: float | None = None) -> None:
        for name, value in values.items():
            v = self.interface[name]
            setter = getattr(self._fmu, _SETTERS[v.type])
            value = _CONVERT[v.kind](value)
            self._call(f"set {name} = {value!r}", time, setter, [v.value_reference], [value])

    def get_values(self, names: Sequence[str]) -> dict:
        out = {}
        for name in names:
            v = self.interface[name]
            getter = getattr(self._fmu, "get" + _SETTERS[v.type][3:])
            out[name] = self._call(f"get {name}", None, getter, [v.value_reference])[0]
        return out

    def _transfer(self, which, refs, time):
        return self._raw[which](self._component, refs.vr, refs.n, refs.buffer, refs.n)

    def setup(self, start: float, stop: float | None = None) -> None:
        self._experiment = (start, stop)

    def enter_initialization(self, time: float) -> None:
        start, stop = self._experiment
        self._call("fmi3EnterInitializationMode", time, self._fmu.enterInitializationMode, startTime=start,
                   stopTime=stop)
        self._mode = "initialization"

    def do_step(self, t: float, h: float) -> None:
        if self.dead:
            self._alive("fmi3DoStep", t)
        event, terminate, early, last = self._step_flags
        status = self._raw[2](self._component, t, h, True, byref(event), byref(terminate), byref(early),
                              byref(last))
        if status > 1:
            self.fail("fmi3DoStep", t, status)
        if terminate.value:
            self.fail("fmi3DoStep", t, 3, "the FMU asked to terminate the simulation")
