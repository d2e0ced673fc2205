"""A minimal fmpy driver for tests of single FMUs (the master is tested elsewhere)."""
from cosim_master.fmi.fmi2_slave import FmuSlave


def instance(path, name="unit", parameters=None, inputs=None, initialize=True):
    """An instantiated FmuSlave, initialised (exit initialisation done) unless told otherwise."""
    slave = FmuSlave(path, name)
    slave.setup(0.0, 20.0)
    if parameters:
        slave.set_start_values(parameters, 0.0)
    slave.enter_initialization(0.0)
    if inputs:
        slave.set_start_values(inputs, 0.0)
    if initialize:
        slave.exit_initialization(0.0)
    return slave


def reals(slave, names):
    return list(slave.get_real(slave.refs(names)))


def step(slave, t, h, inputs=None):
    if inputs:
        slave.set_real(slave.refs(list(inputs)), list(inputs.values()), t)
    slave.do_step(t, h)
