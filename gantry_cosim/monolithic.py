"""Monolithic references: the coupled equations solved as one system, for step-size studies.

Crane: frame (Newmark-β) and trolley–payload (RK4) advanced together, the exchange iterated
to convergence inside every step (|Δ| ≤ 1e-12 relative on every exchanged value): the payload
moves the trolley point with the girder acceleration and slope at the step's midpoint (the
mean of the start and the converged end), the frame takes the payload's values at t + h.
At convergence no coupling delay is left: what remains is the integrators' own error, which
``reference_error`` checks by halving the reference step. A stiff implicit integrator on the
assembled 668-state system would be the alternative; its axial and torsional modes (up to
~4e4 rad/s) make it far slower for the same accuracy.

Verification system: RK45 at rtol 1e-11 (``coupled_oscillators.monolithic``).
"""
from typing import Callable

import numpy as np

from crane_frame import frame_from_parameters
from crane_payload import GirderPoint, payload_from_parameters

from .crane import TrolleyValues, coupled_start, girder_of


def _vector(point):
    return np.concatenate([point.s, point.sd, point.a0, point.slope])


def _held(start, end):
    """The girder point the payload holds over a step: the start's s and ṡ, the mean a⁰ and s'."""
    return GirderPoint(tuple(start[0:3]), tuple(start[3:6]), tuple(0.5 * (start[6:9] + end[6:9])),
                       tuple(0.5 * (start[9:12] + end[9:12])))


class MonolithicCrane:
    """Frame + trolley + payload as one system. ``frame_values``/``payload_values``: complete
    parameter dicts keyed by the FMU parameter names."""

    def __init__(self, frame_values, payload_values, tolerance=1e-12, max_iterations=60):
        self.frame = frame_from_parameters(frame_values)
        self.payload = payload_from_parameters(payload_values)
        self.undeformed_start = frame_values.get("undeformed_start", False)
        self.tolerance, self.max_iterations = tolerance, max_iterations
        self.iterations = 0
        self.state, self.point = coupled_start(self.frame, self.payload, self.undeformed_start, tolerance,
                                               max_iterations)

    def step(self, t: float, h: float) -> None:
        """Advance by h [s] from t, iterating the exchange to a fixed point."""
        p = self.payload
        p.take_girder(girder_of(self.point))
        saved = p.state()
        start = _vector(self.point)
        guess = start
        previous = residual_old = None
        omega = 1.0
        for iteration in range(1, self.max_iterations + 1):
            p.set_state(saved)
            p.girder = _held(start, guess)
            p.step(t, h, coupled=False)
            a0, slope = tuple(guess[6:9]), tuple(guess[9:12])
            p.girder = GirderPoint(p.girder.s, p.girder.sd, a0, slope)   # ẍ_T and the load at t + h
            values = TrolleyValues(p)
            state, end_point = values.step(self.frame, self.state, self.point, h)
            now = np.concatenate([values.vector(), _vector(end_point)])
            if previous is not None and np.all(np.abs(now - previous) <= self.tolerance * (1 + np.abs(now))):
                break
            previous = now
            residual = _vector(end_point) - guess          # Aitken-relaxed fixed point on the girder motion
            if residual_old is not None:
                change = residual - residual_old
                if change @ change > 0:
                    omega = -omega * float(residual_old @ change) / float(change @ change)
            residual_old = residual
            guess = guess + omega * residual
        self.iterations += iteration
        p.take_girder(girder_of(end_point))
        self.state, self.point = state, end_point

    def outputs(self) -> dict:
        """Values under the FMU output names ("payload.theta", "frame.cp_v", ...)."""
        p = self.payload
        y = p.y
        values = {"x_T": y[0], "xd_T": y[4], "theta": y[1], "phi": y[2], "delta": y[3], "tension": p.tension,
                  "energy": p.energy, "drive_work": y[8], "buffer_work": y[9], "f_drive": p.f_drive,
                  "xdd_T": p.acceleration}
        out = {f"payload.{k}": v for k, v in values.items()}
        cp = self.frame.midpoint(self.state)
        out.update({"frame.cp_u": cp[0], "frame.cp_v": cp[1], "frame.cp_w": cp[2], "frame.s_v": self.point.s[1],
                    "frame.energy": self.frame.energy(self.state), "frame.dissipated": self.state.dissipated})
        return out


def crane_run(frame_values: dict, payload_values: dict, h: float, t_end: float, every: int = 1,
              columns: list | None = None, progress: Callable | None = None) -> np.ndarray:
    """Run the monolithic crane at step h to t_end, recording every ``every`` steps.

    Returns a structured array with ``time`` and the requested output columns.
    """
    crane = MonolithicCrane(frame_values, payload_values)
    n = int(round(t_end / h))
    first = crane.outputs()
    columns = list(columns or first)
    rows = [[0.0] + [first[c] for c in columns]]
    for k in range(n):
        crane.step(k * h, h)
        if (k + 1) % every == 0:
            out = crane.outputs()
            rows.append([(k + 1) * h] + [out[c] for c in columns])
        if progress and (k + 1) % max(1, n // 50) == 0:
            progress((k + 1) / n)
    data = np.array(rows)
    return np.rec.fromarrays(data.T, names=["time"] + columns)
