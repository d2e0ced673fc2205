"""Shared fixtures: the project's FMUs, built once per test session into build/fmus."""
from pathlib import Path

import pytest

REPOSITORY = Path(__file__).resolve().parent.parent
FMU_DIR = REPOSITORY / "build" / "fmus"


@pytest.fixture(scope="session")
def fmus():
    """name → path of every built FMU (rebuilt from the sources at session start)."""
    from gantry_cosim.fmus import build_all
    return {p.stem: p for p in build_all(FMU_DIR, log=lambda message: None)}

