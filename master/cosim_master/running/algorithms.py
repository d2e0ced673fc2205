"""Co-simulation algorithms behind one interface (``protocols.Algorithm``):
``step(system, t, h) -> StepInfo``.

Call order (as libcosim documents it): the execution sets up and initialises the slaves,
commits the coupling outputs at t0, then calls ``step`` once per communication step; the
algorithm sets inputs, steps every slave and commits the outputs at t + h.
"""
from dataclasses import dataclass

import numpy as np

from cosim_master.running.system import CoupledSystem



@dataclass
class StepInfo:
    """What one call of ``step`` did: FMU sweeps taken, steps rejected, the step taken [s]
    (None: the h asked for) and the next step an error-controlled algorithm proposes."""
    iterations: int = 1
    rejected: int = 0
    step: float = None
    next_step: float = None


ONE_STEP = StepInfo()        # what a fixed-step, single-sweep step did (shared: never changed)


class Jacobi:
    """Every slave steps with the inputs from the previous communication point."""
    name = "jacobi"
    needs_state = False
    fixed_step = True
    sequential = False
    compiled_core = True

    def step(self, system: CoupledSystem, t: float, h: float) -> StepInfo:
        for name in system.order:
            system.set_inputs(name, t, h)
        for name in system.order:
            system.slaves[name].do_step(t, h)
        system.commit(t + h, {n: system.read(n, t + h) for n in system.outputs})
        return ONE_STEP


class GaussSeidel:
    """Slaves step one after the other; later ones see the earlier ones' values at t + h."""
    name = "gauss-seidel"
    needs_state = False
    fixed_step = True
    sequential = True
    compiled_core = True

    def step(self, system: CoupledSystem, t: float, h: float) -> StepInfo:
        pending = {}
        for name in system.order:
            system.set_inputs(name, t, h, pending)
            system.slaves[name].do_step(t, h)
            if name in system.outputs:
                pending[name] = (t + h, system.read(name, t + h))
        system.commit(t + h, {n: v for n, (_, v) in pending.items()})
        return ONE_STEP


class Iterative:
    """Strong coupling: each step is repeated from saved FMU states until the coupling outputs
    at t + h agree with the values the inputs were computed from, |Δy| ≤ abs_tol + rel_tol |y|.
    Each iteration is a Gauss-Seidel sweep (``sweep``; slaves in order, later ones fed the
    earlier ones' fresh outputs) or a Jacobi one (every slave fed the guess). Update of the
    guess: a constant relaxation factor, Aitken's dynamic factor (Küttler & Wall 2008), or
    "iqn-ils", the interface quasi-Newton method with an inverse Jacobian from least
    squares (Degroote, Bathe & Vierendeels 2009), reusing the secant pairs of the last
    ``reuse`` steps."""
    name = "iterative"
    needs_state = True
    fixed_step = True
    compiled_core = False

    def __init__(self, options, warn=None):
        self.options = options
        self.warn = warn or (lambda message: None)
        self.history = []            # (ΔR, ΔX̃) column blocks of past steps, newest last

    def step(self, system: CoupledSystem, t: float, h: float) -> StepInfo:
        opts = self.options
        states = {n: s.get_state() for n, s in system.slaves.items()}
        quasi_newton = opts.relaxation == "iqn-ils"
        serial = opts.sweep == "gauss-seidel"
        secants = ([], [])           # this step's ΔR and ΔX̃ columns
        try:
            guess = system.vector({n: system.source_value(n, t + h) for n in system.outputs})
            omega = 1.0 if opts.relaxation == "aitken" else 0.5 if quasi_newton else float(opts.relaxation)
            previous_residual = previous_result = None
            for iteration in range(1, opts.max_iterations + 1):
                pending = {n: (t + h, v) for n, v in system.split(guess).items()}
                for name in system.order:       # a Gauss-Seidel sweep: later slaves see fresh outputs
                    system.set_inputs(name, t, h, pending)
                    system.slaves[name].do_step(t, h)
                    if serial and name in system.outputs:
                        pending[name] = (t + h, system.read(name, t + h))
                result = system.vector({n: pending[n][1] if serial else system.read(n, t + h)
                                        for n in system.outputs})
                residual = result - guess
                limit = opts.abs_tol + opts.rel_tol * np.abs(result)
                worst = float(np.max(np.abs(residual) / limit)) if residual.size else 0.0
                if worst <= 1.0:
                    break
                if iteration == opts.max_iterations:
                    self.warn(f"t = {t + h:.9g} s: coupling not converged after {iteration} iterations "
                              f"(residual {worst:.3g} × tolerance)")
                    break
                if quasi_newton:
                    if previous_residual is not None:
                        secants[0].append(residual - previous_residual)
                        secants[1].append(result - previous_result)
                    update = self._quasi_newton(residual, secants, limit)
                    guess = result + update if update is not None else guess + omega * residual
                else:
                    if opts.relaxation == "aitken" and previous_residual is not None:
                        change = residual - previous_residual
                        denominator = float(change @ change)
                        if denominator > 0:
                            omega = -omega * float(previous_residual @ change) / denominator
                    guess = guess + omega * residual
                previous_residual, previous_result = residual, result
                for name, slave in system.slaves.items():
                    slave.set_state(states[name])
        finally:
            for name, slave in system.slaves.items():
                slave.free_state(states[name])
        if quasi_newton and secants[0]:
            self.history = (self.history + [secants])[-opts.reuse:] if opts.reuse else []
        system.commit(t + h, system.split(result))
        return StepInfo(iterations=iteration)

    def _quasi_newton(self, residual, secants, scale):
        """W c with c minimising |V c + r| (rows scaled by the convergence limit, so every
        coupling value counts by its tolerance); V, W this step's secant pairs, newest first,
        then those of earlier steps. None without any pair."""
        blocks = [secants] + self.history[::-1]
        dr = [c for b in blocks for c in b[0][::-1]]
        dx = [c for b in blocks for c in b[1][::-1]]
        if not dr:
            return None
        V = np.column_stack(dr) / scale[:, None]
        c = np.linalg.lstsq(V, -residual / scale, rcond=1e-12)[0]
        return np.column_stack(dx) @ c
