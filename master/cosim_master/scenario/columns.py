"""The recorded columns of a scenario and what is computed from them, checked: [output],
[variants], [[derived]], [[figures]], [validation] and [[metrics]]. Expressions are parsed
here against the columns they may use."""
from cosim_master.scenario.expressions import parse_expression
from cosim_master.scenario.model import BASE_RUN, Derived, Figure, Metric, Output, RunParameters, Scenario, Series, Validation
from cosim_master.scenario.problems import Problems, check_start_value, plain_name, reference
from cosim_master.scenario.schema import read_table

# the figures a run writes itself; a scenario's figure may not take their names
RESERVED = {"recorded.png", "error_estimate.png"}



def check(problems: Problems, raw: dict, scenario: Scenario) -> None:
    """Fill scenario.outputs, variants, derived, figures, validation and metrics from ``raw``."""
    _outputs(problems, raw, scenario)
    _variants(problems, raw, scenario)
    recorded = {f"{run}:{name}" for run in scenario.runs() for name in scenario.outputs} | set(scenario.outputs)
    _derived(problems, raw, scenario, recorded)
    _figures(problems, raw, scenario, recorded | {d.name for d in scenario.derived} | {"time"})
    _validation(problems, raw, scenario)
    _metrics(problems, raw, scenario)


def _outputs(problems, raw, scenario):
    out = read_table(problems, raw.get("output", {}), Output, "output.")
    if out.variables is not None:
        names = out.variables
    else:                              # by default every Real output of every FMU is recorded
        names = [f"{n}.{v.name}" for n, spec in scenario.fmus.items() if spec.interface is not None
                 for v in spec.interface.of("output", "Real")]
    for name in names:
        ref = reference(problems, name, "output.variables", scenario.fmus)
        if ref is None:
            continue
        interface = scenario.fmus[ref[0]].interface
        found = interface[ref[1]].kind if interface is not None else "Real"
        if found != "Real":
            problems.append(f"output.variables: {name!r} is {found}; only Real variables are recorded")
            continue
        scenario.outputs.append(name)


def _variants(problems, raw, scenario):
    variants = raw.get("variants", {})
    for name, spec in (variants.items() if isinstance(variants, dict) else []):
        where = f"variants.{name}"
        if name == BASE_RUN or not isinstance(spec, dict):
            problems.append(f"{where} = {spec!r}: expected {{ parameters = {{ \"instance.variable\" = value }} }}"
                            + (" ('base' is reserved)" if name == BASE_RUN else ""))
            continue
        run = problems.read(spec, RunParameters, where + ".")
        if run is None:
            continue
        for key, value in run.parameters.items():
            ref = reference(problems, key, f"{where}.parameters", scenario.fmus)
            if ref and scenario.fmus[ref[0]].interface is not None:
                check_start_value(problems, f"{where}.parameters.{key}", scenario.fmus[ref[0]].interface, ref[1],
                                  value)
        scenario.variants[name] = dict(run.parameters)


def _derived(problems, raw, scenario, recorded):
    for i, d in enumerate(problems.array(raw, "derived")):
        where = f"derived[{i}]"
        if not isinstance(d, dict) or not isinstance(d.get("name"), str) or "expression" not in d:
            problems.append(f"{where} = {d!r}: expected {{ name = ..., expression = ..., unit = ... }}")
            continue
        derived = problems.read(d, Derived, where + ".")
        if derived is None:
            continue
        try:
            derived.tree = parse_expression(derived.expression, recorded)
        except ValueError as error:
            problems.append(f"{where}.expression = {derived.expression!r}: {error}")
            continue
        scenario.derived.append(derived)


def _figures(problems, raw, scenario, known):
    derived = {d.name for d in scenario.derived}
    for i, f in enumerate(problems.array(raw, "figures")):
        where = f"figures[{i}]"
        if not isinstance(f, dict) or not isinstance(f.get("file"), str):
            problems.append(f"{where} = {f!r}: expected a table with at least 'file' and [[figures.series]]")
            continue
        figure = read_table(problems, f, Figure, where + ".", skip=("series",))
        if figure.file is not None and (not plain_name(figure.file) or not figure.file.lower().endswith(".png")
                                        or figure.file in RESERVED):
            problems.append(f"{where}.file = {figure.file!r}: a figure is a .png file name in the run's folder (no "
                            f"path, not {' or '.join(sorted(RESERVED))})")
        series = f.get("series", [])
        for j, s in enumerate(series if isinstance(series, list) else [series]):
            if not isinstance(s, dict) or not isinstance(s.get("y"), str):
                problems.append(f"{where}.series[{j}] = {s!r}: keys are y, x, run, label, style")
                continue
            item = problems.read(s, Series, f"{where}.series[{j}].")
            if item is None:
                continue
            for axis in (item.x, item.y):
                if axis not in known and f"{item.run}:{axis}" not in known:
                    problems.append(f"{where}.series[{j}]: '{axis}' is not a recorded or derived column")
                elif axis in derived and item.run != BASE_RUN:
                    problems.append(f"{where}.series[{j}].run = {item.run!r}: '{axis}' is a derived column, of no "
                                    f"one run (its expression names other runs' columns as '{item.run}:column')")
            if item.run not in scenario.runs():
                problems.append(f"{where}.series[{j}].run = {item.run!r}: no such run ({', '.join(scenario.runs())})")
            figure.series.append(item)
        scenario.figures.append(figure)


def _validation(problems, raw, scenario):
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
    if v.energy_held:
        try:
            v.energy_held_tree = parse_expression(v.energy_held, scenario.parameter_names())
        except ValueError as error:
            problems.append(f"validation.energy_held = {v.energy_held!r}: {error} (parameters are instance.variable)")
    scenario.validation = v


def _metrics(problems, raw, scenario):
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
