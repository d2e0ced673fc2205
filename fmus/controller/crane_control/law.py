"""The control law of crane_control (see __init__.py for the model and the tuning rule)."""
import math

import numpy as np
from scipy.linalg import expm, solve_discrete_are

from .parameters import ControllerParameters


def linear_model(p: ControllerParameters) -> tuple:
    """(A, B) of the linearised rigid trolley-pendulum, state [x, ẋ, θ, θ̇], input f [N]."""
    A = np.array([[0.0, 1.0, 0.0, 0.0],
                  [0.0, 0.0, p.m_p * p.g / p.m_T, 0.0],
                  [0.0, 0.0, 0.0, 1.0],
                  [0.0, 0.0, -(p.m_T + p.m_p) * p.g / (p.m_T * p.l), 0.0]])
    B = np.array([[0.0], [1.0 / p.m_T], [0.0], [-1.0 / (p.m_T * p.l)]])
    return A, B


def sampled(A: np.ndarray, B: np.ndarray, h: float) -> tuple:
    """(A_d, B_d) of ẋ = A x + B u with u held over h (zero-order hold, exact)."""
    n, m = B.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = A, B
    phi = expm(block * h)
    return phi[:n, :n], phi[:n, n:]


def lqr_gain(p: ControllerParameters, h: float) -> np.ndarray:
    """K (4 values) of the discrete LQR at sampling step h [s], Bryson's weights."""
    Q = np.diag([1 / p.max_position_error ** 2, 1 / p.max_speed_error ** 2,
                 1 / p.max_swing ** 2, 1 / p.max_swing_rate ** 2]) * h
    R = np.array([[h / p.f_max ** 2]])
    if p.sway_feedback:
        A, B = linear_model(p)
    else:
        A, B, Q = np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0 / p.m_T]]), Q[:2, :2]
    Ad, Bd = sampled(A, B, h)
    P = solve_discrete_are(Ad, Bd, Q, R)
    K = np.linalg.solve(R + Bd.T @ P @ Bd, Bd.T @ P @ Ad)[0]
    return K if p.sway_feedback else np.concatenate([K, [0.0, 0.0]])


def shaper(kind: int, period: float) -> tuple:
    """Impulse times [s] and amplitudes of a ZV (kind 1) or ZVD (2) shaper for an undamped
    mode of ``period``; kind 0 is the identity."""
    if kind == 1:
        return (0.0, period / 2), (0.5, 0.5)
    if kind == 2:
        return (0.0, period / 2, period), (0.25, 0.5, 0.25)
    return (0.0,), (1.0,)


class Reference:
    """The (optionally shaped) point-to-point reference: r, ṙ, r̈ at time t."""

    def __init__(self, p: ControllerParameters):
        self.p = p
        self.a = 4 * (p.x_target - p.x_start) / p.move_time ** 2
        self.times, self.weights = shaper(p.shaping, 2 * math.pi * math.sqrt(p.l / p.g))

    def _unshaped(self, t):
        p, a = self.p, self.a
        T, tau = p.move_time, t - p.t_start
        if tau <= 0:
            return p.x_start, 0.0, 0.0
        if tau >= T:
            return p.x_target, 0.0, 0.0
        if tau <= T / 2:
            return p.x_start + a * tau ** 2 / 2, a * tau, a
        rest = T - tau
        return p.x_target - a * rest ** 2 / 2, a * rest, -a

    def __call__(self, t):
        r = v = acc = 0.0
        for delay, weight in zip(self.times, self.weights):
            x, xd, xdd = self._unshaped(t - delay)
            r, v, acc = r + weight * x, v + weight * xd, acc + weight * xdd
        return r, v, acc

    @property
    def end(self) -> float:
        """When the shaped reference has arrived [s]."""
        return self.p.t_start + self.p.move_time + self.times[-1]


class AntiSwayLaw:
    """f(t, h, x, ẋ, θ, θ̇): the force to hold over [t, t + h] (module docstring), with the
    gain designed for ``design_step``. At a smaller step the same gain stays stable on the
    tuning model (checked down to 0.3 ms); a discrete design at each step would not do: its
    gains grow as 1/h and made the force chatter on the flexible crane at 1.25 ms. ``last``
    holds the latest (r, unsaturated f)."""

    def __init__(self, p: ControllerParameters):
        self.p = p
        self.gain = lqr_gain(p, p.design_step)
        self.reference = Reference(p)
        self.last = (p.x_start, 0.0)

    def force(self, t: float, h: float, x: float, xd: float, theta: float, theta_d: float) -> float:
        r, v, _ = self.reference(t)
        acc = (self.reference(t + h)[1] - v) / h      # the mean over the held step: no jump at a switch
        error = np.array([x - r, xd - v, theta, theta_d])
        wanted = (self.p.m_T + self.p.m_p) * acc - float(self.gain @ error)
        self.last = (r, wanted)
        return max(-self.p.f_max, min(self.p.f_max, wanted))
