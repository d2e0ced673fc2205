"""Scenario files (TOML) parsed into typed objects and validated as a whole before anything runs.

Every problem is collected and reported together; each names the file, the key and the
value. Nothing here knows about cranes: FMUs, parameters, connections, outputs, variants
(runs beside the base one with other parameters), derived columns and figures are generic.
"""
import copy
import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from cosim_master.errors import ScenarioError
from cosim_master.scenario.expressions import parse_expression
from cosim_master.scenario.limits import exceeded_limits, parse_limits
from cosim_master.scenario.schema import option, read_table
from cosim_master.running.schemes import ALGORITHMS, EXTRAPOLATION_ORDERS
from cosim_master.fmi.fmi2_slave import kind, read_model

BASE_RUN = "base"
# where in a step [t, t + h] an FMU applies its held inputs, as a fraction of h
INPUTS_AT = {"start": 0.0, "middle": 0.5, "end": 1.0}




REDUCTIONS = ("max", "min", "mean", "final", "ptp", "maxabs", "settle")


def _relaxation(value):
    if value in ("aitken", "iqn-ils"):
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value <= 1:
        return 'expected "aitken", "iqn-ils" or a factor in (0, 1]'
    return None


def _order(value):
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        return "expected a list of FMU instance names"
    return None


@dataclass
class Iteration:
    """Strong coupling per step: convergence when |Δy| ≤ abs_tol + rel_tol |y| for every
    coupling output; relaxation a constant factor, "aitken" or "iqn-ils" (quasi-Newton, reusing
    the secant pairs of the last ``reuse`` steps); ``sweep``: how one iteration steps the slaves."""
    abs_tol: float = option(1e-10, positive=True)
    rel_tol: float = option(1e-8, minimum=0.0)
    max_iterations: int = option(30, kind=int, positive=True)
    relaxation: object = option("aitken", kind=object, check=_relaxation)
    reuse: int = option(8, kind=int, minimum=0)
    sweep: str = option("gauss-seidel", kind=str, choices=("gauss-seidel", "jacobi"))


@dataclass
class Adaptive:
    """Error-controlled communication step (step doubling): tolerances of the weighted RMS
    norm, safety factor and step bounds [s]; ``variables``: the error-controlled outputs
    (default: the coupling outputs)."""
    abs_tol: float = option(1e-6, positive=True)
    rel_tol: float = option(1e-4, minimum=0.0)
    safety: float = option(0.9, positive=True)
    min_step: float = option(1e-5, positive=True)
    max_step: float = option(0.05, positive=True)
    variables: list = option(factory=list, kind="names")


@dataclass
class Validation:
    """What a step-size study compares: ``reference`` names a reference solver known to the
    tool running the study, or a CSV file of reference values (a path relative to the scenario
    file; none: Richardson estimates only), ``variables`` the compared outputs, ``energy`` an
    expression whose drift from its initial value is reported (also relative to max
    |energy_scale|), ``until`` the end of the comparison [s] (e.g. before a first contact),
    ``horizon`` how long each step also runs to check its energy for growth [s]."""
    reference: str = option("", kind=str)
    variables: list = option(factory=list, kind="names")
    energy: str = option("", kind=str)
    energy_tree: object = option(None, internal=True)
    energy_scale: str = option("", kind=str)
    energy_scale_tree: object = option(None, internal=True)
    until: float = option(None, optional=True)
    horizon: float = option(None, optional=True, positive=True)


@dataclass
class Metric:
    """A number summarising a run (summary.json, sweeps): ``reduce`` (REDUCTIONS) of an
    expression of recorded columns over t ≥ ``after``; "settle" is the time from which
    |expression| stays within ``band`` to the end (NaN if it never does)."""
    name: str = option(kind=str)
    expression: str = option(kind=str)
    reduce: str = option("maxabs", kind=str, choices=REDUCTIONS)
    after: float = option(None, optional=True)
    tree: object = option(None, internal=True)
    band: float = option(None, optional=True, positive=True)


@dataclass
class Simulation:
    """The run: [start, stop] in steps of ``step`` [s], the coupling algorithm (schemes), the
    Gauss–Seidel order (FMU instances), the input extrapolation order, the tolerance of the
    coupled initialisation, and the iterative and adaptive schemes' settings."""
    start: float = option(0.0)
    stop: float = option(1.0)
    step: float = option(0.01, positive=True)
    algorithm: str = option("gauss-seidel", kind=str, choices=ALGORITHMS)
    order: list = option(None, kind=object, optional=True, check=_order)
    extrapolation: int = option(0, kind=int, choices=EXTRAPOLATION_ORDERS)
    initialization_tolerance: float = option(1e-12, positive=True)
    iteration: Iteration = option(factory=Iteration, kind=object)
    adaptive: Adaptive = option(factory=Adaptive, kind=object)

    @property
    def steps(self) -> int:
        return int(round((self.stop - self.start) / self.step))


@dataclass
class FmuSpec:
    """One FMU instance. inputs_at: where in a step [t, t + h] the FMU applies its held inputs,
    "middle" (held constant over the step, e.g. explicit RK), "end" (applied at t + h, e.g. an
    implicit Newmark-β load) or "start" (taken as the state at t and moved on by the FMU
    itself: it gets the values at t, never ones from later in the step): extrapolated inputs
    are evaluated there."""
    name: str = option(kind=str, internal=True)
    path: Path = option(kind=str)        # the file's text in the table, its resolved Path once read
    parameters: dict = option(factory=dict, kind=dict)
    inputs_at: str = option("middle", kind=str, choices=tuple(INPUTS_AT))
    model: object = option(None, internal=True)      # fmpy ModelDescription, read during validation


@dataclass
class Connection:
    """An output driving an input: ``source`` and ``target`` are "instance.variable" in the
    file and (instance, variable) once resolved; ``extrapolation`` this connection's order
    (None: [simulation] extrapolation)."""
    source: tuple = option(kind=str, key="from")
    target: tuple = option(kind=str, key="to")
    extrapolation: int = option(None, kind=int, optional=True, choices=EXTRAPOLATION_ORDERS)

    def __str__(self):
        return f"{'.'.join(self.source)} -> {'.'.join(self.target)}"


@dataclass
class SharedParameter:
    """One value set once for several FMU parameters (e.g. a mass both FMUs need); ``targets``
    "instance.variable" in the file, (instance, variable) once resolved."""
    name: str = option(kind=str, internal=True)
    value: object = option(kind=object)
    targets: list = option(kind="names", key="to")


@dataclass
class Output:
    """[output]: the recorded variables, "instance.variable" (None: every Real output)."""
    variables: list = option(None, kind="names", optional=True)


@dataclass
class RunParameters:
    """[variants.NAME]: the parameter values of a run beside the base run."""
    parameters: dict = option(factory=dict, kind=dict)


@dataclass
class Derived:
    """A column computed from recorded ones (``expression``) after the runs, in ``unit``."""
    name: str = option(kind=str)
    expression: str = option(kind=str)
    unit: str = option("", kind=str)
    tree: object = option(None, internal=True)


@dataclass
class Series:
    """One line of a figure: column ``y`` against ``x`` of run ``run``."""
    y: str = option(kind=str)
    x: str = option("time", kind=str)
    run: str = option(BASE_RUN, kind=str)
    label: str = option("", kind=str)
    style: str = option("-", kind=str)


@dataclass
class Figure:
    """A PNG of its ``series``."""
    file: str = option(kind=str)
    title: str = option("", kind=str)
    ylabel: str = option("", kind=str)
    xlabel: str = option("time [s]", kind=str)
    series: list = option(factory=list, kind=object)


@dataclass
class Scenario:
    name: str
    source: Path
    description: str = ""
    simulation: Simulation = field(default_factory=Simulation)
    fmus: dict = field(default_factory=dict)
    connections: list = field(default_factory=list)
    shared: list = field(default_factory=list)
    outputs: list = field(default_factory=list)
    variants: dict = field(default_factory=dict)      # name → {"instance.variable": value}
    derived: list = field(default_factory=list)
    figures: list = field(default_factory=list)
    validation: Validation = field(default_factory=Validation)
    metrics: list = field(default_factory=list)
    limits: list = field(default_factory=list)        # measured stability limits (limits.py)
    raw: dict = field(default=None, repr=False)

    def runs(self) -> list:
        """Run names: the base run, then every variant."""
        return [BASE_RUN] + list(self.variants)

    def parameters_for(self, run: str) -> dict:
        """{instance: {variable: value}} for one run: shared values, FMU parameters (which --set
        changes), then the variant's."""
        values = {name: dict(spec.parameters) for name, spec in self.fmus.items()}
        for shared in self.shared:
            for inst, var in shared.targets:
                values[inst].setdefault(var, shared.value)
        if run != BASE_RUN:
            for key, value in self.variants[run].items():
                inst, var = key.split(".", 1)
                values[inst][var] = value
        return values

    def instance_values(self, instance: str, run: str = BASE_RUN) -> dict:
        """{parameter: value} of one FMU instance in a run: its model's start values, the
        run's values on top."""
        convert = {"Real": float, "Integer": int, "Boolean": lambda s: str(s).lower() in ("true", "1"),
                   "String": str}
        values = {v.name: convert[kind(v)](v.start) for v in self.fmus[instance].model.modelVariables
                  if v.causality == "parameter"}
        values.update(self.parameters_for(run)[instance])
        return values

    def with_overrides(self, step: float | None = None, algorithm: str | None = None, settings: dict | None = None,
                       stop: float | None = None, extrapolation: int | None = None,
                       check_limits: bool = True) -> "Scenario":
        """A validated copy with CLI/API overrides; ``settings`` maps "instance.variable" or
        "simulation.key" to values."""
        raw = copy.deepcopy(self.raw)
        sim = raw.setdefault("simulation", {})
        for key, value in (("step", step), ("algorithm", algorithm), ("stop", stop),
                           ("extrapolation", extrapolation)):
            if value is not None:
                sim[key] = value
        for key, value in (settings or {}).items():
            head, _, tail = key.partition(".")
            if head == "simulation":
                sim[tail] = value
            elif head in raw.get("fmus", {}):
                raw["fmus"][head].setdefault("parameters", {})[tail] = value
            elif head in raw.get("parameters", {}):
                raw["parameters"][head]["value"] = value
            else:
                raise ScenarioError([f"--set {key}: '{head}' is neither an FMU instance, a shared "
                                     "parameter nor 'simulation'"], self.source)
        return parse_scenario(raw, self.source, check_limits)


def load_scenario(path: Path | str, check_limits: bool = True, **overrides) -> "Scenario":
    """Read and validate a scenario file; raises ScenarioError listing every problem.

    A file may start from another with ``extends = "base.toml"``: tables are merged key by key,
    arrays of tables ([[connections]], [[derived]], [[figures]], [[metrics]], [[limits]]) are
    appended to, unless listed in ``replace = [...]``, and other values are replaced; FMU paths
    stay relative to the file naming them.
    ``check_limits``: refuse a run beyond the scenario's [[limits]] (off for the studies that
    measure them).
    """
    path = Path(path)
    scenario = parse_scenario(_read(path, ()), path, check_limits and not overrides)
    return scenario.with_overrides(check_limits=check_limits, **overrides) if overrides else scenario


def _read(path, chain):
    if path.resolve() in chain:
        raise ScenarioError([f"extends: circular chain {' -> '.join(str(p) for p in chain + (path,))}"], path)
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except (FileNotFoundError, IsADirectoryError):
        raise ScenarioError(["scenario file not found"], path) from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise ScenarioError([f"not valid TOML: {error}"], path) from None
    fmus = raw.get("fmus", {})
    elsewhere = os.environ.get(FMU_DIR_VARIABLE)
    for spec in (fmus.values() if isinstance(fmus, dict) else []):
        if isinstance(spec, dict) and isinstance(spec.get("path"), str):
            spec["path"] = str((path.parent / spec["path"]).resolve())
            if elsewhere:
                named = Path(spec["path"])
                for candidate in (Path(elsewhere) / named.parent.name / named.name, Path(elsewhere) / named.name):
                    if candidate.is_file():
                        spec["path"] = str(candidate.resolve())
                        break
    validation = raw.get("validation")
    if isinstance(validation, dict) and str(validation.get("reference", "")).endswith(".csv"):
        validation["reference"] = str((path.parent / validation["reference"]).resolve())
    base = raw.pop("extends", None)
    replace = raw.pop("replace", [])
    if base is None:
        if replace:
            raise ScenarioError([f"replace = {replace!r}: only a scenario that extends another replaces"], path)
        return raw
    if not isinstance(base, str):
        raise ScenarioError([f"extends = {base!r}: expected the path of a scenario file"], path)
    if not isinstance(replace, list) or not all(r in TABLE_ARRAYS for r in replace):
        raise ScenarioError([f"replace = {replace!r}: expected a list of {', '.join(TABLE_ARRAYS)}"], path)
    return _merge(_read(path.parent / base, chain + (path.resolve(),)), raw, set(replace))


# a folder to take every FMU from, by its folder and file name (fmi3/X.fmu) or file name alone,
# instead of the folder a scenario names (when the file is there): for test sessions and
# installations that build the FMUs elsewhere
FMU_DIR_VARIABLE = "COSIM_FMU_DIR"
TABLE_ARRAYS = ("connections", "derived", "figures", "metrics", "limits")
MAX_STEPS = 10 ** 9


BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def _unit(model, name):
    """(unit name, (exponents, factor, offset) or None) of variable ``name``; ("", None) for none."""
    variable = next(v for v in model.modelVariables if v.name == name)
    unit = variable.unit or (variable.declaredType.unit if variable.declaredType else None) or ""
    definition = next((u for u in model.unitDefinitions if u.name == unit), None)
    base = definition.baseUnit if definition is not None else None
    return unit, (None if base is None else (tuple(getattr(base, k) for k in BASE_UNITS), base.factor, base.offset))


def unit_mismatch(source_model: object, source: str, target_model: object, target: str) -> str:
    """Why a value of ``source`` cannot feed ``target`` unconverted, or None. Accepted: a side
    without a unit, equal unit names, or units whose FMI definitions are the same (SI
    exponents, factor and offset). The master converts no values."""
    (a, da), (b, db) = _unit(source_model, source), _unit(target_model, target)
    if not a or not b or a == b:
        return None
    if da is None or db is None:
        return f"units {a!r} and {b!r} differ and the FMUs do not define them as the same unit"
    if da == db:
        return None
    if da[0] == db[0]:
        return (f"units {a!r} and {b!r} measure the same quantity on different scales (factor {da[1]:g} vs "
                f"{db[1]:g}, offset {da[2]:g} vs {db[2]:g}); the master does not convert values")
    return f"incompatible units: {a!r} -> {b!r}"


def _merge(base, override, replace=frozenset()):
    """Tables merge key by key; the arrays of tables (TABLE_ARRAYS) append the override's
    entries to the base's, unless named in ``replace``; every other value is replaced."""
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(base.get(key), dict):
            out[key] = _merge(base[key], value)
        elif key in TABLE_ARRAYS and key not in replace and isinstance(value, list) \
                and isinstance(base.get(key), list):
            out[key] = base[key] + value
        else:
            out[key] = value
    return out


class _Problems(list):
    def unknown(self, table, allowed, where):
        for key in table:
            if key not in allowed:
                self.append(f"{where}{key}: unknown key (allowed: {', '.join(sorted(allowed))})")

    def array(self, raw, key):
        """raw[key] as a list of tables ([[key]]), else a problem and []."""
        value = raw.get(key, [])
        if not isinstance(value, list):
            self.append(f"{key} = {value!r}: expected an array of tables [[{key}]]")
            return []
        return value


def _reference(problems, text, where, fmus, causalities=None):
    """Split "instance.variable" and check it exists (with one of ``causalities``)."""
    if not isinstance(text, str) or "." not in text:
        problems.append(f"{where} = {text!r}: expected \"instance.variable\"")
        return None
    inst, var = text.split(".", 1)
    if inst not in fmus:
        problems.append(f"{where} = {text!r}: no FMU instance '{inst}' (instances: {', '.join(fmus) or 'none'})")
        return None
    model = fmus[inst].model
    if model is None:
        return inst, var
    variables = {v.name: v for v in model.modelVariables}
    if var not in variables:
        problems.append(f"{where} = {text!r}: {fmus[inst].path.name} has no variable '{var}'")
        return None
    if causalities and variables[var].causality not in causalities:
        problems.append(f"{where} = {text!r}: '{var}' is {variables[var].causality}, expected "
                        + " or ".join(causalities))
        return None
    return inst, var


def _parse_simulation(problems, raw):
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


def _parse_fmus(problems, raw, base):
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
                fmu.model = read_model(path)
            except Exception as error:  # a corrupt archive or model description
                problems.append(f"{where}path = {spec['path']!r}: not a readable FMU ({error})")
        fmus[name] = fmu
    for name, fmu in fmus.items():
        if fmu.model is None:
            continue
        variables = {v.name: v for v in fmu.model.modelVariables}
        for key, value in fmu.parameters.items():
            _check_start_value(problems, f"fmus.{name}.parameters.{key}", variables, key, value)
    return fmus


def _check_start_value(problems, where, variables, key, value):
    v = variables.get(key)
    if v is None:
        problems.append(f"{where} = {value!r}: the FMU has no variable '{key}'")
    elif v.causality not in ("parameter", "input") or v.variability == "constant":
        problems.append(f"{where} = {value!r}: '{key}' is {v.causality} ({v.variability}), not a settable "
                        "parameter or input")
    else:
        expected = {"Real": (int, float), "Integer": (int,), "Boolean": (bool,), "String": (str,)}[kind(v)]
        if isinstance(value, bool) and kind(v) != "Boolean" or not isinstance(value, expected):
            problems.append(f"{where} = {value!r}: '{key}' is of type {kind(v)}")
        elif kind(v) == "Real" and not math.isfinite(value):
            problems.append(f"{where} = {value!r}: must be finite")


def parse_scenario(raw: dict, source: Path | str, check_limits: bool = True) -> "Scenario":
    """Validate a parsed TOML document; returns a Scenario or raises ScenarioError."""
    source = Path(source)
    problems = _Problems()
    problems.unknown(raw, {"name", "description", "simulation", "fmus", "parameters", "connections",
                           "output", "variants", "derived", "figures", "validation", "metrics", "limits"}, "")
    sim = _parse_simulation(problems, raw)
    fmus = _parse_fmus(problems, raw, source.parent)
    scenario = Scenario(name=str(raw.get("name", source.stem)), source=source,
                        description=str(raw.get("description", "")), simulation=sim, fmus=fmus)
    if sim.order is not None:
        if (not isinstance(sim.order, list) or not all(isinstance(n, str) for n in sim.order)
                or sorted(sim.order) != sorted(fmus)):
            problems.append(f"simulation.order = {sim.order!r}: must list every FMU instance once "
                            f"({', '.join(fmus)})")
    _parse_shared(problems, raw, scenario)
    _parse_connections(problems, raw, scenario)
    _parse_output(problems, raw, scenario)
    _parse_validation(problems, raw, scenario)
    _parse_metrics(problems, raw, scenario)
    if not problems:
        scenario.limits = parse_limits(problems, raw, scenario)
        if check_limits:                       # measurements (stability, validate-steps) go beyond them
            problems.extend(exceeded_limits(scenario))
    if problems:
        raise ScenarioError(problems, source)
    scenario.raw = raw
    return scenario


def _parse_shared(problems, raw, scenario):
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
        targets = [_reference(problems, t, f"{where}.to", scenario.fmus) for t in shared.targets]
        shared.targets = targets = [t for t in targets if t is not None]
        for inst, var in targets:
            fmu = scenario.fmus[inst]
            if fmu.model is not None:
                _check_start_value(problems, f"{where} (to {inst}.{var})",
                                   {v.name: v for v in fmu.model.modelVariables}, var, spec["value"])
            if var in fmu.parameters and fmu.parameters[var] != spec["value"]:
                problems.append(f"fmus.{inst}.parameters.{var} = {fmu.parameters[var]!r} disagrees with the "
                                f"shared {where} = {spec['value']!r}: set it once, in [parameters]")
        scenario.shared.append(shared)


def _parse_connections(problems, raw, scenario):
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
        count = len(problems)
        connection = read_table(problems, c, Connection, where + ".")
        if len(problems) > count:
            continue
        src = _reference(problems, connection.source, f"{where}.from", scenario.fmus, ("output",))
        dst = _reference(problems, connection.target, f"{where}.to", scenario.fmus, ("input",))
        if src is None or dst is None:
            continue
        if src[0] == dst[0]:
            problems.append(f"{where}: {c['from']} -> {c['to']} connects an FMU to itself")
        ms, md = scenario.fmus[src[0]].model, scenario.fmus[dst[0]].model
        if ms is not None and md is not None:
            ts = next(kind(v) for v in ms.modelVariables if v.name == src[1])
            td = next(kind(v) for v in md.modelVariables if v.name == dst[1])
            if ts != td:
                problems.append(f"{where}: {c['from']} ({ts}) -> {c['to']} ({td}): incompatible types")
            elif ts != "Real":
                problems.append(f"{where}: {c['from']} is {ts}; only Real connections are supported")
            elif unit_mismatch(ms, src[1], md, dst[1]):
                problems.append(f"{where}: {c['from']} -> {c['to']}: {unit_mismatch(ms, src[1], md, dst[1])}")
        if dst in seen:
            problems.append(f"{where}.to = {c['to']!r}: already driven by connections[{seen[dst]}]")
        seen[dst] = i
        connection.source, connection.target = src, dst
        scenario.connections.append(connection)


def _parse_output(problems, raw, scenario):
    out = read_table(problems, raw.get("output", {}), Output, "output.")
    if out.variables is not None:
        names = out.variables
    else:                              # by default every Real output of every FMU is recorded
        names = [f"{n}.{v.name}" for n, spec in scenario.fmus.items() if spec.model is not None
                 for v in spec.model.modelVariables if v.causality == "output" and kind(v) == "Real"]
    for name in names:
        ref = _reference(problems, name, "output.variables", scenario.fmus)
        if ref is None:
            continue
        model = scenario.fmus[ref[0]].model
        found = next((kind(v) for v in model.modelVariables if v.name == ref[1]), "Real") if model else "Real"
        if found != "Real":
            problems.append(f"output.variables: {name!r} is {found}; only Real variables are recorded")
            continue
        scenario.outputs.append(name)
    variants = raw.get("variants", {})
    for vname, spec in (variants.items() if isinstance(variants, dict) else []):
        where = f"variants.{vname}"
        if vname == BASE_RUN or not isinstance(spec, dict):
            problems.append(f"{where} = {spec!r}: expected {{ parameters = {{ \"instance.variable\" = value }} }}"
                            + (" ('base' is reserved)" if vname == BASE_RUN else ""))
            continue
        count = len(problems)
        values = read_table(problems, spec, RunParameters, where + ".").parameters
        if len(problems) > count:
            continue
        for key, value in values.items():
            ref = _reference(problems, key, f"{where}.parameters", scenario.fmus)
            if ref and scenario.fmus[ref[0]].model is not None:
                _check_start_value(problems, f"{where}.parameters.{key}",
                                   {v.name: v for v in scenario.fmus[ref[0]].model.modelVariables}, ref[1], value)
        scenario.variants[vname] = dict(values)
    columns = {f"{run}:{name}" for run in scenario.runs() for name in scenario.outputs} | set(scenario.outputs)
    for i, d in enumerate(problems.array(raw, "derived")):
        where = f"derived[{i}]"
        if not isinstance(d, dict) or not isinstance(d.get("name"), str) or "expression" not in d:
            problems.append(f"{where} = {d!r}: expected {{ name = ..., expression = ..., unit = ... }}")
            continue
        count = len(problems)
        derived = read_table(problems, d, Derived, where + ".")
        if len(problems) > count:
            continue
        try:
            derived.tree = parse_expression(derived.expression, columns)
        except ValueError as error:
            problems.append(f"{where}.expression = {derived.expression!r}: {error}")
            continue
        scenario.derived.append(derived)
    known = columns | {d.name for d in scenario.derived} | {"time"}
    for i, f in enumerate(problems.array(raw, "figures")):
        where = f"figures[{i}]"
        if not isinstance(f, dict) or not isinstance(f.get("file"), str):
            problems.append(f"{where} = {f!r}: expected a table with at least 'file' and [[figures.series]]")
            continue
        figure = read_table(problems, f, Figure, where + ".", skip=("series",))
        raw_series = f.get("series", [])
        for j, s in enumerate(raw_series if isinstance(raw_series, list) else [raw_series]):
            if not isinstance(s, dict) or not isinstance(s.get("y"), str):
                problems.append(f"{where}.series[{j}] = {s!r}: keys are y, x, run, label, style")
                continue
            count = len(problems)
            item = read_table(problems, s, Series, f"{where}.series[{j}].")
            if len(problems) > count:
                continue
            for axis in (item.x, item.y):
                if axis not in known and f"{item.run}:{axis}" not in known:
                    problems.append(f"{where}.series[{j}]: '{axis}' is not a recorded or derived column")
            if item.run not in scenario.runs():
                problems.append(f"{where}.series[{j}].run = {item.run!r}: no such run ({', '.join(scenario.runs())})")
            figure.series.append(item)
        scenario.figures.append(figure)


def _parse_validation(problems, raw, scenario):
    v = read_table(problems, raw.get("validation", {}), Validation, "validation.")
    if v.horizon is not None and not v.energy:
        problems.append(f"validation.horizon = {v.horizon!r}: needs validation.energy, the energy it checks")
        v.horizon = None
    for name in v.variables:
        if name not in scenario.outputs:
            problems.append(f"validation.variables: {name!r} is not in output.variables")
    for key in ("energy", "energy_scale"):
        if getattr(v, key):
            try:
                setattr(v, key + "_tree", parse_expression(getattr(v, key), set(scenario.outputs)))
            except ValueError as error:
                problems.append(f"validation.{key} = {getattr(v, key)!r}: {error}")
    scenario.validation = v


def _parse_metrics(problems, raw, scenario):
    for i, m in enumerate(problems.array(raw, "metrics")):
        where = f"metrics[{i}]"
        if not isinstance(m, dict) or not isinstance(m.get("name"), str) or "expression" not in m:
            problems.append(f"{where} = {m!r}: expected {{ name, expression, reduce, after, band }}")
            continue
        count = len(problems)
        metric = read_table(problems, m, Metric, where + ".")
        if (metric.reduce == "settle") != (metric.band is not None):
            problems.append(f"{where}.band = {metric.band!r}: reduce = \"settle\" needs a band > 0, and only it")
        if len(problems) > count:
            continue
        try:
            metric.tree = parse_expression(metric.expression, set(scenario.outputs))
        except ValueError as error:
            problems.append(f"{where}.expression = {metric.expression!r}: {error}")
            continue
        scenario.metrics.append(metric)
