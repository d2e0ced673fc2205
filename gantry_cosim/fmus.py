"""Build the project's FMUs with pythonfmu (sources under fmus/, outputs under build/fmus/)."""
from pathlib import Path

from pythonfmu.builder import FmuBuilder

SOURCE = Path(__file__).resolve().parent.parent / "fmus"
DEFAULT_OUT = Path("build") / "fmus"

# FMU name → (slave script, physics packages bundled into resources/)
FMUS = {
    "FlexibleFrame": ("frame/FlexibleFrame.py", ["frame/crane_frame"]),
    "TrolleyPayload": ("payload/TrolleyPayload.py", ["payload/crane_payload"]),
    "MassSpringDamper": ("verification/MassSpringDamper.py", ["verification/coupled_oscillators"]),
    "Pendulum": ("verification/Pendulum.py", ["verification/coupled_oscillators"]),
}


def build_fmu(name, out=DEFAULT_OUT):
    """Build one FMU into ``out`` and return its path."""
    script, packages = FMUS[name]
    if not (SOURCE / script).exists():
        raise FileNotFoundError(f"FMU source {SOURCE / script} not found: gantry-cosim must be "
                                "installed from its repository (pip install -e .)")
    files = [SOURCE / p for p in packages] + [SOURCE / "common" / "fmu_support"]
    Path(out).mkdir(parents=True, exist_ok=True)
    return FmuBuilder.build_FMU(SOURCE / script, dest=Path(out), project_files=files,
                                canGetAndSetFMUstate=True, canSerializeFMUstate=True)


def build_all(out=DEFAULT_OUT, names=None, log=print):
    paths = []
    for name in names or [n for n in FMUS if (SOURCE / FMUS[n][0]).exists()]:
        paths.append(build_fmu(name, out))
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
