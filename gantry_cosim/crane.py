"""What the two crane models exchange, in-process (the monolithic reference and the direct
benchmark loop): the frame's girder point for the payload, the payload's values for the frame,
and the coupled initial state (the fixed point of that exchange at t0). docs/model.md,
"Interface", gives the meaning of each value."""
import numpy as np

import crane_frame
from crane_frame import FrameModel, ModalState, riding_load
from crane_payload import GirderPoint, PayloadModel, girder_load


def girder_of(point: crane_frame.GirderPoint) -> GirderPoint:
    """The payload's girder point from the frame's (the same quantities; the frame's holds numpy
    arrays and the curvature), as Python floats: what an FMU receives (numpy scalars would slow
    the payload's arithmetic)."""
    return GirderPoint(tuple(point.s.tolist()), tuple(point.sd.tolist()), tuple(point.a0.tolist()),
                       tuple(point.slope.tolist()))


class TrolleyValues:
    """The payload unit's values for the frame: x_T, ẋ_T, ẍ_T, load (3), stiffness (3×3),
    reference (3), taken when constructed (outputs change only in a step)."""
    __slots__ = ("x", "xd", "xdd", "load", "stiffness", "reference")

    def __init__(self, payload):
        self.x, self.xd, self.xdd = payload.y[0], payload.y[4], payload.acceleration
        self.load = girder_load(payload.p, payload.y, self.xdd, payload.girder)
        self.stiffness, self.reference = riding_load(*payload.stiffness, *payload.anchor[0][1:])

    def step(self, frame: FrameModel, state: ModalState, h: float) -> tuple:
        """The frame's step with these values: (state, trolley point)."""
        return frame.step(state, h, self.x, self.xd, self.xdd, self.load, self.stiffness, self.reference)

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
