"""FMU files unpacked once per process and file version, and removed at exit; why an
unpacked FMU cannot be loaded here; a work-around for pythonfmu 0.7.0's exit crash."""
import atexit
import ctypes
import os
import shutil
from pathlib import Path

import fmpy

_EXTRACTED = {}   # FMU file → (its modification time and size, the folder it is unpacked in)


def unpacked(path: str) -> str:
    """The folder ``path`` is unpacked in, once per process and file version: instances share
    it (one shared library loaded, not one per instance); removed when the process exits."""
    stat = os.stat(path)
    key = (stat.st_mtime_ns, stat.st_size)
    known = _EXTRACTED.get(path)
    if known is None or known[0] != key:
        _EXTRACTED[path] = (key, fmpy.extract(path))
    return _EXTRACTED[path][1]


@atexit.register
def _at_exit():
    _release_pythonfmu_libraries()
    for _, folder in _EXTRACTED.values():
        shutil.rmtree(folder, ignore_errors=True)


def _release_pythonfmu_libraries():
    """Work around an exit crash in pythonfmu 0.7.0's wrapper ("corrupted double-linked
    list", rc 134). Its library cannot be unloaded (C++ unique symbols), so it stays until the
    process exits; the C++ exit handlers then destroy its static ``pyState`` pointer, and
    afterwards the library's destructor (``finalizePythonInterpreter``) resets that destroyed
    pointer and frees its object a second time (found with valgrind). Calling
    ``finalizePythonInterpreter`` here, while Python still runs and no instance is left,
    empties the pointer first (an instance still alive holds its own reference), so both later
    steps find nothing to free. Only libraries still
    loaded are touched (RTLD_NOLOAD)."""
    try:
        with open("/proc/self/maps", encoding="utf-8") as maps:
            paths = {line.split(None, 5)[5].strip() for line in maps if len(line.split(None, 5)) == 6}
    except OSError:
        return
    for path in sorted(p for p in paths if p.endswith(fmpy.sharedLibraryExtension) and "/binaries/" in p):
        try:
            library = ctypes.CDLL(path, mode=os.RTLD_NOLOAD)
        except OSError:
            continue
        if hasattr(library, "finalizePythonInterpreter"):
            library.finalizePythonInterpreter()


def unloadable(folder, identifier, platform: str = fmpy.platform) -> str | None:
    """Why the unpacked FMU in ``folder`` cannot be loaded safely here, or None: no binary for
    this platform, or a pythonfmu FMU without the Python module its wrapper runs (the wrapper
    then dereferences a null class and crashes the host)."""
    folder = Path(folder)
    binary = folder / "binaries" / platform / (identifier + fmpy.sharedLibraryExtension)
    if not binary.is_file():
        platforms = sorted(p.name for p in (folder / "binaries").iterdir()) if (folder / "binaries").is_dir() else []
        fix = "compile one from the C sources it carries (fmpy compile FILE.fmu)" \
            if any((folder / "sources").glob("*.c")) else f"rebuild it for {platform}"
        return f"has no binary for this platform ({platform}; it has {', '.join(platforms) or 'none'}): {fix}"
    module = folder / "resources" / "slavemodule.txt"
    if module.is_file():
        name = module.read_text(encoding="utf-8").strip()
        if not (folder / "resources" / f"{name}.py").is_file():
            return (f"is a pythonfmu FMU whose module resources/{name}.py is missing (named in "
                    "resources/slavemodule.txt): rebuild it")
    return None


