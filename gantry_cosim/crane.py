"""What the two crane models exchange, in-process (the monolithic reference and the direct
benchmark loop): the frame's trolley point for the payload, the payload's values for the frame,
and the coupled initial state (the fixed point of that exchange at t0)."""
import numpy as np

from crane_payload import GirderPoint


def girder_of(point):
    """The payload's girder input from the frame's TrolleyPoint, as Python floats (what an FMU
    receives; numpy scalars would slow the payload's arithmetic)."""
    return GirderPoint(tuple(point.s.tolist()), tuple(point.sd.tolist()), tuple(point.a0.tolist()),
                       tuple(point.slope.tolist()))


def trolley_values(payload):
    """[x_T, ẋ_T, ẍ_T, F_c_x, F_c_y, F_c_z] of the payload unit (the frame's inputs)."""
    return [payload.y[0], payload.y[4], payload.acceleration, *payload.cable_force]


def coupled_start(frame, payload, static=True, tolerance=1e-12, sweeps=60):
    """Exchange at t0 until the values agree; sets the payload's girder input and datum and
    returns the frame's (state, trolley point)."""
    previous = None
    for _ in range(sweeps):
        x, xd, xdd, *f_c = trolley_values(payload)
        state = frame.initial_state(x, xd, xdd, tuple(f_c), static=static)
        point = frame.trolley_point(state, x, xd)
        payload.girder = girder_of(point)
        now = np.concatenate([trolley_values(payload), point.a0])
        if previous is not None and np.all(np.abs(now - previous) <= tolerance * (1 + np.abs(now))):
            break
        previous = now
    payload.set_datum()
    return state, point
