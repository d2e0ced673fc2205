"""The compiled stepping core (master/cosim_master/running/core.c) against the Python step loop: the same rows, bit
for bit, for Jacobi and Gauss–Seidel, FMI 2.0 and mixed systems, through a failure mid-chunk,
and the same error."""
import shutil

import numpy as np
import pytest

from cosim_master import load_scenario, run
from cosim_master.running.core import Core, library
from conftest import REPOSITORY

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
SCENARIOS = REPOSITORY / "scenarios"


def both(scenario, run_name="base"):
    return run(scenario, run_name, compiled=True), run(scenario, run_name, compiled=False)


def takes(scenario):
    """Whether the core takes the scenario's base run."""
    from cosim_master.running.session import initialized, recorded_reader
    from cosim_master.running.schemes import make_algorithm
    with initialized(scenario) as system:
        recorded_reader(system.slaves, scenario.outputs, system)
        return Core.eligible(system, make_algorithm(scenario.simulation, lambda message: None), scenario.outputs)


@pytest.mark.parametrize("path, algorithm", [("paper/bang-bang-12m.toml", "gauss-seidel"),
                                             ("paper/bang-bang-12m.toml", "jacobi"),
                                             ("fmi3/mixed.toml", "gauss-seidel"),
                                             ("paper/msd-pendulum.toml", "gauss-seidel")])
def test_the_compiled_core_gives_the_python_loop_s_rows(fmus, fmus3, path, algorithm):
    """4 s (800 steps, several chunks of 256 and a partial one), every recorded column equal."""
    scenario = load_scenario(SCENARIOS / path, algorithm=algorithm, stop=4.0)
    assert takes(scenario)
    fast, slow = both(scenario)
    assert fast.completed and slow.completed
    assert fast.steps == slow.steps and fast.iterations == slow.iterations
    for name in slow.data.dtype.names:
        assert np.array_equal(fast.data[name], slow.data[name]), name


def test_a_failure_inside_a_chunk_ends_both_loops_alike(fmus):
    """The 60 m drive slams the trolley into the buffer (test_master): the same steps recorded,
    the same error, from the middle of a chunk."""
    scenario = load_scenario(SCENARIOS / "paper" / "bang-bang-12m.toml", settings={"payload.bb_distance": 60.0})
    assert takes(scenario)
    fast, slow = both(scenario)
    assert not fast.completed and fast.error == slow.error, (fast.error, slow.error)
    assert len(fast.data) == len(slow.data) and len(fast.data) % 256 != 1
    for name in slow.data.dtype.names:
        assert np.array_equal(fast.data[name], slow.data[name]), name


def test_the_core_takes_only_what_it_can_do_alike(fmus):
    """Extrapolated inputs and the iterative and adaptive schemes stay in the Python loop."""
    assert library() is not None
    for settings, expected in (({}, True), ({"simulation.extrapolation": 1}, False),
                               ({"simulation.algorithm": "iterative"}, False)):
        scenario = load_scenario(SCENARIOS / "paper" / "bang-bang-12m.toml", settings=settings, stop=0.01)
        assert takes(scenario) is expected, settings
