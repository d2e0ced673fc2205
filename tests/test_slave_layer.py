"""The adapter base (fmu_support.ModelSlave, with its FMI 2.0 binding) driven as pythonfmu's
wrapper drives it, in Python: values by value reference, outputs computed only when read,
misuse answered without raising. No FMU is built."""
import math

import pytest

from fmu_support import ModelSlave, Var
from fmu_support.fmi2 import slave_class


class Counter(ModelSlave):
    """x' = u; outputs x and 2x, and an on-demand x², counting how often each is computed."""
    PARAMETERS = (Var("x0", "m", 1.0, "start"),)
    INPUTS = (Var("u", "m/s", 0.0, "rate"),)
    OUTPUTS = (Var("x", "m", depends=()), Var("twice", "m", depends=()), Var("square", "m2", depends=()))
    ON_DEMAND = ("square",)

    def build(self):
        self.model = [self.values["x0"]]
        self.computed = {"outputs": 0, "on_demand": 0}

    def initialize(self):
        self.model[0] = self.values["x0"]

    def advance(self, t, h):
        self.model[0] += h * self.values["u"]

    def outputs(self):
        self.computed["outputs"] += 1
        return self.model[0], 2.0 * self.model[0]

    def outputs_on_demand(self):
        self.computed["on_demand"] += 1
        return (self.model[0] ** 2,)

    def model_state(self):
        return list(self.model)

    def restore_model_state(self, state):
        self.model = list(state)


def fmi3_class(slave):
    from fmu_support.fmi3 import slave_class as fmi3_slave_class
    return fmi3_slave_class(slave)


def started(compose=slave_class):
    slave = compose(Counter)(instance_name="counter")
    slave.logged = []
    slave.log = lambda message, status=None, *args, **kwargs: slave.logged.append(message)
    slave.setup_experiment(0.0)
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    return slave


def vr(slave, name):
    return next(r for r, v in slave.vars.items() if v.name == name)


@pytest.mark.parametrize("compose", [slave_class, fmi3_class], ids=["fmi2", "fmi3"])
def test_outputs_are_computed_when_read_not_in_do_step(compose):
    slave = started(compose)
    u, x, twice, square = (vr(slave, n) for n in ("u", "x", "twice", "square"))
    slave.set_real([u], [2.0])
    before = dict(slave.computed)
    for k in range(8):
        result = slave.do_step(0.25 * k, 0.25)
        assert result is True or result.status == 0
    assert slave.computed == before                       # nothing computed by stepping
    assert slave.get_real([x, twice]) == [5.0, 10.0]
    assert slave.get_real([twice, x]) == [10.0, 5.0]      # read again: not recomputed
    assert slave.computed["outputs"] == before["outputs"] + 1
    assert slave.computed["on_demand"] == before["on_demand"]
    assert slave.get_real([square]) == [25.0]
    assert slave.computed["on_demand"] == before["on_demand"] + 1


def test_outputs_read_after_the_next_inputs_still_describe_the_last_step():
    """A host may set the next step's inputs before it reads the outputs: they must not move."""
    slave = started()
    u, x = vr(slave, "u"), vr(slave, "x")
    slave.set_real([u], [1.0])
    slave.do_step(0.0, 0.5)
    slave.set_real([u], [100.0])
    assert slave.get_real([x]) == [1.5]


def test_state_rollback_restores_values_and_stale_outputs():
    slave = started()
    u, x = vr(slave, "u"), vr(slave, "x")
    slave.set_real([u], [1.0])
    slave.do_step(0.0, 1.0)
    saved = slave._get_fmu_state()
    slave.do_step(1.0, 1.0)
    assert slave.get_real([x]) == [3.0]
    slave._set_fmu_state(saved)
    assert slave.get_real([x]) == [2.0]
    assert slave.do_step(1.0, 1.0) and slave.get_real([x]) == [3.0]


def test_misuse_is_logged_and_answered_not_raised():
    slave = started()
    x = vr(slave, "x")
    result = slave.get_real([x, 999])
    assert result[0] == 1.0 and math.isnan(result[1])
    slave.set_real([x], [5.0])                            # an output cannot be set
    assert slave.get_real([x]) == [1.0]
    assert any("999 does not exist" in m for m in slave.logged)
    assert any("x (value reference" in m and "is an output" in m for m in slave.logged)
    # the same bad read again is logged again (its plan is not cached as a good one)
    count = len(slave.logged)
    slave.get_real([999])
    assert len(slave.logged) == count + 1


def test_outputs_of_the_wrong_length_are_reported_as_nan():
    slave = started()
    slave.outputs = lambda: (1.0,)                        # one value for two outputs
    slave.do_step(0.0, 0.1)
    assert all(math.isnan(v) for v in slave.get_real([vr(slave, "x"), vr(slave, "twice")]))
    assert any("gave 1 values for 2 outputs" in m for m in slave.logged)
