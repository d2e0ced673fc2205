"""The FMI 3.0 binding (pythonfmu3 0.3.4): variables as Float64/Int32/Boolean with their
units, the independent variable ``time``, fmi3Error from doStep for bad inputs and misuse
(FMI 2.0 can only discard). An FMU class is ``slave_class(Slave)``, as for FMI 2.0; the entry
module names it in a ``class Name(slave_class(Slave), Fmi3Slave)`` line with this module's
``Binding`` imported as Fmi3Slave, the pattern by which pythonfmu3 finds the class."""
from typing import Sequence

from pythonfmu3 import Fmi3Slave
from pythonfmu3.enums import Fmi3Causality, Fmi3Initial, Fmi3Status, Fmi3Variability
from pythonfmu3.fmi3slave import Fmi3StepResult
from pythonfmu3.unit import Unit
from pythonfmu3.variables import Boolean, Float64, Int32

from .semantics import ModelSlave, compose
from .variables import UNITS

_CAUSALITY = {"parameter": (Fmi3Causality.parameter, Fmi3Variability.fixed),
              "input": (Fmi3Causality.input, Fmi3Variability.continuous),
              "output": (Fmi3Causality.output, Fmi3Variability.continuous)}
_STATUS = {"ok": Fmi3Status.ok, "warning": Fmi3Status.warning, "discard": Fmi3Status.discard,
           "bad input": Fmi3Status.error, "error": Fmi3Status.error}
_KINDS = {Float64: "Real", Int32: "Integer", Boolean: "Boolean"}
_ACCEPTED = Fmi3StepResult()
_DISCARDED = Fmi3StepResult(status=Fmi3Status.discard)
_FAILED = Fmi3StepResult(status=Fmi3Status.error)


class Binding(ModelSlave, Fmi3Slave):
    """A ModelSlave as a pythonfmu3 FMI 3.0 co-simulation slave."""
    STATUS = _STATUS

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name in ("description", "author", "default_experiment"):   # pythonfmu3 resets them per instance
            setattr(self, name, getattr(type(self), name, None))
        specs = self.PARAMETERS + self.INPUTS + self.OUTPUTS
        used = sorted({v.unit for v in specs if v.kind is float} - {"1"})
        self.register_units([Unit(name, **UNITS[name]) for name in used])
        self._time_reference = len(self.flat)
        self.flat.append(self._time)
        self._reals[self._time_reference] = ("time", "independent")
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous, description="simulation time [s]",
                                       getter=lambda: self._time))

    def _declare(self, var, role, getter, setter):
        causality, variability = _CAUSALITY[role]
        kind = {float: Float64, int: Int32, bool: Boolean}[var.kind]
        options = dict(causality=causality, variability=variability, description=var.description or None,
                       getter=getter)
        if var.kind is float and var.unit != "1":
            options["unit"] = var.unit
        if role == "output":
            options["initial"] = Fmi3Initial.calculated
        else:
            options.update(setter=setter, start=var.kind(var.start))
        self.register_variable(kind(var.name, **options))

    @staticmethod
    def _step_result(accepted, error=False):
        return _ACCEPTED if accepted else (_FAILED if error else _DISCARDED)

    @staticmethod
    def _kind(var):
        return _KINDS.get(type(var), type(var).__name__)

    def do_step(self, current_time: float, step_size: float) -> Fmi3StepResult:
        result = super().do_step(current_time, step_size)
        self.flat[self._time_reference] = self._time
        return result

    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        super().setup_experiment(start_time, stop_time, tolerance)
        self.flat[self._time_reference] = self._time

    # FMI 3.0's names for the FMI 2.0 calls the base implements
    def get_float64(self, vrs: Sequence[int]) -> list:
        return self.get_real(vrs)

    def set_float64(self, vrs: Sequence[int], values: Sequence[float]) -> None:
        self.set_real(vrs, values)

    def get_int32(self, vrs: Sequence[int]) -> list:
        return self.get_integer(vrs)

    def set_int32(self, vrs: Sequence[int], values: Sequence[int]) -> None:
        self.set_integer(vrs, values)

    def get_int64(self, vrs: Sequence[int]) -> list:
        return self.get_integer(vrs)

    def set_int64(self, vrs: Sequence[int], values: Sequence[int]) -> None:
        self.set_integer(vrs, values)


def slave_class(slave: type) -> type:
    """The FMI 3.0 FMU class of ``slave`` (``semantics.compose``)."""
    return compose(slave, Binding)
