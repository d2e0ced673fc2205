"""The FMI 2.0 binding (pythonfmu 0.7.0): variables as Real/Integer/Boolean, units and the
ModelStructure written into the model description. An FMU class is ``slave_class(Slave)``, as for FMI 3.0."""
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.enums import Fmi2Initial, Fmi2Status
from pythonfmu.variables import Boolean, Integer, Real

from .semantics import ModelSlave, compose
from .variables import UNITS

_CAUSALITY = {"parameter": (Fmi2Causality.parameter, Fmi2Variability.fixed),
              "input": (Fmi2Causality.input, Fmi2Variability.continuous),
              "output": (Fmi2Causality.output, Fmi2Variability.continuous)}
# FMI 2.0 has no fmi2Error that pythonfmu can return: bad inputs discard the step
_STATUS = {"ok": Fmi2Status.ok, "warning": Fmi2Status.warning, "discard": Fmi2Status.discard,
           "bad input": Fmi2Status.discard, "error": Fmi2Status.error}
_KINDS = {Real: "Real", Integer: "Integer", Boolean: "Boolean"}


class Binding(ModelSlave, Fmi2Slave):
    """A ModelSlave as a pythonfmu FMI 2.0 co-simulation slave."""
    STATUS = _STATUS

    def _declare(self, var, role, getter, setter):
        causality, variability = _CAUSALITY[role]
        kind = {float: Real, int: Integer, bool: Boolean}[var.kind]
        options = dict(causality=causality, variability=variability, description=var.description or None,
                       getter=getter)
        if role == "output":
            options["initial"] = Fmi2Initial.calculated
        else:
            options["setter"] = setter
        self.register_variable(kind(var.name, **options))

    @staticmethod
    def _step_result(accepted, error=False):
        return accepted                       # False: fmi2Discard

    @staticmethod
    def _kind(var):
        return _KINDS.get(type(var), type(var).__name__)

    def to_xml(self, model_options: dict = dict()) -> Element:  # noqa: B006 (pythonfmu's signature)
        root = super().to_xml(model_options)
        specs = {v.name: v for v in self.PARAMETERS + self.INPUTS + self.OUTPUTS}
        units = sorted({specs[v.name].unit for v in self.vars.values() if isinstance(v, Real)})
        definitions = Element("UnitDefinitions")
        for unit in units:
            SubElement(SubElement(definitions, "Unit", name=unit), "BaseUnit",
                       {k: str(e) for k, e in UNITS[unit].items()})
        position = list(root).index(root.find("CoSimulation")) + 1
        root.insert(position, definitions)
        index = {}
        for i, node in enumerate(root.find("ModelVariables"), start=1):
            index[node.get("name")] = i
            real = node.find("Real")
            if real is not None:
                real.set("unit", specs[node.get("name")].unit)
        structure = root.find("ModelStructure")
        for child in list(structure):
            structure.remove(child)
        outputs = SubElement(structure, "Outputs")
        initial = SubElement(structure, "InitialUnknowns")
        for var in self.OUTPUTS:
            SubElement(outputs, "Unknown", index=str(index[var.name]), dependencies="")
            SubElement(initial, "Unknown", index=str(index[var.name]),
                       dependencies=" ".join(str(index[d]) for d in var.depends))
        return root


def slave_class(slave: type) -> type:
    """The FMI 2.0 FMU class of ``slave`` (``semantics.compose``)."""
    return compose(slave, Binding)
