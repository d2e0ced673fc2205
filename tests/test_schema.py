"""One function checks every table of a scenario against its dataclass (master/cosim_master/scenario/schema.py)."""
import pytest

from cosim_master.scenario.model import Adaptive, Iteration, Metric, Simulation, Validation
from cosim_master.scenario.schema import read_table


def read(cls, table, where="t."):
    problems = []
    return read_table(problems, table, cls, where), problems


def test_a_good_table_becomes_its_dataclass_and_omitted_keys_keep_their_defaults():
    sim, problems = read(Simulation, {"stop": 2, "step": 0.001, "algorithm": "jacobi", "order": ["a", "b"]})
    assert problems == [] and sim.stop == 2.0 and isinstance(sim.stop, float) and sim.algorithm == "jacobi"
    assert sim.extrapolation == 0 and sim.order == ["a", "b"] and sim.iteration == Iteration()


@pytest.mark.parametrize("cls, table, message", [
    (Simulation, {"stpe": 0.01}, "t.stpe: unknown key (allowed: adaptive, algorithm,"),
    (Simulation, {"step": -0.01}, "t.step = -0.01: must be > 0"),
    (Simulation, {"step": True}, "t.step = True: expected a number"),
    (Simulation, {"algorithm": "leapfrog"}, "t.algorithm = 'leapfrog': expected one of 'jacobi', 'gauss-seidel'"),
    (Simulation, {"extrapolation": 3}, "t.extrapolation = 3: expected one of 0, 1, 2"),
    (Simulation, {"extrapolation": 1.0}, "t.extrapolation = 1.0: expected an integer"),
    (Simulation, {"order": "frame"}, "t.order = 'frame': expected a list of FMU instance names"),
    (Iteration, {"relaxation": 1.5}, "t.relaxation = 1.5: expected \"aitken\", \"iqn-ils\" or a factor in (0, 1]"),
    (Iteration, {"sweep": "red-black"}, "t.sweep = 'red-black': expected one of 'gauss-seidel', 'jacobi'"),
    (Iteration, {"reuse": -1}, "t.reuse = -1: must be ≥ 0"),
    (Adaptive, {"variables": "payload.theta"}, "t.variables = 'payload.theta': expected a list of"),
    (Validation, {"horizon": 0.0}, "t.horizon = 0.0: must be > 0"),
    (Validation, {"until": "soon"}, "t.until = 'soon': expected a number"),
    (Metric, {"name": "peak", "expression": "x", "reduce": "median"}, "t.reduce = 'median': expected one of 'max'"),
])
def test_each_bad_key_or_value_is_named_with_what_is_wrong(cls, table, message):
    value, problems = read(cls, table)
    assert any(p.startswith(message) for p in problems), problems
    assert isinstance(value, cls)                 # the rest of the table is still read


def test_optional_fields_accept_nothing_and_internal_ones_are_not_keys():
    v, problems = read(Validation, {"until": None, "energy_tree": "x"})
    assert v.until is None and problems == ["t.energy_tree: unknown key (allowed: energy, energy_held, energy_scale, "
                                            "horizon, reference, until, variables)"]


def test_a_value_that_is_not_a_table_is_refused_by_name():
    sim, problems = read(Simulation, [1, 2], where="simulation.")
    assert problems == ["simulation = [1, 2]: expected a table"] and sim == Simulation()


def test_a_required_key_missing_or_refused_is_named_and_the_table_still_builds():
    from cosim_master.scenario.model import Connection
    c, problems = read(Connection, {"from": [], "extrapolation": 7})
    assert c.source is None and c.target is None
    assert problems == ["t.from = []: expected a string", "t.extrapolation = 7: expected one of 0, 1, 2", "t.to: required"]
