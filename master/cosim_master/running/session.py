"""A scenario's FMUs opened into their CoupledSystem and initialised together: set up,
parameters set, connected values exchanged at the start until they agree, initialisation
left, shared parameters checked. Used by a run, by the export (the coupled initial inputs)
and by hosts of their own (the benchmark's bare loop)."""
from contextlib import contextmanager
from typing import Callable, Iterator

import numpy as np

from cosim_master.errors import ScenarioError
from cosim_master.fmi.opening import open_slave
from cosim_master.running.system import CoupledSystem
from cosim_master.scenario.model import BASE_RUN, INPUTS_AT, Scenario


def recorded_reader(slaves: dict, names: list, system: CoupledSystem | None = None) -> Callable:
    """A function t -> values of ``names`` ("instance.variable"). With a ``system``, slaves
    whose coupling outputs the algorithm reads give their values from that same read."""
    groups = {}
    for i, full in enumerate(names):
        inst, var = full.split(".", 1)
        groups.setdefault(inst, ([], []))
        groups[inst][0].append(i)
        groups[inst][1].append(var)
    shared, own = [], []
    for inst, (idx, variables) in groups.items():
        where = slice(idx[0], idx[-1] + 1) if idx == list(range(idx[0], idx[-1] + 1)) else np.array(idx)
        if system is not None and system.also_read(inst, variables):
            shared.append((inst, where))
        else:
            own.append((slaves[inst], where, slaves[inst].refs(variables)))
    values = np.empty(len(names))

    def read(t):
        for inst, idx in shared:
            values[idx] = system.recorded[inst][1]
        for slave, idx, refs in own:
            values[idx] = slave.get_real(refs, t)
        return values
    return read


def gauss_seidel_order(scenario: Scenario) -> list:
    """The scenario's order, else one derived from the connections: a topological order of
    "source before target", where a cycle is broken by taking first the instance whose
    connected outputs have the fewest direct dependencies on inputs (declared in
    ModelStructure), ties in file order."""
    if scenario.simulation.order:
        return list(scenario.simulation.order)
    names = list(scenario.fmus)
    edges = {(c.source[0], c.target[0]) for c in scenario.connections}

    def feedthrough(name):
        interface = scenario.fmus[name].interface
        used = {c.source[1] for c in scenario.connections if c.source[0] == name}
        return sum(1 for v in used if v in interface and (interface.dependencies.get(v) is None
                                                          or interface.dependencies.get(v)))

    order, remaining = [], list(names)
    while remaining:
        free = [n for n in remaining if not any((m, n) in edges for m in remaining if m != n)]
        pick = free[0] if free else min(remaining, key=lambda n: (feedthrough(n), names.index(n)))
        order.append(pick)
        remaining.remove(pick)
    return order


def _exchange_initial_values(system, scenario, slaves, parameters, log_warning):
    """Set up and enter initialisation, then exchange at t0 until connected values agree."""
    sim = scenario.simulation
    for name, slave in slaves.items():
        slave.setup(sim.start, sim.stop)
        if parameters[name]:
            slave.set_start_values(parameters[name], sim.start)
        slave.enter_initialization(sim.start)
    previous = None
    for sweep in range(50):
        for name in system.order:
            feeds = system.feeds[name]
            if feeds:
                values = np.concatenate([system.read(src, sim.start)[index] for src, index, _, _ in feeds])
                slaves[name].set_real(system.input_refs[name], values.tolist(), sim.start)
        current = system.vector({n: system.read(n, sim.start) for n in system.outputs})
        if previous is not None and np.all(np.abs(current - previous)
                                           <= sim.initialization_tolerance * (1 + np.abs(current))):
            break
        previous = current
    else:
        log_warning("coupled initialisation did not settle in 50 sweeps")


def initialise(system: CoupledSystem, scenario: Scenario, parameters: dict, log_warning: Callable) -> None:
    """Set up, exchange the coupled initial values, leave initialisation and check the shared parameters."""
    slaves = system.slaves
    _exchange_initial_values(system, scenario, slaves, parameters, log_warning)
    for name in system.order:
        slaves[name].exit_initialization(scenario.simulation.start)
    _check_shared(scenario, slaves)


def coupled_system(scenario: Scenario, slaves: dict) -> CoupledSystem:
    """The scenario's connections between ``slaves`` (name → slave), in Gauss–Seidel order."""
    return CoupledSystem(slaves, scenario.connections, gauss_seidel_order(scenario), scenario.simulation.extrapolation,
                         {n: INPUTS_AT[f.inputs_at] for n, f in scenario.fmus.items()})


@contextmanager
def _loaded(scenario: Scenario):
    """The scenario's FMUs instantiated in their CoupledSystem; freed on exit."""
    slaves = {}
    try:
        for name, spec in scenario.fmus.items():
            slaves[name] = open_slave(spec.path, name, spec.interface)
        yield coupled_system(scenario, slaves)
    finally:
        for slave in slaves.values():
            slave.close()


@contextmanager
def initialized(scenario: Scenario, run_name: str = BASE_RUN) -> Iterator[CoupledSystem]:
    """The scenario's FMUs loaded and initialised in their CoupledSystem, its coupling outputs
    committed at the start; freed on exit (for hosts of their own, e.g. the benchmark's bare loop)."""
    with _loaded(scenario) as system:
        initialise(system, scenario, scenario.parameters_for(run_name), lambda m: None)
        system.commit(scenario.simulation.start, {n: system.read(n) for n in system.outputs})
        yield system


def coupled_initial_inputs(scenario: Scenario, run_name: str = BASE_RUN) -> dict:
    """{instance: {input: value}} of every connected input after the coupled initialisation
    (the fixed point an exported system starts from)."""
    with _loaded(scenario) as system:
        slaves = system.slaves
        _exchange_initial_values(system, scenario, slaves, scenario.parameters_for(run_name), lambda m: None)
        out = {name: {} for name in slaves}
        for c in scenario.connections:
            out[c.target[0]][c.target[1]] = slaves[c.target[0]].get_values([c.target[1]])[c.target[1]]
        for name in system.order:            # fmi2Terminate is not allowed in initialisation mode
            slaves[name].exit_initialization(scenario.simulation.start)
        return out


def _check_shared(scenario, slaves):
    """Refuse FMUs whose copies of a shared parameter disagree (naming both values)."""
    problems = []
    for shared in scenario.shared:
        values = {f"{i}.{v}": slaves[i].get_values([v])[v] for i, v in shared.targets}
        first = next(iter(values.items()), None)
        for key, value in values.items():
            if value != first[1]:
                problems.append(f"parameters.{shared.name}: {first[0]} = {first[1]!r} but {key} = {value!r}")
    if problems:
        raise ScenarioError(problems, scenario.source)
