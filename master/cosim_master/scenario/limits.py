"""Measured stability limits a scenario declares, checked before anything runs.

    [[limits]]
    algorithm = "jacobi"          # the scheme the limit is for
    extrapolation = 0             # optional: only for this order ([simulation] extrapolation)
    when = "unit.k > 5e5"         # optional: a condition on parameter values (instance.variable)
    max_step = 0.0025             # the largest step measured stable [s]
    source = "docs/stability.md"  # where the measurement is

A run whose algorithm, extrapolation order and parameters match a limit, with a larger step,
is refused with the limit and its source: it would diverge (or drift past what the scenario's
author accepts), so it is not started. Where no
step was found stable, ``unstable_down_to`` (the smallest step measured) replaces
``max_step``, and every step is refused.
"""
from dataclasses import dataclass
from typing import Callable

from cosim_master.scenario.expressions import parse_expression
from cosim_master.scenario.model import ALGORITHMS, EXTRAPOLATION_ORDERS, Simulation
from cosim_master.scenario.schema import option, read_table


@dataclass
class Limit:
    """One [[limits]] table: ``max_step`` the largest step measured stable [s] (None: none was),
    ``unstable_down_to`` the smallest step measured, all unstable; ``when`` the condition on
    parameter values (parsed; None: always); ``source`` where the measurement is."""
    algorithm: str = option(kind=str, choices=ALGORITHMS)
    max_step: float = option(None, optional=True, positive=True)
    unstable_down_to: float = option(None, optional=True, positive=True)
    extrapolation: int = option(None, kind=int, optional=True, choices=EXTRAPOLATION_ORDERS)
    when: object = option(None, kind=str, optional=True)
    source: str = option("", kind=str)


def parse_limits(problems: list, raw: dict, known: set) -> list:
    """The [[limits]] of ``raw``, their conditions on the parameters ``known`` ("instance.variable");
    problems name key and value."""
    items = raw.get("limits", [])
    if not isinstance(items, list):
        problems.append(f"limits = {items!r}: expected an array of tables [[limits]]")
        return []
    limits = []
    for i, item in enumerate(items):
        where = f"limits[{i}]."
        if not isinstance(item, dict):
            problems.append(f"limits[{i}] = {item!r}: expected a table")
            continue
        limit = read_table(problems, item, Limit, where)
        if ("max_step" in item) == ("unstable_down_to" in item):
            problems.append(f"{where}: give max_step (the largest step measured stable) or unstable_down_to "
                            "(the smallest step measured, where none was stable)")
        if limit.when is not None:
            try:
                limit.when = parse_expression(limit.when, known, condition=True)
            except ValueError as error:
                problems.append(f"{where}when = {item['when']!r}: {error} (parameters are instance.variable)")
                limit.when = None
        limits.append(limit)
    return limits


def exceeded_limits(limits: list, sim: Simulation, parameters: Callable) -> list:
    """Messages for every limit of ``limits`` a run of ``sim`` would exceed; ``parameters``:
    instance → {parameter: value} of the run."""
    out = []
    for limit in limits:
        if limit.algorithm != sim.algorithm or (limit.extrapolation is not None
                                                and limit.extrapolation != sim.extrapolation):
            continue
        if limit.max_step is not None and sim.step <= limit.max_step * (1 + 1e-9):
            continue
        if limit.when is not None:
            values = {}
            for name in limit.when.columns:
                inst, var = name.split(".", 1)
                values[name] = parameters(inst)[var]
            if not limit.when.evaluate(values.__getitem__):
                continue
        scheme = f"{sim.algorithm} (extrapolation {sim.extrapolation})"
        condition = f" when {limit.when.text}" if limit.when is not None else ""
        source = f" (measured: {limit.source})" if limit.source else ""
        if limit.max_step is not None:
            out.append(f"simulation.step = {sim.step!r}: {scheme} needs step ≤ {limit.max_step:g} s here"
                       f"{condition}{source}; use a smaller step or another algorithm")
        else:
            out.append(f"simulation.algorithm = {sim.algorithm!r}: {scheme} was unstable at every step measured "
                       f"here, down to {limit.unstable_down_to:g} s{condition}{source}; use another algorithm")
    return out
