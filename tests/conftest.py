"""Shared fixtures: the project's FMUs, built once per test session into a temporary folder
that every scenario takes its FMUs from (COSIM_FMU_DIR, inherited by the CLI subprocesses), so
the tests write nothing into the working tree. Tests that need the FMUs are marked ``fmu``;
``pytest -m "not fmu"`` is the fast tier (physics and the master on mock slaves)."""
import os
from pathlib import Path

import pytest

REPOSITORY = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    """name → path of every FMU, built from the sources at session start."""
    from cosim_master.scenario import FMU_DIR_VARIABLE
    from gantry_cosim.fmus import build_all
    folder = tmp_path_factory.mktemp("fmus")
    built = {p.stem: p for p in build_all(folder, log=lambda message: None)}
    os.environ[FMU_DIR_VARIABLE] = str(folder)
    return built


def pytest_collection_modifyitems(items):
    for item in items:
        if "fmus" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.fmu)
