"""A scenario as typed objects: the [simulation], [fmus], [parameters], [[connections]],
[output], [variants], [[derived]], [[figures]], [validation], [[metrics]] and [[limits]] tables,
each a dataclass whose fields declare what the file may say (``schema.option``).

Nothing here knows about cranes, and nothing here reads a file: ``reader`` reads TOML (with
``extends``), ``checks`` validates it against the FMUs into these objects.
"""
from dataclasses import dataclass, field
from pathlib import Path

from cosim_master.scenario.schema import option

BASE_RUN = "base"
# where in a step [t, t + h] an FMU applies its held inputs, as a fraction of h
INPUTS_AT = {"start": 0.0, "middle": 0.5, "end": 1.0}
# the coupling schemes a scenario, the CLI and the studies accept (running.schemes makes them)
ALGORITHMS = ("jacobi", "gauss-seidel", "iterative", "adaptive")
EXTRAPOLATION_ORDERS = (0, 1, 2)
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
    safety: float = option(0.9, positive=True, check=lambda v: None if v <= 1 else
                           "must be in (0, 1]: above 1 a rejected step may be retried at the same size forever")
    min_step: float = option(1e-5, positive=True)
    max_step: float = option(0.05, positive=True)
    variables: list = option(factory=list, kind="names")


@dataclass
class Validation:
    """What a step-size study compares: ``reference`` names a reference solver known to the
    tool running the study, or a CSV file of reference values (a path relative to the scenario
    file; none: Richardson estimates only), ``variables`` the compared outputs, ``energy`` an
    expression whose drift from its initial value is reported (also relative to max
    |energy_scale|), ``energy_held`` an expression of parameters (instance.variable): the energy
    the system holds at the start above its rest [J] (e.g. a released swing's), which with max
    |energy_scale| bounds the energy a stable run may create (stability.classify), ``until`` the
    end of the comparison [s] (e.g. before a first contact), ``horizon`` how long each step also
    runs to check its energy for growth [s]."""
    reference: str = option("", kind=str)
    variables: list = option(factory=list, kind="names")
    energy: str = option("", kind=str)
    energy_tree: object = option(None, internal=True)
    energy_scale: str = option("", kind=str)
    energy_scale_tree: object = option(None, internal=True)
    energy_held: str = option("", kind=str)
    energy_held_tree: object = option(None, internal=True)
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
        """The number of fixed steps from start to stop: the first k with start + k·step
        reaching stop (to 1e-12 relative); every fixed-step loop takes exactly these."""
        end = self.stop - 1e-12 * max(1.0, abs(self.stop))
        k = max(int((end - self.start) / self.step) - 1, 0)
        while self.start + k * self.step < end:
            k += 1
        return k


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
    interface: object = option(None, internal=True)  # its FmuInterface, read during validation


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
    limits: list = field(default_factory=list)        # measured stability limits (limits.Limit)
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

    def parameter_names(self) -> set:
        """Every parameter of the scenario's FMUs as "instance.variable" (the names conditions use)."""
        return {f"{inst}.{v.name}" for inst, spec in self.fmus.items() if spec.interface is not None
                for v in spec.interface.of("parameter")}

    def instance_values(self, instance: str, run: str = BASE_RUN) -> dict:
        """{parameter: value} of one FMU instance in a run: its model's start values, the
        run's values on top."""
        values = self.fmus[instance].interface.parameter_starts()
        values.update(self.parameters_for(run)[instance])
        return values
