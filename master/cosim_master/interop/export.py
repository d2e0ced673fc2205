"""Export a scenario to other FMI tools: an SSP 1.0 archive or an OSP system structure.

Both carry the FMUs, their connections and one parameter set with the scenario's base-run
values. They also carry the **initial values of the connected inputs**, taken from this
master's coupled initialisation (the fixed point of the exchange at t0). Engines that do a
fixed number of Jacobi transfers during initialisation (libcosim, ecos) then start from the
same consistent state as this master, so a Jacobi run agrees to round-off.

The SSD is written for three readers at once: the communication step is in the OSP
annotation (libcosim, ecos) and in OMSimulator's fixed-step master annotation; system names
are identifiers (OMSimulator refuses others); every connector unit is defined in ssd:Units
from the FMUs' unit definitions (SSP 1.0 requires it).
"""
import re
import shutil
import zipfile
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement, indent, tostring

from cosim_master.fmi.interface import BASE_UNITS
from cosim_master.running.session import coupled_initial_inputs
from cosim_master.scenario.model import BASE_RUN, Scenario
from cosim_master.scenario.systems import NAMESPACES

SSD, SSC, SSV, OSP, OMS = (NAMESPACES[k] for k in ("ssd", "ssc", "ssv", "osp", "oms"))
PARAMETER_SET = "scenario"


def identifier(name: str) -> str:
    """``name`` as an identifier (letters, digits, _; not starting with a digit)."""
    text = re.sub(r"\W", "_", name)
    return text if re.match(r"[A-Za-z_]", text) else f"_{text}"


def start_values(scenario: Scenario, run: str = BASE_RUN) -> dict:
    """{instance: {variable: value}}: the run's parameters for Jacobi (the algorithm of the
    engines these files are for) plus the coupled initial inputs."""
    values = scenario.parameters_for(run)
    for name, inputs in coupled_initial_inputs(scenario, run).items():
        values[name].update(inputs)
    return values


def _typed(interface, name, value):
    found = interface[name].kind
    text = repr(float(value)) if found == "Real" else (str(bool(value)).lower() if found == "Boolean"
                                                       else str(int(value)) if found == "Integer" else str(value))
    return found, text


def _fmu_file(spec):
    """The FMU's file name in the archive or folder: its model name as an identifier (a model
    name is the FMU's text, not a path)."""
    return f"{identifier(spec.interface.model.modelName)}.fmu"


def write_ssp(scenario: Scenario, path: Path | str, run: str = BASE_RUN) -> Path:
    """Write an SSP archive (SystemStructure.ssd + resources/*.fmu) to ``path``."""
    values = start_values(scenario, run)
    sim = scenario.simulation
    name = identifier(scenario.name)
    root = Element("ssd:SystemStructureDescription", {
        "xmlns:ssd": SSD, "xmlns:ssc": SSC, "xmlns:ssv": SSV, "xmlns:osp": OSP, "xmlns:oms": OMS, "version": "1.0",
        "name": name, "generationTool": "cosim_master"})
    system = SubElement(root, "ssd:System", name=name, description=scenario.description)
    elements = SubElement(system, "ssd:Elements")
    used = {(c.source[0], c.source[1]) for c in scenario.connections} | \
           {(c.target[0], c.target[1]) for c in scenario.connections}
    for name, spec in scenario.fmus.items():
        component = SubElement(elements, "ssd:Component", name=name, source=f"resources/{_fmu_file(spec)}",
                               type="application/x-fmu-sharedlibrary")
        connectors = SubElement(component, "ssd:Connectors")
        for v in spec.interface.variables.values():
            if (name, v.name) in used or name + "." + v.name in scenario.outputs:
                connector = SubElement(connectors, "ssd:Connector", name=v.name, kind=v.causality)
                SubElement(connector, f"ssc:{v.kind}", {"unit": v.unit} if v.unit else {})
        bindings = SubElement(component, "ssd:ParameterBindings")
        parameter_set = SubElement(SubElement(SubElement(bindings, "ssd:ParameterBinding"), "ssd:ParameterValues"),
                                   "ssv:ParameterSet", version="1.0", name=PARAMETER_SET)
        parameters = SubElement(parameter_set, "ssv:Parameters")
        for key, value in values[name].items():
            found, text = _typed(spec.interface, key, value)
            SubElement(SubElement(parameters, "ssv:Parameter", name=key), f"ssv:{found}", value=text)
    connections = SubElement(system, "ssd:Connections")
    for c in scenario.connections:
        SubElement(connections, "ssd:Connection", startElement=c.source[0], startConnector=c.source[1],
                   endElement=c.target[0], endConnector=c.target[1])
    master = SubElement(SubElement(SubElement(SubElement(system, "ssd:Annotations"), "ssc:Annotation",
                                              type="org.openmodelica"), "oms:Annotations"), "oms:SimulationInformation")
    SubElement(master, "oms:FixedStepMaster", description="oms-ma", stepSize=repr(sim.step))
    _units(root, scenario)
    experiment = SubElement(root, "ssd:DefaultExperiment", startTime=repr(sim.start), stopTime=repr(sim.stop))
    annotation = SubElement(SubElement(experiment, "ssd:Annotations"), "ssc:Annotation",
                            type="com.opensimulationplatform")
    SubElement(SubElement(annotation, "osp:Algorithm"), "osp:FixedStepAlgorithm",
               baseStepSize=repr(sim.step))
    indent(root)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("SystemStructure.ssd", b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root))
        for spec in {_fmu_file(s): s for s in scenario.fmus.values()}.values():
            archive.write(spec.path, f"resources/{_fmu_file(spec)}")
    return path


def _units(root, scenario):
    """ssd:Units with every unit a connector names, from the FMUs' unit definitions."""
    names = sorted({e.get("unit") for e in root.iter("ssc:Real") if e.get("unit")})
    if not names:
        return
    definitions = {}
    for spec in scenario.fmus.values():
        for v in spec.interface.variables.values():
            if v.unit and v.unit not in definitions:
                definitions[v.unit] = spec.interface.unit_definition(v.name)
    units = SubElement(root, "ssd:Units")
    for unit in names:
        definition = definitions.get(unit)
        exponents = {} if definition is None else {k: str(e) for k, e in zip(BASE_UNITS, definition[0]) if e}
        if definition is not None and definition[1] != 1.0:
            exponents["factor"] = repr(definition[1])
        SubElement(SubElement(units, "ssc:Unit", name=unit), "ssc:BaseUnit", exponents)


def write_osp(scenario: Scenario, folder: Path | str, run: str = BASE_RUN) -> Path:
    """Write OspSystemStructure.xml and copies of the FMUs into ``folder``."""
    values = start_values(scenario, run)
    sim = scenario.simulation
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    root = Element("OspSystemStructure", xmlns=OSP, version="0.1")
    SubElement(root, "StartTime").text = repr(sim.start)
    SubElement(root, "BaseStepSize").text = repr(sim.step)
    SubElement(root, "Algorithm").text = "fixedStep"
    simulators = SubElement(root, "Simulators")
    for name, spec in scenario.fmus.items():
        shutil.copyfile(spec.path, folder / _fmu_file(spec))
        simulator = SubElement(simulators, "Simulator", name=name, source=_fmu_file(spec), stepSize=repr(sim.step))
        initial = SubElement(simulator, "InitialValues")
        for key, value in values[name].items():
            found, text = _typed(spec.interface, key, value)
            SubElement(SubElement(initial, "InitialValue", variable=key), found, value=text)
    connections = SubElement(root, "Connections")
    for c in scenario.connections:
        connection = SubElement(connections, "VariableConnection")
        SubElement(connection, "Variable", simulator=c.source[0], name=c.source[1])
        SubElement(connection, "Variable", simulator=c.target[0], name=c.target[1])
    indent(root)
    path = folder / "OspSystemStructure.xml"
    path.write_bytes(b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root))
    return path
