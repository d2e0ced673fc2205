"""The crane co-simulation with the physics called directly, no FMI: the benchmark's case (b).

Same models, same exchange as the two FMUs under the master with held inputs and p = 0:
Gauss–Seidel (payload first) or Jacobi. Time spent in each model is accumulated for the
benchmark's per-step split.
"""
import time

from .crane import TrolleyValues, coupled_start, girder_of


class DirectCrane:
    """A FrameModel and a PayloadModel stepped in-process from their coupled initial state
    (static equilibrium, or undeformed with ``undeformed``). ``algorithm``: "gauss-seidel" or "jacobi"."""

    def __init__(self, frame, payload, algorithm="gauss-seidel", undeformed=False):
        if algorithm not in ("gauss-seidel", "jacobi"):
            raise ValueError(f"algorithm = {algorithm!r}: expected 'gauss-seidel' or 'jacobi'")
        self.frame, self.payload, self.algorithm = frame, payload, algorithm
        self.frame_time = self.payload_time = 0.0
        self.state, self.point = coupled_start(frame, payload, undeformed)
        self.values = TrolleyValues(self.payload)    # the payload's outputs as its last step left them
        self.initial_energy = 0.0
        self.initial_energy = self.energy_error()

    def step(self, t: float, h: float) -> None:
        p = self.payload
        held = self.values                    # Jacobi: the frame steps with the values at t
        t0 = time.perf_counter()
        p.take_girder(girder_of(self.point))  # as the FMU does: the frame's point at t, then the step
        p.step(t, h)
        t1 = time.perf_counter()
        self.values = TrolleyValues(p)
        self.state, self.point = (held if self.algorithm == "jacobi" else self.values).step(self.frame, self.state, h)
        t2 = time.perf_counter()
        self.payload_time += t1 - t0
        self.frame_time += t2 - t1

    def energy_error(self) -> float:
        """E − E0 − W_drive − W_buffer [J] of frame + payload (heights from the initial state;
        the payload's trolley point at its anchor)."""
        p = self.payload
        return p.energy + self.frame.energy(self.state) - p.y[8] - p.y[9] - self.initial_energy

    def run(self, h: float, t_end: float) -> tuple:
        """Step to t_end; returns (stepping wall time [s], steps)."""
        n = int(round(t_end / h))
        started = time.perf_counter()
        for k in range(n):
            self.step(k * h, h)
        return time.perf_counter() - started, n
