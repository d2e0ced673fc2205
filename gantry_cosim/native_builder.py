"""Native FMUs: the same units in C, with no Python on the host (fmus/common/native/README.md).

A unit's interface is described once, by its Python slave class: the pythonfmu build's model
description gives the variables and value references. From it this module writes the unit's
``config.h`` (the variable table the C layers read) and the native model description
(``needsExecutionTool="false"``, the C sources named for a rebuild), compiles the sources with
``cc`` into a library that links only libc and libm, and packs the FMU with its sources.
"""
import re
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.etree import ElementTree

SOURCE = Path(__file__).resolve().parent.parent / "fmus"
COMMON = SOURCE / "common" / "native"
HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h", "fmi3Functions.h",
           "fmi3FunctionTypes.h", "fmi3PlatformTypes.h", "fmi3glue.h", "model.h", "LICENSE-FMI-headers.txt")
LAYER = {2: ("instance.c", "state.c", "fmi2.c"), 3: ("instance.c", "state.c", "fmi3.c", "fmi3refused.c")}
BINARIES = {2: "linux64", 3: "x86_64-linux"}
COMPILER = "cc"
# a shared library of C99 sources: the native FMUs (exporting only the fmi2*/fmi3* functions)
# and the physics' kernels for the pythonfmu builds' ctypes (every function exported)
LIBRARY_FLAGS = ("-O3", "-std=c99", "-fPIC", "-shared")
FMU_FLAGS = LIBRARY_FLAGS + ("-fvisibility=hidden",)
GENERATION_TOOL = "gantry-cosim (native C)"

# FMU name → its C sources (and headers) under fmus/: the model source first, then the physics it uses
SOURCES = {
    "FlexibleFrame": ["frame/flexible_frame.c", "frame/crane_frame/frame.h", "frame/crane_frame/setup.c",
                      "frame/crane_frame/setup.h", "frame/crane_frame/girder.c", "frame/crane_frame/girder.h",
                      "frame/crane_frame/mesh.c", "frame/crane_frame/mesh.h", "frame/crane_frame/reduction.c",
                      "frame/crane_frame/reduction.h",
                      "frame/crane_frame/beam.c", "frame/crane_frame/beam.h",
                      "frame/crane_frame/eigen.c", "frame/crane_frame/eigen.h", "frame/crane_frame/skyline.c",
                      "frame/crane_frame/skyline.h", "frame/crane_frame/kernel.c",
                      "frame/crane_frame/kernel.h"],
    "MassSpringDamper": ["verification/mass_spring_damper.c"],
    "Pendulum": ["verification/pendulum.c"],
    "AntiSwayController": ["controller/anti_sway_controller.c", "controller/crane_control/law.c",
                           "controller/crane_control/law.h"],
    "TrolleyPayload": ["payload/trolley_payload.c", "payload/payload_step.c", "payload/payload_step.h",
                       "payload/crane_payload/kernel.c", "payload/crane_payload/kernel.h"],
}

# units whose steps take input derivatives (fmi2SetRealInputDerivatives, orders 1 and 2): those
# that apply their inputs at the step's end, u(t + h) = u + h u' + h²/2 u''
INTERPOLATING = {"FlexibleFrame", "MassSpringDamper"}

_KIND = {"Real": "KIND_REAL", "Float64": "KIND_REAL", "Integer": "KIND_INTEGER", "Int32": "KIND_INTEGER",
         "Boolean": "KIND_BOOLEAN"}
_ROLE = {"parameter": "ROLE_PARAMETER", "input": "ROLE_INPUT", "output": "ROLE_OUTPUT"}


class NativeBuildError(RuntimeError):
    """A native FMU could not be built (the message says why and what to install)."""


def _variables(root: ElementTree.Element, fmi_version: int) -> list:
    """(name, kind, causality, start) of every variable but FMI 3.0's time, in value-reference order."""
    found = []
    for node in root.find("ModelVariables"):
        if node.get("causality") == "independent":
            continue
        typed = next(iter(node)) if fmi_version == 2 else node      # FMI 2.0: <Real start=…/> inside
        found.append((int(node.get("valueReference")), node.get("name"), typed.tag, node.get("causality"),
                      typed.get("start")))
    found.sort()
    if [vr for vr, *_ in found] != list(range(len(found))):
        raise NativeBuildError("value references must be 0, 1, 2, ... in the model description")
    return [entry[1:] for entry in found]


def config_header(root: ElementTree.Element, fmi_version: int, token: str, on_demand: tuple = (),
                  interpolates: bool = False) -> str:
    """The text of config.h: identifier, instantiation token, N_VARIABLES, VR_<name> and VARIABLES
    (``on_demand``: the outputs the unit computes only when read; ``interpolates``: its steps
    take input derivatives)."""
    identifier = root.find("CoSimulation").get("modelIdentifier")
    variables = _variables(root, fmi_version)
    lines = ["/* Written by gantry-cosim build-fmus from the unit's model description; do not edit. */",
             "#ifndef GANTRY_CONFIG_H", "#define GANTRY_CONFIG_H", "",
             f"#define MODEL_IDENTIFIER {identifier}", f'#define INSTANTIATION_TOKEN "{token}"',
             f"#define N_VARIABLES {len(variables)}", f"#define CAN_INTERPOLATE_INPUTS {int(interpolates)}", ""]
    rows = []
    for vr, (name, kind, causality, start) in enumerate(variables):
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
            raise NativeBuildError(f"variable name {name!r} is not a C identifier")
        lines.append(f"#define VR_{name} {vr}")
        value = {"true": "1", "false": "0"}.get(start, start) if start is not None else "0"
        rows.append(f'    {{"{name}", {_KIND[kind]}, {_ROLE[causality]}, {float(value)!r}, {int(name in on_demand)}}},')
    lines += ["", "static const Variable VARIABLES[N_VARIABLES] = {", *rows, "};", "", "#endif", ""]
    return "\n".join(lines).replace("nan}", "NAN}")


def _dependencies(root: ElementTree.Element, depends: dict) -> None:
    """FMI 3.0's ModelStructure with what the unit declares (pythonfmu3 writes none, which reads
    as full feedthrough): outputs depend on no input once stepping (they change only in doStep),
    and in initialisation on the inputs ``depends`` names (output name → input names)."""
    refs = {v.get("name"): v.get("valueReference") for v in root.find("ModelVariables")}
    names = {vr: name for name, vr in refs.items()}
    for node in root.find("ModelStructure"):
        name = names[node.get("valueReference")]
        if node.tag == "Output":
            node.set("dependencies", "")
        elif node.tag == "InitialUnknown" and name in depends:
            node.set("dependencies", " ".join(refs[d] for d in depends[name]))


def _project_version() -> str:
    """This project's version (pyproject.toml), the native FMUs' model version."""
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version("gantry-cosim")
    except PackageNotFoundError:
        return "unknown"


def _description(root: ElementTree.Element, fmi_version: int, token: str, sources: list,
                 depends: dict, interpolates: bool) -> bytes:
    """The native model description: the pythonfmu one's variables with the native capabilities."""
    root.set("guid" if fmi_version == 2 else "instantiationToken", token)
    root.set("generationTool", GENERATION_TOOL)
    root.set("version", _project_version())
    cs = root.find("CoSimulation")
    capabilities = {"needsExecutionTool": "false", "canHandleVariableCommunicationStepSize": "true",
                    "canBeInstantiatedOnlyOncePerProcess": "false"}
    if fmi_version == 2:
        capabilities.update(canInterpolateInputs=str(interpolates).lower(), canNotUseMemoryManagementFunctions="true",
                            canGetAndSetFMUstate="true", canSerializeFMUstate="true",
                            providesDirectionalDerivative="false")
        files = ElementTree.SubElement(cs, "SourceFiles")
        for name in sources:
            ElementTree.SubElement(files, "File", name=name)
        if root.find("LogCategories") is None:
            categories = ElementTree.Element("LogCategories")
            for name, text in (("logStatusWarning", "warnings"), ("logStatusDiscard", "refused steps"),
                               ("logStatusError", "errors: misuse and bad values"), ("logStatusFatal", "fatal"),
                               ("logAll", "everything")):
                ElementTree.SubElement(categories, "Category", name=name, description=text)
            after = [child.tag for child in root].index("DefaultExperiment") if root.find("DefaultExperiment") \
                is not None else [child.tag for child in root].index("ModelVariables")
            root.insert(after, categories)
    else:
        capabilities.update(canGetAndSetFMUState="true", canSerializeFMUState="true",
                            providesDirectionalDerivatives="false", providesAdjointDerivatives="false")
        _dependencies(root, depends)
    for key, value in capabilities.items():
        cs.set(key, value)
    ElementTree.indent(root, "\t")
    return ElementTree.tostring(root, encoding="UTF-8", xml_declaration=True)


def _build_description(identifier: str, sources: list) -> str:
    files = "\n".join(f'      <SourceFile name="{name}"/>' for name in sources)
    return (f'<?xml version="1.0" encoding="UTF-8"?>\n<fmiBuildDescription fmiVersion="3.0">\n'
            f'  <BuildConfiguration modelIdentifier="{identifier}">\n    <SourceFileSet language="C99">\n{files}\n'
            f'    </SourceFileSet>\n  </BuildConfiguration>\n</fmiBuildDescription>\n')


def compile_c(files: list, target: Path, flags: tuple, libraries: tuple = ("-lm",)) -> None:
    """Compile the C ``files`` with ``flags`` into ``target`` (every C build of the project:
    the FMUs, the kernels, the test host); NativeBuildError saying why."""
    compiler = shutil.which(COMPILER)
    if compiler is None:
        raise NativeBuildError(f"no C compiler ({COMPILER}) on PATH: install one (Debian: apt-get install gcc)")
    Path(target).parent.mkdir(parents=True, exist_ok=True)
    done = subprocess.run([compiler, *flags, "-o", str(target), *map(str, files), *libraries],
                          capture_output=True, text=True)
    if done.returncode:
        raise NativeBuildError(f"compiling {Path(target).name} failed:\n{done.stderr.strip()}")


def build_native(name: str, reference: Path, out: Path, fmi_version: int, slave: type) -> Path:
    """The native FMU ``name`` into folder ``out``, its interface taken from ``reference`` (the
    pythonfmu build of the same unit and FMI version) and ``slave`` (its Python slave class:
    the on-demand outputs and the outputs' initial dependencies); returns its path."""
    with zipfile.ZipFile(reference) as archive:
        root = ElementTree.fromstring(archive.read("modelDescription.xml"))
        carried = {n: archive.read(n) for n in archive.namelist()
                   if n == "resources/mesh.json" or n.startswith("terminalsAndIcons/")}
    token = "{" + str(uuid.uuid4()) + "}"
    identifier = root.find("CoSimulation").get("modelIdentifier")
    unit_files = [SOURCE / s for s in SOURCES[name]]
    c_files = list(LAYER[fmi_version]) + [f.name for f in unit_files if f.suffix == ".c"]
    names = [f.name for f in unit_files] + list(HEADERS) + list(LAYER[fmi_version])
    if len(set(names)) != len(names):
        raise NativeBuildError(f"{name}: two sources share a file name: {names}")
    with tempfile.TemporaryDirectory() as tmp:
        sources = Path(tmp) / "sources"
        sources.mkdir()
        for file in [COMMON / n for n in HEADERS + LAYER[fmi_version]] + unit_files:
            shutil.copy(file, sources / file.name)
        interpolates = name in INTERPOLATING
        (sources / "config.h").write_text(config_header(root, fmi_version, token, slave.ON_DEMAND, interpolates),
                                          encoding="utf-8")
        depends = {v.name: v.depends for v in slave.OUTPUTS}
        description = _description(root, fmi_version, token, c_files, depends, interpolates)
        if fmi_version == 3:
            (sources / "buildDescription.xml").write_text(_build_description(identifier, c_files), encoding="utf-8")
        library = Path(tmp) / "binaries" / BINARIES[fmi_version] / f"{identifier}.so"
        compile_c([sources / n for n in c_files], library, FMU_FLAGS + (f"-I{sources}",))
        out.mkdir(parents=True, exist_ok=True)
        path = out / f"{name}.fmu"
        with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
            archive.writestr("modelDescription.xml", description)
            archive.write(library, f"binaries/{BINARIES[fmi_version]}/{library.name}")
            for file in sorted(sources.iterdir()):
                archive.write(file, f"sources/{file.name}")
            for entry, data in carried.items():
                archive.writestr(entry, data)
    return path
