"""Build the project's FMUs (sources under fmus/): native (C, no Python on the host) FMI 2.0 into
build/fmus/ and FMI 3.0 into build/fmus/fmi3/ (gantry_cosim/native_builder.py), and the readable
reference builds from the same slaves with pythonfmu and pythonfmu3 into build/fmus/python/ and
build/fmus/python/fmi3/."""
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path
from typing import Callable

from fmu_support import COMPILED
from pythonfmu.builder import FmuBuilder

from .native_builder import LIBRARY_FLAGS, NativeBuildError, build_native, compile_c

SOURCE = Path(__file__).resolve().parent.parent / "fmus"
DEFAULT_OUT = Path("build") / "fmus"

# FMU name (= its slave class) → (adapter module, physics packages bundled into resources/); the
# README beside the adapter carries the FMU's generated variable tables
FMUS = {
    "FlexibleFrame": ("frame/flexible_frame.py", ["frame/crane_frame"]),
    "TrolleyPayload": ("payload/trolley_payload.py", ["payload/crane_payload"]),
    "MassSpringDamper": ("verification/mass_spring_damper.py", ["verification/coupled_oscillators"]),
    "Pendulum": ("verification/pendulum.py", ["verification/coupled_oscillators"]),
    "AntiSwayController": ("controller/anti_sway_controller.py", ["controller/crane_control"]),
}

# The FMU's entry module. pythonfmu 0.7.0's wrapper runs this file once more for every
# instance, in a throwaway namespace whose globals are this module's dict, and afterwards
# releases a reference to that dict that it never took (PyModule_GetDict is borrowed). A file
# that defines the slave class would create the class anew per instance, and the wrapper
# keeps each copy (it leaks the MRO lists it inspects): 17-64 KB per instance. So this file
# only imports the class (Python imports the adapter once) and holds one reference to its own
# dict per run, which balances the one the wrapper drops.
ENTRY = '''"""Entry module of the {name} FMI 2.0 FMU (written by gantry-cosim build-fmus; the slave is in
{module}.py). See gantry_cosim/fmu_builder.py for why it is this small."""
from fmu_support.fmi2 import slave_class as _fmu_class
from {module} import {name} as _slave

{name} = _fmu_class(_slave)
del _fmu_class, _slave      # the wrapper inspects (and leaks a little of) every class left here
globals().setdefault("_held_by_the_wrapper", []).append(globals())
'''

# pythonfmu3 imports the entry module once and finds the slave class by the pattern
# "class Name(... Fmi3Slave ...):" in its text, so the class is written out here. The module
# is Name_fmi3: module names are process-wide, and Name is the FMI 2.0 FMU's entry module.
ENTRY3 = '''"""Entry module of the {name} FMI 3.0 FMU (written by gantry-cosim build-fmus; the slave is in
{module}.py, the FMI 3.0 binding in fmu_support/fmi3.py)."""
from fmu_support.fmi3 import Binding as Fmi3Slave
from fmu_support.fmi3 import slave_class as _fmu_class
from {module} import {name} as _Slave

_Composed = _fmu_class(_Slave)


class {name}(_Composed, Fmi3Slave):
    __doc__ = _Slave.__doc__
'''
FMI3_FOLDER = "fmi3"
PYTHON_FOLDER = "python"


# a physics package's compiled step: kernel.c → _kernel.so beside its kernel.py (docs/performance.md)
KERNEL_SOURCE, KERNEL_LIBRARY = "kernel.c", COMPILED


def compile_kernel(source: Path, target: Path) -> str | None:
    """Compile ``source`` into the shared library ``target``; None, or why it could not be
    (no C compiler, or its message): the FMU then runs its numpy/Python path."""
    try:
        compile_c([source], target, LIBRARY_FLAGS)
    except NativeBuildError as error:
        return str(error)
    return None


def _with_kernel(package: Path, tmp: Path, log) -> Path:
    """``package``, or a copy of it in ``tmp`` with its kernel compiled in."""
    if not (package / KERNEL_SOURCE).exists():
        return package
    copy = tmp / package.name
    shutil.copytree(package, copy, ignore=shutil.ignore_patterns("__pycache__", KERNEL_LIBRARY))
    failed = compile_kernel(copy / KERNEL_SOURCE, copy / KERNEL_LIBRARY)
    if failed:
        log(f"note: {package.name}'s compiled step not built ({failed}); the FMU uses its numpy path")
    return copy


def build_fmu(name: str, out: Path | str = DEFAULT_OUT, log: Callable = print, fmi_version: int = 2) -> Path:
    """Build one FMU (FMI 2.0 or 3.0) into ``out`` and return its path."""
    adapter, packages = FMUS[name]
    if not (SOURCE / adapter).exists():
        raise FileNotFoundError(f"FMU source {SOURCE / adapter} not found: gantry-cosim must be "
                                "installed from its repository (pip install -e .)")
    Path(out).mkdir(parents=True, exist_ok=True)
    folders = [str((SOURCE / adapter).parent), str(SOURCE / "common")]
    with tempfile.TemporaryDirectory() as tmp:
        files = ([SOURCE / adapter] + [_with_kernel(SOURCE / p, Path(tmp), log) for p in packages]
                 + [SOURCE / "common" / "fmu_support"])
        if name == "FlexibleFrame":
            files.append(_mesh_resource(Path(tmp)))
        entry = Path(tmp) / (f"{name}.py" if fmi_version == 2 else f"{name}_fmi3.py")
        template = ENTRY if fmi_version == 2 else ENTRY3
        entry.write_text(template.format(name=name, module=(SOURCE / adapter).stem), encoding="utf-8")
        sys.path[:0] = folders                    # the builder imports the entry module
        try:
            if fmi_version == 2:
                return FmuBuilder.build_FMU(entry, dest=Path(out), project_files=files,
                                            canGetAndSetFMUstate=True, canSerializeFMUstate=True)
            from pythonfmu3.builder import FmuBuilder as Fmu3Builder
            path = Fmu3Builder.build_FMU(entry, dest=Path(out), project_files=files,
                                         canGetAndSetFMUState=True, canSerializeFMUState=True)
            terminals = _terminals(name)
            if terminals:      # added here: pythonfmu3 0.3.4's builder zips a binary in its place
                with zipfile.ZipFile(path, "a") as archive:
                    archive.writestr("terminalsAndIcons/terminalsAndIcons.xml", terminals)
            return path
        finally:
            for folder in folders:
                sys.path.remove(folder)


def _mesh_resource(folder: Path) -> Path:
    """resources/mesh.json of the frame FMU: the default mesh (nodes, elements, sections,
    supports), its first ten natural frequencies and their mode shapes at the nodes."""
    import json

    from crane_frame import FrameModel, GantryGeometry
    mesh = GantryGeometry().mesh()
    model = FrameModel(mesh)
    data = mesh.to_json(frequencies_hz=model.frequencies_hz(10))
    data["mode_shapes"] = {"dofs": ["u", "v", "w", "rx", "ry", "rz"], "normalisation": "M-orthonormal",
                           "shapes": model.mode_shapes(10).tolist()}
    path = folder / "mesh.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


def slave_class(name: str) -> type:
    """The Python slave class of FMU ``name`` (its adapter's folder on sys.path, as the builder has it)."""
    import importlib
    folders = [str((SOURCE / FMUS[name][0]).parent), str(SOURCE / "common")]
    sys.path[:0] = folders
    try:
        return getattr(importlib.import_module(Path(FMUS[name][0]).stem), name)
    finally:
        for folder in folders:
            sys.path.remove(folder)


# the trolley-point interface of the two crane units as FMI 3.0 terminals (terminalsAndIcons.xml);
# both units carry the same two terminals, so a tool can plug one into the other
TROLLEY_POINT = {
    "girderPoint": ("the girder point under the trolley: s, sd, a0, slope (frame to trolley unit)",
                    [f"{p}_{c}" for p in ("s", "sd", "a0", "slope") for c in "uvw"]),
    "trolleyLoad": ("the trolley unit on the girder: position, load, its stiffness (trolley unit to frame)",
                    ["x_T", "xd_T", "xdd_T", "load_x", "load_y", "load_z", "K_yy", "K_yz", "K_zz", "s_ref_v",
                     "s_ref_w", "values_time", "next_time"] + [f"next_{name}" for name in (
                         "x_T", "xd_T", "xdd_T", "load_x", "load_y", "load_z", "s_ref_v", "s_ref_w")]
                    + ["sd_ref_v", "sd_ref_w"] + [f"next_{a}_{b}" for a in ("Ks", "Cs") for b in ("yy", "yz", "zz")]),
}
TERMINALS = {"FlexibleFrame": TROLLEY_POINT, "TrolleyPayload": TROLLEY_POINT}


def _terminals(name):
    """The terminalsAndIcons.xml text of an FMU with TERMINALS, else None."""
    terminals = TERMINALS.get(name)
    if not terminals:
        return None
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', '<fmiTerminalsAndIcons fmiVersion="3.0">', "  <Terminals>"]
    for terminal, (description, members) in terminals.items():
        lines.append(f'    <Terminal name="{terminal}" matchingRule="plug" description="{description}">')
        lines += [f'      <TerminalMemberVariable variableName="{m}" memberName="{m}" variableKind="signal"/>'
                  for m in members]
        lines.append("    </Terminal>")
    lines += ["  </Terminals>", "</fmiTerminalsAndIcons>"]
    return "\n".join(lines) + "\n"


def build_all(out: Path | str = DEFAULT_OUT, names: list | None = None, log: Callable = print,
              fmi_versions: tuple = (2, 3)) -> list:
    """Every FMU: native FMI 2.0 into ``out``, FMI 3.0 into ``out``/fmi3; the pythonfmu builds
    into ``out``/python and ``out``/python/fmi3. Returns the native builds' paths."""
    paths = []
    for version in fmi_versions:
        suffix = () if version == 2 else (FMI3_FOLDER,)
        folder, python = Path(out).joinpath(*suffix), Path(out).joinpath(PYTHON_FOLDER, *suffix)
        for name in names or [n for n in FMUS if (SOURCE / FMUS[n][0]).exists()]:
            reference = build_fmu(name, python, log, version)
            paths.append(build_native(name, reference, folder, version, slave_class(name)))
            log(f"built {paths[-1]}")
    return paths


def host_environment() -> dict:
    """What a non-Python host (OMSimulator, libcosim's or ecos's C++ tools) needs to run these
    pythonfmu FMUs with this Python: LD_PRELOAD with its libpython, PYTHONPATH with the folders
    that hold numpy and scipy. Returns {name: value}."""
    import sysconfig

    import numpy
    import scipy
    library = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("LDLIBRARY")
    folders = dict.fromkeys(str(Path(m.__file__).resolve().parent.parent) for m in (numpy, scipy))
    return {"LD_PRELOAD": str(library), "PYTHONPATH": ":".join(folders)}
