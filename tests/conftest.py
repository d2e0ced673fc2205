"""Shared fixtures: the project's FMUs (native, and their pythonfmu builds under python/), built
once per test session into a temporary folder
that every scenario takes its FMUs from (COSIM_FMU_DIR, inherited by the CLI subprocesses), so
the tests write nothing into the working tree. Tests that need the FMUs are marked ``fmu``;
``pytest -m "not fmu"`` is the fast tier (physics and the master on mock slaves)."""
import os
from pathlib import Path

import pytest

REPOSITORY = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def built(tmp_path_factory):
    """Every FMU (FMI 2.0 and 3.0), built from the sources at session start."""
    from cosim_master.scenario.reader import FMU_DIR_VARIABLE
    from gantry_cosim.fmu_builder import build_all
    folder = tmp_path_factory.mktemp("fmus")
    paths = build_all(folder, log=lambda message: None)
    os.environ[FMU_DIR_VARIABLE] = str(folder)
    return folder, paths


@pytest.fixture(scope="session")
def fmus(built):
    """name → path of every FMI 2.0 FMU."""
    folder, paths = built
    return {p.stem: p for p in paths if p.parent == folder}


@pytest.fixture(scope="session")
def fmus3(built):
    """name → path of every FMI 3.0 FMU."""
    folder, paths = built
    return {p.stem: p for p in paths if p.parent != folder}


@pytest.fixture(scope="session")
def python_fmus(built):
    """name → path of every FMI 2.0 pythonfmu build (the readable reference of the native FMUs)."""
    folder, _ = built
    return {p.stem: p for p in (folder / "python").glob("*.fmu")}


def pytest_collection_modifyitems(items):
    for item in items:
        if {"fmus", "fmus3", "python_fmus", "built"} & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.fmu)
