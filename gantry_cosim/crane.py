"""The crane's coupling in-process, the one copy of what the two models exchange: the frame's
girder point for the payload, the payload's values for the frame, the coupled initial state
(the fixed point of that exchange at t0), and ``DirectCrane``, the two models stepped with that
exchange as the two FMUs are under the master (the benchmark's case without FMI; the
monolithic reference iterates the same exchange). docs/model.md, "Interface", gives the
meaning of each value; tests/test_coupling.py holds DirectCrane equal to the two-FMU run."""
import time

import numpy as np

import crane_frame
from crane_frame import FrameModel, ModalState, riding_load, start_followed
from crane_payload import GirderPoint, PayloadModel, girder_load


def girder_of(point: crane_frame.GirderPoint) -> GirderPoint:
    """The payload's girder point from the frame's (the same quantities; the frame's holds numpy
    arrays and the curvature), as Python floats: what an FMU receives (numpy scalars would slow
    the payload's arithmetic)."""
    return GirderPoint(tuple(point.s.tolist()), tuple(point.sd.tolist()), tuple(point.a0.tolist()),
                       tuple(point.slope.tolist()))


class TrolleyValues:
    """The payload unit's values for the frame: x_T, ẋ_T, ẍ_T, load (3), stiffness (3×3),
    reference (3), taken when constructed (outputs change only in a step); for a prediction also
    the girder point (s_v, s_w, ṡ_v, ṡ_w) it starts from and its ``start_sensitivity`` (else None)."""
    __slots__ = ("x", "xd", "xdd", "load", "stiffness", "reference", "start", "sensitivity")

    def __init__(self, payload, ahead: bool = False):
        """``ahead``: the values the payload predicts for its next step's end (``look_ahead``),
        with its current stiffness, as the FMU's next_ outputs give them (its current values
        before the first step)."""
        self.x, self.xd, self.xdd = payload.y[0], payload.y[4], payload.acceleration
        self.load = girder_load(payload.p, payload.y, self.xdd, payload.point)
        self.stiffness, self.reference = riding_load(*payload.stiffness, *payload.anchor[0][1:])
        self.start = self.sensitivity = None
        if ahead and payload.ahead is not None:
            self.x, self.xd, self.xdd, *load, s_v, s_w = payload.ahead
            self.load = tuple(load)
            if payload.sensitivity is not None:
                self.start = (*payload.anchor[0][1:], *payload.anchor[1][1:])
                self.sensitivity = (*payload.sensitivity[0], *payload.sensitivity[1])
            self.reference[1:] = s_v, s_w

    def step(self, frame: FrameModel, state: ModalState, point, h: float) -> tuple:
        """The frame's step from ``state`` and its trolley ``point`` with these values: (state,
        trolley point)."""
        load = self.load
        if self.sensitivity is not None:
            at = (point.s[1], point.s[2], point.sd[1], point.sd[2])
            load = start_followed(load, 1.0, self.sensitivity, at, self.start)
        return frame.step(state, h, self.x, self.xd, self.xdd, load, self.stiffness, self.reference)

    def vector(self) -> np.ndarray:
        return np.concatenate([[self.x, self.xd, self.xdd], self.load, self.stiffness.ravel(), self.reference])


def coupled_start(frame: FrameModel, payload: PayloadModel, undeformed: bool = False, tolerance: float = 1e-12,
                  sweeps: int = 60) -> tuple:
    """Exchange at t0 until the values agree; starts the payload on the frame's girder point
    and returns the frame's (state, trolley point)."""
    previous = None
    for _ in range(sweeps):
        v = TrolleyValues(payload)
        state = frame.initial_state(v.x, v.xd, v.xdd, v.load, undeformed=undeformed)
        point = frame.girder_point(state, v.x, v.xd)
        payload.start(girder_of(point))
        now = np.concatenate([v.vector(), point.a0, point.s])
        if previous is not None and np.all(np.abs(now - previous) <= tolerance * (1 + np.abs(now))):
            break
        previous = now
    return state, point


class DirectCrane:
    """A FrameModel and a PayloadModel stepped in-process from their coupled initial state
    (static equilibrium, or undeformed with ``undeformed``), with the FMUs' exchange under the
    master with held inputs: "gauss-seidel" (payload first) or "jacobi". Time spent in each
    model is accumulated for the benchmark's per-step split."""

    def __init__(self, frame, payload, algorithm="gauss-seidel", undeformed=False):
        if algorithm not in ("gauss-seidel", "jacobi"):
            raise ValueError(f"algorithm = {algorithm!r}: expected 'gauss-seidel' or 'jacobi'")
        self.frame, self.payload, self.algorithm = frame, payload, algorithm
        self.frame_time = self.payload_time = 0.0
        self.state, self.point = coupled_start(frame, payload, undeformed)
        self.values = TrolleyValues(self.payload)    # the payload's outputs as its last step left them
        self.ahead = self.values                      # and its prediction for the next step's end (Jacobi)
        self.initial_energy = 0.0
        self.initial_energy = self.energy_error()

    def step(self, t: float, h: float) -> None:
        p = self.payload
        held = self.ahead                     # Jacobi: the frame steps with the values predicted at t
        t0 = time.perf_counter()
        p.follow_girder(girder_of(self.point))  # as the FMU does: the frame's point at t, then the step
        p.step(t, h)
        t1 = time.perf_counter()
        self.values, self.ahead = TrolleyValues(p), TrolleyValues(p, ahead=True)
        chosen = held if self.algorithm == "jacobi" else self.values
        self.state, self.point = chosen.step(self.frame, self.state, self.point, h)
        t2 = time.perf_counter()
        self.payload_time += t1 - t0
        self.frame_time += t2 - t1

    def energy_error(self) -> float:
        """E + D − E0 − W_drive − W_buffer [J] of frame + payload, D the frame's damping work
        (heights from the initial state; the payload's trolley point at its anchor)."""
        p = self.payload
        return (p.energy + self.frame.energy(self.state) + self.state.dissipated - p.y[8] - p.y[9]
                - self.initial_energy)

    def run(self, h: float, t_end: float) -> tuple:
        """Step to t_end; returns (stepping wall time [s], steps)."""
        n = int(round(t_end / h))
        started = time.perf_counter()
        for k in range(n):
            self.step(k * h, h)
        return time.perf_counter() - started, n
