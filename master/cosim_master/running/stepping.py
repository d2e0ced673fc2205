"""The step loop: an initialised system advanced from start to stop by an algorithm, every
communication point recorded. It alone owns time, interrupts and progress; the fixed-step
schemes the compiled core can run go there (``core``), with the same numbers.

Time is counted in steps: t_k = start + k·h for a fixed-step algorithm (``Simulation.steps``
of them); an error-controlled one advances by the step it took and ends exactly at stop.
"""
from typing import Callable

from cosim_master.interrupts import InterruptFlag
from cosim_master.protocols import Algorithm
from cosim_master.results.recording import Recorder
from cosim_master.running.core import CHUNK, Core
from cosim_master.running.core import library as core_library
from cosim_master.running.system import CoupledSystem
from cosim_master.scenario.model import Simulation


class StepLoop:
    """Advance an initialised ``system`` over ``sim`` with ``algorithm`` into ``recorder``.
    ``iterations`` and ``rejected`` count as the loop goes, so a run that fails keeps them.
    ``compiled``: hand the schemes it can run to the compiled core."""

    def __init__(self, system: CoupledSystem, algorithm: Algorithm, recorder: Recorder, sim: Simulation,
                 interrupt: InterruptFlag | None = None, progress: Callable | None = None, compiled: bool = True):
        self.system, self.algorithm, self.recorder, self.sim = system, algorithm, recorder, sim
        self.interrupt = interrupt or InterruptFlag()
        self.progress, self.compiled = progress, compiled
        self.iterations = self.rejected = 0
        self._reported = 0

    def run(self) -> None:
        """Step from sim.start to sim.stop, recording every communication point."""
        algorithm, system = self.algorithm, self.system
        if self.compiled and algorithm.fixed_step and Core.eligible(system, algorithm, self.recorder.names):
            lib = core_library()
            if lib is not None:
                return self._compiled(Core(system, algorithm, self.recorder.names, lib))
        if hasattr(algorithm, "prepare"):
            algorithm.prepare(system)
        sim = self.sim
        if algorithm.fixed_step:
            for k in range(sim.steps):
                t = sim.start + k * sim.step
                self.interrupt.check(f"at t = {t:.9g} s")
                info = algorithm.step(system, t, sim.step)
                self._count(info.iterations, info.rejected, sim.start + (k + 1) * sim.step)
            return
        t, h = sim.start, sim.step
        end = sim.stop - 1e-12 * max(1.0, abs(sim.stop))
        while t < end:
            self.interrupt.check(f"at t = {t:.9g} s")
            h = min(h, sim.stop - t)
            info = algorithm.step(system, t, h)
            t = sim.stop if sim.stop - (t + info.step) <= 1e-12 * max(1.0, abs(sim.stop)) else t + info.step
            h = info.next_step or h
            self._count(info.iterations, info.rejected, t)

    def _count(self, iterations, rejected, t):
        self.iterations += iterations
        self.rejected += rejected
        self.recorder.record(t)
        self._report(t)

    def _report(self, t):
        """Call progress(fraction, t) when t has passed another percent of the run."""
        sim = self.sim
        percent = int(100 * (t - sim.start) / (sim.stop - sim.start))
        if self.progress and percent > self._reported:
            self.progress((t - sim.start) / (sim.stop - sim.start), t)
            self._reported = percent

    def _compiled(self, core):
        """The fixed-step loop in the compiled core, CHUNK steps per call."""
        sim, total, k = self.sim, self.sim.steps, 0
        while k < total:
            self.interrupt.check(f"at t = {sim.start + k * sim.step:.9g} s")
            rows, failure = core.run(sim.start, sim.step, k, min(CHUNK, total - k))
            self.recorder.record_rows(rows)
            k += len(rows)
            self.iterations += len(rows)
            t = sim.start + k * sim.step
            if len(rows):
                core.commit(t)
            if failure is not None:
                name, call, status = failure
                core.system.slaves[name].fail(call, t, status)
            for slave in core.system.slaves.values():     # what an FMU logged as an error meanwhile
                slave.check_logged("a step of the compiled loop", t)
            self._report(t)
