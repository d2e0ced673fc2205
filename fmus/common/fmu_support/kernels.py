"""The compiled step of a physics package shipped in a pythonfmu FMU, loaded once per process."""
import ctypes
import sys
from pathlib import Path

COMPILED = "_kernel.so"     # a physics package's compiled step, as build-fmus names it
_LIBRARIES = {}


def compiled_library(package: str) -> ctypes.PyDLL | None:
    """The compiled step of physics ``package`` shipped in this FMU (``package/_kernel.so`` in
    a folder on sys.path: the FMU's resources folder), loaded once per process as a PyDLL; None
    when there is none or it does not load here (the slave then steps with numpy)."""
    for folder in sys.path:
        path = Path(folder or ".") / package / COMPILED
        if path.is_file():
            key = str(path.resolve())
            if key not in _LIBRARIES:
                try:
                    _LIBRARIES[key] = ctypes.PyDLL(key)
                except OSError:
                    _LIBRARIES[key] = None
            return _LIBRARIES[key]
    return None
