"""Error-controlled communication step by step doubling (Richardson) with rollback.

From the state at t the system takes one Gauss–Seidel step H and, after restoring every FMU
state, two steps H/2. The local error of the two half steps is estimated as
e = (y_H/2 − y_H)/(2^p − 1) with p = 1, the order of a one-step exchange with held inputs.
It is measured in the weighted RMS norm ‖e‖ = √(mean((e_i/(abs_tol + rel_tol |y_i|))²)) over
the controlled outputs. A step with ‖e‖ ≤ 1 is accepted (the half-step result is kept),
otherwise it is rejected and redone. The next step is H·min(2, max(0.2, safety·‖e‖^(−1/2))),
kept within [min_step, max_step]. It has the interface of every algorithm (``step`` returns the
step taken); the step loop advances time by it and ends the last step exactly at stop.
"""
import numpy as np

from cosim_master.running.algorithms import GaussSeidel, StepInfo
from cosim_master.running.system import CoupledSystem


class AdaptiveStepping:
    name = "adaptive"
    needs_state = True
    fixed_step = False
    compiled_core = False
    order = 1

    def __init__(self, options, warn=None):
        self.options = options
        self.warn = warn or (lambda message: None)
        self.inner = GaussSeidel()

    def _controlled(self, system):
        names = self.options.variables or system.coupling_names()
        groups = {}
        for name in names:
            inst, var = name.split(".", 1)
            groups.setdefault(inst, []).append(var)
        return {inst: system.slaves[inst].refs(v) for inst, v in groups.items()}

    def _values(self, system, refs):
        return np.concatenate([np.asarray(system.slaves[i].get_real(r), float) for i, r in refs.items()])

    def step(self, system: CoupledSystem, t: float, h: float) -> StepInfo:
        """One accepted step from t, trying h first (halved by the controller until the error
        meets the tolerance or h reaches min_step); StepInfo.step is the step taken, its
        next_step the controller's proposal."""
        o = self.options
        h = min(max(h, o.min_step), o.max_step)
        iterations = rejected = 0
        while True:
            states = {n: s.get_state() for n, s in system.slaves.items()}
            history = {n: list(v) for n, v in system.history.items()}
            try:
                self.inner.step(system, t, h)
                coarse = self._values(system, self._refs)
                self._restore(system, states, history)
                self.inner.step(system, t, 0.5 * h)
                self.inner.step(system, t + 0.5 * h, 0.5 * h)
                fine = self._values(system, self._refs)
                iterations += 3
                error = (fine - coarse) / (2 ** self.order - 1)
                norm = float(np.sqrt(np.mean((error / (o.abs_tol + o.rel_tol * np.abs(fine))) ** 2)))
                accepted = norm <= 1.0 or h <= o.min_step * (1 + 1e-12)
                if not accepted:
                    self._restore(system, states, history)
            finally:
                for n, s in system.slaves.items():
                    s.free_state(states[n])
            factor = 2.0 if norm == 0 else min(2.0, max(0.2, o.safety * norm ** -0.5))
            proposal = min(max(h * factor, o.min_step), o.max_step)
            if accepted:
                if norm > 1.0:
                    self.warn(f"t = {t + h:.9g} s: error {norm:.3g} × tolerance at the smallest step {h:g} s")
                return StepInfo(iterations=iterations, rejected=rejected, step=h, next_step=proposal)
            rejected += 1
            h = proposal

    def prepare(self, system: CoupledSystem) -> None:
        """Called once before the first step: the controlled outputs."""
        self._refs = self._controlled(system)

    @staticmethod
    def _restore(system, states, history):
        for n, s in system.slaves.items():
            s.set_state(states[n])
        system.history = {n: list(v) for n, v in history.items()}
