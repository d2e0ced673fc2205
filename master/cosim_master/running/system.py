"""Coupled system: slaves and connections resolved to value references, the coupling outputs'
history at communication points, and the input values an algorithm sets for a step.

Inputs are held by the FMUs over a step. With extrapolation order p the value set for the
step [t, t + h] is the polynomial through the last p + 1 communication-point values of the
source output, evaluated where the target applies it: at t + h/2 for an FMU that holds it
constant over the step, at t + h for one that applies it at the end of the step (an implicit
Newmark-β load). Values a source already produced for t + h in the same step (Gauss–Seidel,
iterations) count as the newest point, except for an FMU that takes its inputs as the values
at the start of the step (input point 0): it always gets the values at t.
"""
from typing import Sequence

import numpy as np


def lagrange(times: Sequence[float], values: Sequence[np.ndarray], t: float) -> np.ndarray:
    """Value at t of the polynomial through (times[i], values[i]) (values: (k, n))."""
    if len(times) == 1:
        return values[0]
    out = np.zeros_like(values[0])
    for i, ti in enumerate(times):
        weight = 1.0
        for j, tj in enumerate(times):
            if j != i:
                weight *= (t - tj) / (ti - tj)
        out = out + weight * values[i]
    return out


class CoupledSystem:
    """``slaves``: name → object with get_real/set_real/refs/do_step (FmuSlave or a mock);
    ``connections``: list of Connection; ``order``: names in Gauss–Seidel order;
    ``inputs_at``: name → fraction of the step where that slave applies its inputs (0.5;
    0: the values at the step's start, 1: at its end)."""

    def __init__(self, slaves: dict, connections: list, order: Sequence[str], extrapolation: int = 0,
                 inputs_at: dict | None = None):
        self.slaves = slaves
        self.inputs_at = {n: (inputs_at or {}).get(n, 0.5) for n in slaves}
        self.order = list(order)
        self.extrapolation = extrapolation
        self.outputs = {}            # source name → connected output names
        for c in connections:
            names = self.outputs.setdefault(c.source[0], [])
            if c.source[1] not in names:
                names.append(c.source[1])
        self.output_refs = {n: slaves[n].refs(names) for n, names in self.outputs.items()}
        self.feeds = {n: [] for n in slaves}  # target → [(source, index array, input names, order)]
        grouped = {}
        for c in connections:
            order = extrapolation if c.extrapolation is None else c.extrapolation
            grouped.setdefault((c.target[0], c.source[0], order), []).append(c)
        for (target, source, order), items in grouped.items():
            index = np.array([self.outputs[source].index(c.source[1]) for c in items])
            self.feeds[target].append((source, index, [c.target[1] for c in items], order))
        self.input_refs = {n: slaves[n].refs([name for _, _, names, _ in self.feeds[n] for name in names])
                           for n in slaves}
        # target → (its input buffer, one view of it per feed): an FMU's Refs buffer is filled in
        # place (no array is made per step); a slave without one gets a buffer of its own
        self._input_buffers = {}
        for n, feeds in self.feeds.items():
            buffer = getattr(self.input_refs[n], "view", None)
            if buffer is None:
                buffer = np.empty(sum(len(index) for _, index, _, _ in feeds))
            bounds = np.cumsum([0] + [len(index) for _, index, _, _ in feeds])
            self._input_buffers[n] = (buffer, [buffer[a:b] for a, b in zip(bounds, bounds[1:])])
        self.history = {n: [] for n in self.outputs}   # source → [(t, values)], newest last, ≤ 3 kept
        self.recorded = {}                             # name → (names, latest values) read with the coupling

    def also_read(self, name: str, variables: Sequence[str]) -> bool:
        """Read ``variables`` of ``name`` in the same call as its coupling outputs (outputs change
        only in doStep, so one read per step serves the algorithm and the recorder)."""
        if name not in self.outputs:
            return False
        coupled = self.outputs[name]
        self.output_refs[name] = self.slaves[name].refs(coupled + list(variables))
        self.recorded[name] = (list(variables), None)
        return True

    def coupling_names(self) -> list:
        """Every connected output as "instance.variable", in the order of ``vector``."""
        return [f"{n}.{v}" for n in self.outputs for v in self.outputs[n]]

    def read(self, name: str, t: float | None = None) -> np.ndarray:
        """Current values of ``name``'s connected outputs."""
        values = self.slaves[name].get_real(self.output_refs[name], t)
        if type(values) is not np.ndarray:
            values = np.asarray(values, float)
        recorded = self.recorded.get(name)
        if recorded is not None:
            n = len(self.outputs[name])
            self.recorded[name] = (recorded[0], values[n:])
            values = values[:n]
        return values

    def commit(self, t: float, values: dict) -> None:
        """Accept the coupling outputs ``values`` (name → array) at communication point t."""
        for name, v in values.items():
            history = self.history[name]
            history.append((t, v))
            if len(history) > 3:
                del history[0]

    def source_value(self, source: str, t_eval: float, pending: dict | None = None,
                     order: int | None = None) -> np.ndarray:
        """Coupling outputs of ``source`` to hold over a step, evaluated at t_eval with the
        polynomial of ``order`` (default: the system's extrapolation order)."""
        order = self.extrapolation if order is None else order
        newest = pending.get(source) if pending else None
        if order == 0:                                  # held: the newest value, no polynomial
            return newest[1] if newest is not None else self.history[source][-1][1]
        points = self.history[source] if newest is None else self.history[source] + [newest]
        if len(points) == 1:
            return points[-1][1]
        points = points[-(order + 1):]
        return lagrange([p[0] for p in points], [p[1] for p in points], t_eval)

    def set_inputs(self, name: str, t: float, h: float, pending: dict | None = None) -> None:
        """Set every connected input of ``name`` for the step [t, t + h]."""
        feeds = self.feeds[name]
        if not feeds:
            return
        point = self.inputs_at[name]
        t_eval = t + point * h
        if point == 0.0:
            pending = None
        refs = self.input_refs[name]
        buffer, parts = self._input_buffers[name]
        for (src, index, _, order), part in zip(feeds, parts):
            np.take(self.source_value(src, t_eval, pending, order), index, out=part)
        self.slaves[name].set_real(refs, buffer, t)

    def vector(self, values: dict) -> np.ndarray:
        """Concatenate per-source values (name → array) in ``coupling_names`` order."""
        return np.concatenate([values[n] for n in self.outputs]) if self.outputs else np.zeros(0)

    def split(self, vector: np.ndarray) -> dict:
        """Inverse of ``vector``."""
        out, start = {}, 0
        for n, names in self.outputs.items():
            out[n] = vector[start:start + len(names)]
            start += len(names)
        return out
