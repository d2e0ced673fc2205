"""One FMU's interface, read once from its model description: every variable by name with its
kind, unit, causality, variability, value reference and start value (FMI 2.0 and 3.0 alike),
and the unit definitions. The scenario checks, the slaves, the export and the describe tables
all use this one index instead of scanning fmpy's variable list."""
from pathlib import Path
from typing import NamedTuple

import fmpy

# FMI 2.0 and 3.0 type names → the master's four kinds (FMI 2.0's names)
_KINDS = {"Real": "Real", "Float64": "Real", "Float32": "Real", "Boolean": "Boolean", "String": "String",
          "Integer": "Integer", "Enumeration": "Integer", "Int64": "Integer", "Int32": "Integer", "Int16": "Integer",
          "Int8": "Integer", "UInt64": "Integer", "UInt32": "Integer", "UInt16": "Integer", "UInt8": "Integer"}
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
_CONVERT = {"Real": float, "Integer": int, "Boolean": lambda s: str(s).strip().lower() in ("true", "1"),
            "String": str}


def value_of(type_name: str, text: str) -> object:
    """The value of ``text`` (a start value, an SSP or OSP value) as a value of the FMI type
    ``type_name`` (Real, Float64, Int32, Boolean, ...); KeyError for a type that is not one of
    the four kinds, ValueError for text that is not such a value."""
    return _CONVERT[_KINDS[type_name]](text)


def kind(variable: object) -> str:
    """A variable's type as one of the master's four kinds: Real, Integer, Boolean, String
    (FMI 3.0's Float64 is Real, its integer types are Integer)."""
    return _KINDS.get(variable.type, variable.type)


class Variable(NamedTuple):
    """One model variable: ``type`` the FMI type name (Real, Float64, Int32, ...), ``kind``
    the master's kind of it, ``unit`` its unit or its declared type's ("" for none), ``start``
    its start value as the model description writes it (None without one)."""
    name: str
    kind: str
    type: str
    unit: str
    causality: str
    variability: str
    value_reference: int
    start: object
    description: str


def _variable(v) -> Variable:
    unit = v.unit or (v.declaredType.unit if v.declaredType else None) or ""
    return Variable(v.name, kind(v), v.type, unit, v.causality, v.variability, v.valueReference, v.start,
                    v.description or "")


class FmuInterface:
    """The variables of one FMU by name (``variables``, in model-description order), its
    output dependencies (``dependencies``: output name → indices, None when undeclared) and
    unit definitions; ``model`` is fmpy's ModelDescription."""

    def __init__(self, model: object):
        self.model = model
        self.fmi3 = model.fmiVersion.startswith("3")
        self.variables = {v.name: _variable(v) for v in model.modelVariables}
        self.dependencies = {u.variable.name: u.dependencies for u in model.outputs}
        self._units = {u.name: u for u in model.unitDefinitions}

    @classmethod
    def read(cls, path: Path | str) -> "FmuInterface":
        """The interface of the FMU file at ``path`` (a corrupt file raises fmpy's error)."""
        return cls(fmpy.read_model_description(str(path)))

    def __getitem__(self, name: str) -> Variable:
        return self.variables[name]

    def __contains__(self, name: str) -> bool:
        return name in self.variables

    def get(self, name: str) -> Variable | None:
        return self.variables.get(name)

    def of(self, causality: str, kind: str | None = None) -> list:
        """The variables of one causality (and kind), in model-description order."""
        return [v for v in self.variables.values() if v.causality == causality and (kind is None or v.kind == kind)]

    def parameter_starts(self) -> dict:
        """{parameter: start value} of every parameter with one, as a value of its kind (a start
        that is not one value of it, e.g. an FMI 3.0 array, stays its text)."""
        out = {}
        for v in self.of("parameter"):
            if v.start is None:
                continue
            try:
                out[v.name] = value_of(v.type, v.start)
            except (KeyError, TypeError, ValueError):
                out[v.name] = v.start
        return out

    def unit_definition(self, name: str) -> tuple | None:
        """(SI exponents, factor, offset) of variable ``name``'s unit, None when undefined."""
        definition = self._units.get(self.variables[name].unit)
        base = definition.baseUnit if definition is not None else None
        return None if base is None else (tuple(getattr(base, k) for k in BASE_UNITS), base.factor, base.offset)


def unit_mismatch(source: FmuInterface, output: str, target: FmuInterface, input_: str) -> str | None:
    """Why a value of ``output`` cannot feed ``input_`` unconverted, or None. Accepted: a side
    without a unit, equal unit names, or units whose FMI definitions are the same (SI
    exponents, factor and offset). The master converts no values."""
    a, b = source[output].unit, target[input_].unit
    if not a or not b or a == b:
        return None
    da, db = source.unit_definition(output), target.unit_definition(input_)
    if da is None or db is None:
        return f"units {a!r} and {b!r} differ and the FMUs do not define them as the same unit"
    if da == db:
        return None
    if da[0] == db[0]:
        return (f"units {a!r} and {b!r} measure the same quantity on different scales (factor {da[1]:g} vs "
                f"{db[1]:g}, offset {da[2]:g} vs {db[2]:g}); the master does not convert values")
    return f"incompatible units: {a!r} -> {b!r}"
