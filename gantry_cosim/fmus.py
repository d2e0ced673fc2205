"""Build the project's FMUs with pythonfmu (sources under fmus/, outputs under build/fmus/)."""
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from pythonfmu.builder import FmuBuilder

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
ENTRY = '''"""Entry module of the {name} FMU (written by gantry-cosim build-fmus; the slave is in
{module}.py). See gantry_cosim/fmus.py for why it is this small."""
from {module} import {name}  # noqa: F401

globals().setdefault("_held_by_the_wrapper", []).append(globals())
'''


# a physics package's compiled step: kernel.c → _kernel.so beside its kernel.py (docs/performance.md)
KERNEL_SOURCE, KERNEL_LIBRARY = "kernel.c", "_kernel.so"
COMPILER = ("cc", "-O3", "-shared", "-fPIC", "-std=c99")


def compile_kernel(source: Path, target: Path) -> str | None:
    """Compile ``source`` into the shared library ``target``; None, or why it could not be
    (no C compiler, or its message): the FMU then runs its numpy/Python path."""
    compiler = shutil.which(COMPILER[0])
    if compiler is None:
        return f"no C compiler ({COMPILER[0]}) on PATH"
    done = subprocess.run([compiler, *COMPILER[1:], "-o", str(target), str(source), "-lm"],
                          capture_output=True, text=True)
    return None if done.returncode == 0 else done.stderr.strip() or f"{COMPILER[0]} returned {done.returncode}"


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


def build_fmu(name, out=DEFAULT_OUT, log=print):
    """Build one FMU into ``out`` and return its path."""
    adapter, packages = FMUS[name]
    if not (SOURCE / adapter).exists():
        raise FileNotFoundError(f"FMU source {SOURCE / adapter} not found: gantry-cosim must be "
                                "installed from its repository (pip install -e .)")
    Path(out).mkdir(parents=True, exist_ok=True)
    folders = [str((SOURCE / adapter).parent), str(SOURCE / "common")]
    with tempfile.TemporaryDirectory() as tmp:
        files = ([SOURCE / adapter] + [_with_kernel(SOURCE / p, Path(tmp), log) for p in packages]
                 + [SOURCE / "common" / "fmu_support"])
        entry = Path(tmp) / f"{name}.py"
        entry.write_text(ENTRY.format(name=name, module=(SOURCE / adapter).stem), encoding="utf-8")
        sys.path[:0] = folders                    # the builder imports the entry module
        try:
            return FmuBuilder.build_FMU(entry, dest=Path(out), project_files=files,
                                        canGetAndSetFMUstate=True, canSerializeFMUstate=True)
        finally:
            for folder in folders:
                sys.path.remove(folder)


def build_all(out=DEFAULT_OUT, names=None, log=print):
    paths = []
    for name in names or [n for n in FMUS if (SOURCE / FMUS[n][0]).exists()]:
        paths.append(build_fmu(name, out, log))
        log(f"built {paths[-1]}")
    return paths


def host_environment():
    """What a non-Python host (OMSimulator, libcosim's or ecos's C++ tools) needs to run these
    pythonfmu FMUs with this Python: LD_PRELOAD with its libpython, PYTHONPATH with the folders
    that hold numpy and scipy. Returns {name: value}."""
    import sysconfig

    import numpy
    import scipy
    library = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("LDLIBRARY")
    folders = dict.fromkeys(str(Path(m.__file__).resolve().parent.parent) for m in (numpy, scipy))
    return {"LD_PRELOAD": str(library), "PYTHONPATH": ":".join(folders)}
