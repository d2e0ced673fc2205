"""A scenario's TOML document checked as a whole against the FMUs it names, into a
``model.Scenario``; every problem is collected and reported together, each naming the key
and the value (ScenarioError names the file). The recorded columns and what is computed from
them are checked in ``columns``, the [[limits]] in ``limits``."""
from pathlib import Path

from cosim_master.errors import ScenarioError
from cosim_master.fmi.interface import FmuInterface, unit_mismatch
from cosim_master.scenario.columns import check as check_columns
from cosim_master.scenario.limits import exceeded_limits, parse_limits
from cosim_master.scenario.model import Adaptive, Connection, FmuSpec, Iteration, Scenario, SharedParameter, Simulation
from cosim_master.scenario.problems import Problems, check_start_value, plain_name, reference
from cosim_master.scenario.schema import read_table

MAX_STEPS = 10 ** 9
TABLES = {"name", "description", "simulation", "fmus", "parameters", "connections", "output", "variants",
          "derived", "figures", "validation", "metrics", "limits"}


def parse_scenario(raw: dict, source: Path | str, check_limits: bool = True) -> Scenario:
    """Validate a parsed TOML document; returns a Scenario or raises ScenarioError.
    ``check_limits``: refuse a run beyond the scenario's [[limits]]."""
    source = Path(source)
    problems = Problems()
    problems.unknown(raw, TABLES, "")
    sim = _simulation(problems, raw)
    fmus = _fmus(problems, raw, source.parent)
    scenario = Scenario(name=str(raw.get("name", source.stem)), source=source,
                        description=str(raw.get("description", "")), simulation=sim, fmus=fmus)
    if not plain_name(scenario.name):
        problems.append(f"name = {scenario.name!r}: a scenario's name is its results folder's name: a plain name, "
                        "no path (no '/', '\\', leading '.')")
    if sim.stop > sim.start and sim.step > 0 and not sim.start + sim.step > sim.start:
        problems.append(f"simulation.step = {sim.step!r}: at start = {sim.start!r} it advances no time "
                        "(below the resolution of a float there); a run would take no step")
    if sim.order is not None and sorted(sim.order) != sorted(fmus):
        problems.append(f"simulation.order = {sim.order!r}: must list every FMU instance once ({', '.join(fmus)})")
    _shared(problems, raw, scenario)
    _connections(problems, raw, scenario)
    check_columns(problems, raw, scenario)
    if not problems:
        scenario.limits = parse_limits(problems, raw, scenario.parameter_names())
        if check_limits:                       # measurements (stability, validate-steps) go beyond them
            problems.extend(exceeded_limits(scenario.limits, sim, scenario.instance_values))
    if problems:
        raise ScenarioError(problems, source)
    scenario.raw = raw
    return scenario


def _simulation(problems, raw):
    where = "simulation."
    sim = read_table(problems, raw.get("simulation", {}), Simulation, where, skip=("iteration", "adaptive"))
    if not sim.stop > sim.start:
        problems.append(f"{where}stop = {sim.stop!r}: must exceed start = {sim.start!r}")
    elif sim.step > 0:
        n = (sim.stop - sim.start) / sim.step
        if n > MAX_STEPS:
            problems.append(f"{where}step = {sim.step!r}: gives {n:.3g} steps over [{sim.start}, {sim.stop}], more "
                            f"than the {MAX_STEPS:.0e} a run may take; use a larger step or a shorter interval")
        elif abs(n - round(n)) > 1e-9 * max(1.0, n):
            problems.append(f"{where}step = {sim.step!r}: does not divide [{sim.start}, {sim.stop}] into whole "
                            f"steps ({n:.6g}); e.g. step = {(sim.stop - sim.start) / max(1, round(n)):.9g}")
    table = raw.get("simulation", {})
    if isinstance(table, dict):
        sim.iteration = read_table(problems, table.get("iteration", {}), Iteration, where + "iteration.")
        sim.adaptive = read_table(problems, table.get("adaptive", {}), Adaptive, where + "adaptive.")
        if sim.adaptive.min_step > sim.adaptive.max_step:
            problems.append(f"{where}adaptive.min_step = {sim.adaptive.min_step!r}: exceeds max_step = "
                            f"{sim.adaptive.max_step!r}")
    return sim


def _fmus(problems, raw, base):
    fmus = {}
    table = raw.get("fmus", {})
    if not isinstance(table, dict) or not table:
        problems.append("fmus: at least one [fmus.NAME] table with a path is required")
        return fmus
    for name, spec in table.items():
        where = f"fmus.{name}."
        if not isinstance(spec, dict):
            problems.append(f"fmus.{name} = {spec!r}: expected a table")
            continue
        if "path" not in spec or not isinstance(spec["path"], str):
            problems.unknown(spec, {"path", "parameters", "inputs_at"}, where)
            problems.append(f"{where}path: required, the FMU file relative to the scenario file")
            continue
        fmu = read_table(problems, spec, FmuSpec, where, name=name)
        path = fmu.path = (base / fmu.path).resolve()
        fmu.parameters = dict(fmu.parameters)
        if not path.is_file():
            problems.append(f"{where}path = {spec['path']!r}: no such file {path}")
        else:
            try:
                fmu.interface = FmuInterface.read(path)
            except Exception as error:  # a corrupt archive or model description
                problems.append(f"{where}path = {spec['path']!r}: not a readable FMU ({error})")
        fmus[name] = fmu
    for name, fmu in fmus.items():
        if fmu.interface is not None:
            for key, value in fmu.parameters.items():
                check_start_value(problems, f"fmus.{name}.parameters.{key}", fmu.interface, key, value)
    return fmus


def _shared(problems, raw, scenario):
    table = raw.get("parameters", {})
    if not isinstance(table, dict):
        problems.append(f"parameters = {table!r}: expected a table of shared parameters")
        return
    for name, spec in table.items():
        where = f"parameters.{name}"
        if not isinstance(spec, dict) or "value" not in spec or not isinstance(spec.get("to"), list):
            problems.append(f"{where} = {spec!r}: expected {{ value = ..., to = [\"instance.variable\", ...] }}")
            continue
        shared = read_table(problems, spec, SharedParameter, where + ".", name=name)
        if shared.targets is None:
            continue
        targets = [reference(problems, t, f"{where}.to", scenario.fmus) for t in shared.targets]
        shared.targets = targets = [t for t in targets if t is not None]
        for inst, var in targets:
            fmu = scenario.fmus[inst]
            if fmu.interface is not None:
                check_start_value(problems, f"{where} (to {inst}.{var})", fmu.interface, var, spec["value"])
            if var in fmu.parameters and fmu.parameters[var] != spec["value"]:
                problems.append(f"fmus.{inst}.parameters.{var} = {fmu.parameters[var]!r} disagrees with the "
                                f"shared {where} = {spec['value']!r}: set it once, in [parameters]")
        scenario.shared.append(shared)


def _connections(problems, raw, scenario):
    seen = {}
    connections = raw.get("connections", [])
    if not isinstance(connections, list):
        problems.append(f"connections = {connections!r}: expected an array of tables [[connections]]")
        return
    for i, c in enumerate(connections):
        where = f"connections[{i}]"
        if not isinstance(c, dict) or not {"from", "to"} <= set(c):
            problems.append(f"{where} = {c!r}: expected the keys 'from', 'to' and optionally 'extrapolation'")
            continue
        connection = problems.read(c, Connection, where + ".")
        if connection is None:
            continue
        src = reference(problems, connection.source, f"{where}.from", scenario.fmus, ("output",))
        dst = reference(problems, connection.target, f"{where}.to", scenario.fmus, ("input",))
        if src is None or dst is None:
            continue
        if src[0] == dst[0]:
            problems.append(f"{where}: {c['from']} -> {c['to']} connects an FMU to itself")
        a, b = scenario.fmus[src[0]].interface, scenario.fmus[dst[0]].interface
        if a is not None and b is not None:
            ts, td = a[src[1]].kind, b[dst[1]].kind
            if ts != td:
                problems.append(f"{where}: {c['from']} ({ts}) -> {c['to']} ({td}): incompatible types")
            elif ts != "Real":
                problems.append(f"{where}: {c['from']} is {ts}; only Real connections are supported")
            elif unit_mismatch(a, src[1], b, dst[1]):
                problems.append(f"{where}: {c['from']} -> {c['to']}: {unit_mismatch(a, src[1], b, dst[1])}")
        if dst in seen:
            problems.append(f"{where}.to = {c['to']!r}: already driven by connections[{seen[dst]}]")
        seen[dst] = i
        connection.source, connection.target = src, dst
        scenario.connections.append(connection)
