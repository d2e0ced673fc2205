"""Systems written by other tools, read into a scenario document: an SSP 1.0 archive (or an
unpacked folder with SystemStructure.ssd) and an OSP OspSystemStructure.xml. The result is the
same dict a scenario file parses into (``checks.parse_scenario`` then checks it against the
FMUs), so every command and study takes a system as it takes a scenario.

Read: components and their FMUs, connectors, connections (through the system's own connectors
too: a component output that drives a system connector drives what that connector drives; one
only exposed at the boundary carries no coupling), units, parameter bindings inline or in
separate .ssv files (with ParameterMapping), DefaultExperiment, and the communication step of an
OSP or OMSimulator annotation or the OSP file's base step. Refused, naming the file, the element
and the value: nested systems, signal dictionaries, connections with a transformation (the
master converts no values), connectors or variables that do not exist, connector units that
differ, a component whose FMU is missing, an archive entry outside the archive, and any DTD
(no external entities, no entity expansion).
"""
import atexit
import shutil
import tempfile
import zipfile
from pathlib import Path, PurePosixPath
from urllib.parse import unquote
from xml.etree import ElementTree

from cosim_master.errors import ScenarioError
from cosim_master.fmi.interface import BASE_UNITS, FmuInterface, value_of

# the namespaces of SSP 1.0 and OSP (export writes with the same)
NAMESPACES = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
              "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
              "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
              "ssm": "http://ssp-standard.org/SSP1/SystemStructureParameterMapping",
              "osp": "http://opensimulationplatform.com/MSMI/OSPSystemStructure",
              "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"}
SSD, SSC, SSV, SSM, OSP = (f"{{{NAMESPACES[k]}}}" for k in ("ssd", "ssc", "ssv", "ssm", "osp"))
MAX_XML = 50 * 2 ** 20                 # bytes of one XML file read
_UNPACKED = {}                         # archive → (its size and mtime, the folder it is unpacked in)


def is_system(path: Path | str) -> bool:
    """Whether ``path`` is an SSP archive, a folder with SystemStructure.ssd, or an OSP file."""
    path = Path(path)
    return (path.suffix.lower() == ".ssp" or path.name == "OspSystemStructure.xml"
            or (path.is_dir() and (path / "SystemStructure.ssd").is_file()))


def read_system(path: Path | str) -> dict:
    """The scenario document of the system at ``path`` (FMU paths absolute); raises
    ScenarioError naming every problem."""
    path = Path(path)
    if path.name == "OspSystemStructure.xml" or path.suffix.lower() == ".xml":
        return _osp(path)
    folder = path if path.is_dir() else _unpack(path)
    return _ssp(folder / "SystemStructure.ssd", path)


def _xml(path: Path, shown: str):
    """The root of the XML file ``path``; ScenarioError for a missing, huge, malformed or DTD-bearing one."""
    try:
        data = path.read_bytes()
    except OSError as error:
        raise ScenarioError([f"{shown}: cannot be read ({error.strerror})"], path) from None
    if len(data) > MAX_XML:
        raise ScenarioError([f"{shown}: {len(data)} bytes, more than the {MAX_XML} an XML file may have"], path)
    if b"<!DOCTYPE" in data or b"<!ENTITY" in data:
        raise ScenarioError([f"{shown}: a DOCTYPE or ENTITY declaration is not accepted (no DTD, no entities)"], path)
    try:
        return ElementTree.fromstring(data)
    except ElementTree.ParseError as error:
        raise ScenarioError([f"{shown}: not well-formed XML ({error})"], path) from None


def _unpack(archive: Path) -> Path:
    """The folder the SSP ``archive`` is unpacked in (once per process and file version, removed
    at exit); refuses an entry that would land outside it."""
    try:
        stat = archive.stat()
        key = (stat.st_size, stat.st_mtime_ns)
        known = _UNPACKED.get(archive.resolve())
        if known and known[0] == key:
            return known[1]
        with zipfile.ZipFile(archive) as zipped:
            names = zipped.namelist()
            bad = [n for n in names if PurePosixPath(n).is_absolute() or ".." in PurePosixPath(n).parts
                   or "\\" in n]
            if bad:
                raise ScenarioError([f"{archive.name}: entry {bad[0]!r} points outside the archive; refused"],
                                    archive)
            if "SystemStructure.ssd" not in names:
                raise ScenarioError([f"{archive.name}: no SystemStructure.ssd at the archive's root"], archive)
            folder = Path(tempfile.mkdtemp(prefix="cosim-ssp-"))
            zipped.extractall(folder)
    except (OSError, zipfile.BadZipFile) as error:
        raise ScenarioError([f"{archive.name}: not a readable SSP archive ({error})"], archive) from None
    _UNPACKED[archive.resolve()] = (key, folder)
    return folder


@atexit.register
def _remove_unpacked():
    for _, folder in _UNPACKED.values():
        shutil.rmtree(folder, ignore_errors=True)


def _value(element, where, problems):
    """The typed value of an ssv/osp value element (<ssv:Real value=...>)."""
    kind = element.tag.split("}")[-1]
    text = element.get("value")
    try:
        if text is None:
            raise KeyError(kind)
        return value_of(kind, text)
    except KeyError:
        problems.append(f"{where}: <{kind}> is not a value this master reads (Real, Integer, Boolean, String)")
        return None
    except ValueError:
        problems.append(f"{where}: value = {text!r} is not a {kind}")
        return None


def _ssp(ssd: Path, source: Path) -> dict:
    root = _xml(ssd, "SystemStructure.ssd")
    problems = []
    system = root.find(f"{SSD}System")
    if system is None:
        raise ScenarioError(["SystemStructure.ssd: no ssd:System element"], source)
    if system.find(f"{SSD}SignalDictionaries") is not None:
        problems.append(f"SystemStructure.ssd: system {system.get('name')!r}: signal dictionaries are not supported")
    raw = {"name": root.get("name") or system.get("name") or source.stem,
           "description": system.get("description") or "", "simulation": {}, "fmus": {}, "connections": []}
    interfaces, connectors, units = {}, {}, _units(root)
    elements = system.find(f"{SSD}Elements")
    for element in (elements if elements is not None else []):
        tag, name = element.tag.split("}")[-1], element.get("name")
        where = f"SystemStructure.ssd: {tag} {name!r}"
        if tag != "Component":
            problems.append(f"{where}: nested systems and signal dictionaries are not supported; flatten the system")
            continue
        source_text = unquote((element.get("source") or "").removeprefix("file:"))
        fmu = ssd.parent / source_text
        if not source_text or ".." in PurePosixPath(source_text).parts or not fmu.is_file():
            problems.append(f"{where}: source = {element.get('source')!r} is not in the archive")
            continue
        try:
            interfaces[name] = FmuInterface.read(fmu)
        except Exception as error:  # a corrupt FMU
            problems.append(f"{where}: source = {element.get('source')!r} is not a readable FMU ({error})")
            continue
        connectors[name] = {c.get("name"): _connector_unit(c) for c in element.iter(f"{SSD}Connector")}
        for c in connectors[name]:
            if c not in interfaces[name]:
                problems.append(f"{where}: connector {c!r}: {fmu.name} has no variable {c!r}")
        parameters = {}
        for binding in element.iter(f"{SSD}ParameterBinding"):
            parameters.update(_binding(binding, ssd.parent, f"{where}: ParameterBinding", problems))
        raw["fmus"][name] = {"path": str(fmu.resolve()), "parameters": parameters}
    bindings = system.find(f"{SSD}ParameterBindings")
    for binding in (bindings if bindings is not None else []):      # system level: "component.variable"
        for key, value in _binding(binding, ssd.parent, "SystemStructure.ssd: system ParameterBinding",
                                   problems).items():
            component, _, variable = key.removeprefix(f"{system.get('name')}.").partition(".")
            if component not in raw["fmus"]:
                problems.append(f"SystemStructure.ssd: system ParameterBinding: parameter {key!r}: no component "
                                f"{component!r}")
            else:
                raw["fmus"][component]["parameters"][variable] = value
    through = {}                       # the system's own connector → the component output that drives it
    outer = []
    for connection in system.iter(f"{SSD}Connection"):
        start, end = connection.get("startElement"), connection.get("endElement")
        if start and end:
            _connection(connection, raw, interfaces, connectors, units, problems)
        elif start:
            through[connection.get("endConnector")] = (start, connection.get("startConnector"))
        else:
            outer.append(connection)
    for connection in outer:           # system connector → component: driven by what drives the connector
        if end := connection.get("endElement"):
            source = through.get(connection.get("startConnector"))
            if source is not None:
                routed = ElementTree.Element(f"{SSD}Connection", startElement=source[0], startConnector=source[1],
                                             endElement=end, endConnector=connection.get("endConnector"))
                routed.extend(list(connection))
                _connection(routed, raw, interfaces, connectors, units, problems)
    experiment = root.find(f"{SSD}DefaultExperiment")
    if experiment is not None:
        for key, attribute in (("start", "startTime"), ("stop", "stopTime")):
            if experiment.get(attribute) is not None:
                raw["simulation"][key] = _number(experiment.get(attribute), f"DefaultExperiment {attribute}",
                                                 problems)
    step = _annotated_step(root)
    if step is not None:
        raw["simulation"]["step"] = step
    if problems:
        raise ScenarioError(problems, source)
    return raw


def _number(text, where, problems):
    try:
        return float(text)
    except (TypeError, ValueError):
        problems.append(f"SystemStructure.ssd: {where} = {text!r} is not a number")
        return 0.0


def _connector_unit(connector):
    kind = next((child for child in connector if child.tag.startswith(SSC)), None)
    return kind.get("unit") if kind is not None else None


def _units(root):
    """{unit name: (exponents, factor, offset)} of ssd:Units."""
    out = {}
    for unit in root.iter(f"{SSC}Unit"):
        base = unit.find(f"{SSC}BaseUnit")
        attributes = dict(base.attrib) if base is not None else {}
        exponents = tuple(int(attributes.get(k, 0)) for k in BASE_UNITS)
        out[unit.get("name")] = (exponents, float(attributes.get("factor", 1.0)), float(attributes.get("offset", 0.0)))
    return out


def _connection(element, raw, interfaces, connectors, units, problems):
    ends = [(element.get("startElement"), element.get("startConnector")),
            (element.get("endElement"), element.get("endConnector"))]
    shown = " -> ".join(f"{c}.{v}" if c else v for c, v in ends)
    where = f"SystemStructure.ssd: Connection {shown}"
    for component, connector in ends:
        if component not in connectors:
            if component not in raw["fmus"]:
                problems.append(f"{where}: no component {component!r} (components: {', '.join(raw['fmus'])})")
            return
        if connector not in connectors[component]:
            problems.append(f"{where}: component {component!r} has no connector {connector!r}")
            return
        if connector not in interfaces[component]:
            return                                             # named with the connector above
    transformation = next((child for child in element if "Transformation" in child.tag), None)
    if transformation is not None:
        problems.append(f"{where}: {transformation.tag.split('}')[-1]} {dict(transformation.attrib)} is not applied "
                        "by this master (it converts no values); remove it or convert in an FMU")
        return
    (a, va), (b, vb) = ends
    ua, ub = connectors[a][va], connectors[b][vb]
    if ua and ub and ua != ub and (ua not in units or ub not in units or units[ua] != units[ub]):
        problems.append(f"{where}: units {ua!r} and {ub!r} differ; the master converts no values")
        return
    if interfaces[a][va].causality == "input" and interfaces[b][vb].causality == "output":
        (a, va), (b, vb) = (b, vb), (a, va)                    # written input to output
    raw["connections"].append({"from": f"{a}.{va}", "to": f"{b}.{vb}"})


def _binding(binding, folder, where, problems) -> dict:
    """{parameter: value} of one ParameterBinding (inline or a .ssv file, mapped, prefix removed)."""
    source = binding.get("source")
    if source:
        file = folder / source
        if ".." in PurePosixPath(source).parts or PurePosixPath(source).is_absolute() or not file.is_file():
            problems.append(f"{where}: source = {source!r} is not a file in the archive")
            return {}
        values_root = _xml(file, source)
    else:
        values_root = binding.find(f"{SSD}ParameterValues")
        if values_root is None:
            return {}
    values = {}
    for parameter in values_root.iter(f"{SSV}Parameter"):
        name = parameter.get("name")
        typed = next(iter(parameter), None)
        if typed is not None:
            value = _value(typed, f"{where}: parameter {name!r}", problems)
            if value is not None:
                values[name] = value
    mapping = binding.find(f"{SSD}ParameterMapping")
    if mapping is not None:
        entries = _xml(folder / mapping.get("source"), mapping.get("source")) if mapping.get("source") else mapping
        for entry in entries.iter(f"{SSM}MappingEntry"):
            if len(entry):
                problems.append(f"{where}: MappingEntry {entry.get('source')!r}: transformations are not applied")
            elif entry.get("source") in values:
                values[entry.get("target")] = values.pop(entry.get("source"))
    prefix = binding.get("prefix") or ""
    return {k.removeprefix(prefix): v for k, v in values.items()}


def _annotated_step(root):
    """The communication step an OSP or OMSimulator annotation gives, else None."""
    for element in root.iter():
        tag = element.tag.split("}")[-1]
        if tag == "FixedStepAlgorithm" and element.get("baseStepSize"):
            return float(element.get("baseStepSize"))
        if tag == "FixedStepMaster" and element.get("stepSize"):
            return float(element.get("stepSize"))
    return None


def _osp(path: Path) -> dict:
    root = _xml(path, path.name)
    problems = []
    ns = OSP if root.tag.startswith(OSP) else ""
    raw = {"name": path.parent.name or "osp-system", "simulation": {}, "fmus": {}, "connections": []}
    for key, tag in (("start", "StartTime"), ("step", "BaseStepSize")):
        element = root.find(f"{ns}{tag}")
        if element is not None and element.text:
            raw["simulation"][key] = float(element.text)
    interfaces = {}
    for simulator in root.iter(f"{ns}Simulator"):
        name, source = simulator.get("name"), simulator.get("source") or ""
        fmu = path.parent / source
        where = f"{path.name}: Simulator {name!r}"
        if not fmu.is_file():
            problems.append(f"{where}: source = {source!r}: no such file beside {path.name}")
            continue
        interfaces[name] = FmuInterface.read(fmu)
        values = {}
        for initial in simulator.iter(f"{ns}InitialValue"):
            typed = next(iter(initial), None)
            value = _value(typed, f"{where}: InitialValue {initial.get('variable')!r}", problems) \
                if typed is not None else None
            if value is not None:
                values[initial.get("variable")] = value
        raw["fmus"][name] = {"path": str(fmu.resolve()), "parameters": values}
    for connection in root.iter(f"{ns}VariableConnection"):
        ends = [(v.get("simulator"), v.get("name")) for v in connection.iter(f"{ns}Variable")]
        shown = " <-> ".join(f"{s}.{n}" for s, n in ends)
        missing = [f"{s}.{n}" for s, n in ends if s not in interfaces or n not in interfaces[s]]
        if len(ends) != 2 or missing:
            problems.append(f"{path.name}: VariableConnection {shown}: " + (
                f"no simulator variable {missing[0]}" if missing else "expected two Variable elements"))
            continue
        (a, va), (b, vb) = ends
        if interfaces[a][va].causality == "input":
            (a, va), (b, vb) = (b, vb), (a, va)
        raw["connections"].append({"from": f"{a}.{va}", "to": f"{b}.{vb}"})
    for other in ("SignalConnection", "VariableGroupConnection", "SignalGroupConnection"):
        if root.find(f".//{ns}{other}") is not None:
            problems.append(f"{path.name}: {other} is not supported; connect single variables")
    if problems:
        raise ScenarioError(problems, path)
    return raw
