"""The crane co-simulation with the physics called directly, no FMI: the benchmark's case (b).

Same models, same exchange as the two FMUs under the master with held inputs and p = 0:
Gauss–Seidel (payload first) or Jacobi, the frame's trolley inertia along the girder with
the girder motion the payload held (``trolley_x_lag`` 1 for Gauss–Seidel, 2 for Jacobi).
Time spent in each model is accumulated for the benchmark's per-step split.
"""
import time

from crane_frame import frame_from_parameters
from crane_payload import unit_from_parameters

from .crane import coupled_start, girder_of, trolley_values


class DirectCrane:
    """Frame and payload stepped in-process. ``algorithm``: "gauss-seidel" or "jacobi"."""

    def __init__(self, frame_values, payload_values, algorithm="gauss-seidel", init_sweeps=50, tolerance=1e-12):
        self.frame = frame_from_parameters(frame_values)
        self.payload = unit_from_parameters(payload_values)
        self.algorithm = algorithm
        self.static = not frame_values.get("undeformed_start", False)
        self.frame_time = self.payload_time = 0.0
        self.state, self.point = coupled_start(self.frame, self.payload, self.static, tolerance, init_sweeps)
        self.points = [self.point, self.point]
        self.outputs = trolley_values(self.payload)   # the payload's outputs as its last step left them

    def step(self, t, h):
        p = self.payload
        held = self.outputs                   # Jacobi: the frame steps with the values at t
        t0 = time.perf_counter()
        p.step(t, h)
        t1 = time.perf_counter()
        self.outputs = trolley_values(p)      # ẍ_T with the girder motion held over the step, as the FMU
        x, xd, xdd, *f_c = held if self.algorithm == "jacobi" else self.outputs
        lag = 2 if self.algorithm == "jacobi" else 1
        self.state, self.point = self.frame.step(self.state, h, x, xd, xdd, f_c, self.points[-lag])
        t2 = time.perf_counter()
        self.points = [self.points[-1], self.point]
        p.girder = girder_of(self.point)
        self.payload_time += t1 - t0
        self.frame_time += t2 - t1

    def run(self, h, t_end):
        """Step to t_end; returns (stepping wall time [s], steps)."""
        n = int(round(t_end / h))
        started = time.perf_counter()
        for k in range(n):
            self.step(k * h, h)
        return time.perf_counter() - started, n
