"""Verification system of the paper (Kyrychko et al., Proc. R. Soc. A 462, 2006; docs/model.md §6):
a cart of mass M on a spring k and damper c, driven by F0 sin(Ωt), carrying a pendulum (m, l).

    (M + m) ẍ + c ẋ + k x + m l (θ̈ cosθ − θ̇² sinθ) = F(t)
    l θ̈ + ẍ cosθ + g sinθ = 0

Partition: the cart (Newmark-β) feels the rod's horizontal pull F_p = T sinθ, the pendulum
(RK4) is driven by the cart acceleration a. With the rod tension
T = m(g cosθ + l θ̇² − a sinθ), the two equations above are recovered exactly.

Parameter values of the paper were lost with its figure; these are representative (cart
5 kg, pendulum 0.5 kg × 0.3 m, cart frequency √(k/(M+m)) = 6.0 rad/s close to the
pendulum's √(g/l) = 5.7 rad/s, so the two exchange energy visibly).
"""
from dataclasses import dataclass
from math import ceil, cos, sin
from typing import TYPE_CHECKING

if TYPE_CHECKING:           # numpy only for the monolithic reference: the FMUs need the standard library
    import numpy as np

GRAVITY = 9.81


@dataclass
class OscillatorParameters:
    M: float = 5.0          # cart mass [kg]
    k: float = 200.0        # spring [N/m]
    c: float = 1.0          # damper [N s/m]
    F0: float = 2.0         # drive amplitude [N]
    Omega: float = 5.0      # drive frequency [rad/s]
    x0: float = 0.0         # [m]
    v0: float = 0.0         # [m/s]
    k_c: float = 0.0        # coupling spring to another body at x_c [N/m]
    d_c: float = 0.0        # coupling damper to another body moving at v_c [N s/m]

    def problems(self) -> list:
        return [f"{n} = {getattr(self, n)!r} must be > 0" for n in ("M", "k") if not getattr(self, n) > 0] + \
               [f"{n} = {getattr(self, n)!r} must be ≥ 0" for n in ("c", "k_c", "d_c") if not getattr(self, n) >= 0]


@dataclass
class PendulumParameters:
    m: float = 0.5          # bob mass [kg]
    l: float = 0.3          # rod length [m]
    g: float = GRAVITY
    theta0: float = 0.1     # [rad]
    omega0: float = 0.0     # [rad/s]

    def problems(self) -> list:
        return [f"{n} = {getattr(self, n)!r} must be > 0" for n in ("m", "l", "g") if not getattr(self, n) > 0]


class CartNewmark:
    """Mass–spring–damper cart, Newmark-β (β = 1/4, γ = 1/2); external force held over a step.

    An optional coupling spring–damper (k_c, d_c) ties the cart to another body at (x_c, v_c)
    (inputs held over a step): two carts so coupled are the classic two-mass benchmark.
    The coupling is part of the cart's own stiffness and damping: k + k_c, c + d_c, with
    k_c x_c + d_c v_c on the load side."""

    def __init__(self, p):
        self.p = p
        self.x, self.v = p.x0, p.v0
        self.a = 0.0
        self.dissipated = 0.0

    def drive(self, t: float) -> float:
        return self.p.F0 * sin(self.p.Omega * t)

    def initialize(self, f_ext: float, x_c: float = 0.0, v_c: float = 0.0, t: float = 0.0) -> None:
        p = self.p
        self.a = (self.drive(t) + f_ext + p.k_c * x_c + p.d_c * v_c - (p.c + p.d_c) * self.v
                  - (p.k + p.k_c) * self.x) / p.M

    def step(self, t: float, h: float, f_ext: float, x_c: float = 0.0, v_c: float = 0.0) -> None:
        p = self.p
        k, c = p.k + p.k_c, p.c + p.d_c
        a0, a1 = 4.0 / (h * h), 2.0 / h
        f = self.drive(t + h) + f_ext + p.k_c * x_c + p.d_c * v_c
        rhs = f + p.M * (a0 * self.x + 4.0 / h * self.v + self.a) + c * (a1 * self.x + self.v)
        x = rhs / (k + a0 * p.M + a1 * c)
        a = a0 * (x - self.x) - 4.0 / h * self.v - self.a
        v = self.v + 0.5 * h * (self.a + a)
        self.dissipated += h * p.c * (0.5 * (self.v + v)) ** 2
        self.x, self.v, self.a = x, v, a

    @property
    def energy(self) -> float:
        """Kinetic plus own-spring energy [J] (the coupling spring is shared, not included)."""
        return 0.5 * self.p.M * self.v**2 + 0.5 * self.p.k * self.x**2


class PendulumRK4:
    """Pendulum on a pivot of acceleration a (held over a step), RK4; internal step ≤ max_step."""

    def __init__(self, p, max_step=0.0):
        self.p = p
        self.theta, self.omega = p.theta0, p.omega0
        self.max_step = max_step

    def _rate(self, theta, omega, a):
        return omega, -(a * cos(theta) + self.p.g * sin(theta)) / self.p.l

    def step(self, h: float, a: float) -> None:
        n = max(1, int(ceil(h / self.max_step - 1e-9))) if self.max_step > 0 else 1
        dt = h / n
        th, om = self.theta, self.omega
        for _ in range(n):
            k1 = self._rate(th, om, a)
            k2 = self._rate(th + 0.5 * dt * k1[0], om + 0.5 * dt * k1[1], a)
            k3 = self._rate(th + 0.5 * dt * k2[0], om + 0.5 * dt * k2[1], a)
            k4 = self._rate(th + dt * k3[0], om + dt * k3[1], a)
            th += dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            om += dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        self.theta, self.omega = th, om

    def pull(self, a: float) -> float:
        """Horizontal force of the rod on the pivot T sinθ [N] for pivot acceleration a."""
        p = self.p
        tension = p.m * (p.g * cos(self.theta) + p.l * self.omega**2 - a * sin(self.theta))
        return tension * sin(self.theta)


def monolithic(cart: "OscillatorParameters", pendulum: "PendulumParameters", times: "np.ndarray",
               rtol: float = 1e-11, atol: float = 1e-12) -> "np.ndarray":
    """Reference solution of the coupled equations (RK45, the paper's ODE45 check) at ``times``.

    Returns an array (len(times), 4): x, ẋ, θ, θ̇. (numpy and scipy are needed here only: the
    FMUs' models are plain Python.)
    """
    import numpy as np
    from scipy.integrate import solve_ivp
    M, k, c, F0, W = cart.M, cart.k, cart.c, cart.F0, cart.Omega
    m, l, g = pendulum.m, pendulum.l, pendulum.g

    def rhs(t, y):
        x, v, th, om = y
        A = np.array([[M + m, m * l * cos(th)], [cos(th), l]])
        b = np.array([F0 * sin(W * t) - c * v - k * x + m * l * om * om * sin(th), -g * sin(th)])
        xdd, thdd = np.linalg.solve(A, b)
        return [v, xdd, om, thdd]

    sol = solve_ivp(rhs, (times[0], times[-1]), [cart.x0, cart.v0, pendulum.theta0, pendulum.omega0],
                    method="RK45", t_eval=times, rtol=rtol, atol=atol)
    return sol.y.T
