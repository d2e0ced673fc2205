"""Shared fixtures: the project's FMUs, built once per test session into build/fmus."""
import os
import sys
from pathlib import Path

import pytest

REPOSITORY = Path(__file__).resolve().parent.parent
FMU_DIR = REPOSITORY / "build" / "fmus"


@pytest.fixture(scope="session")
def fmus():
    """name → path of every built FMU (rebuilt from the sources at session start)."""
    from gantry_cosim.fmus import build_all
    return {p.stem: p for p in build_all(FMU_DIR, log=lambda message: None)}


_EXIT = {}


def pytest_sessionfinish(session, exitstatus):
    _EXIT["status"] = int(exitstatus)


def pytest_unconfigure(config):
    """Leave without the interpreter's native teardown once every result is reported. The FMUs'
    pythonfmu libraries and the engines loaded in this process (libcosim, ecos) are unloaded
    after Python has finalised, and that now and then corrupts the heap ("corrupted
    double-linked list", an abort after a fully passed run; the reliability issue tracks its
    cause). The tests themselves are unaffected: this only skips that teardown."""
    if "status" in _EXIT and os.environ.get("GANTRY_COSIM_FULL_TEARDOWN") != "1":
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(_EXIT["status"])
