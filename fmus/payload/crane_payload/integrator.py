"""RK4 over one communication step: drive-profile breakpoints and end-buffer contacts.

The step [t, t + H] is cut at the profile's switch times (compared with a 1e-9 s tolerance,
hosts keep time in integer nanoseconds), each piece is covered by equal RK4 steps no longer
than ``max_step``. Inside a piece the bang-bang force is the constant value of that piece,
the harmonic force is evaluated at the stage times. The contact mode (a buffer pushing or not,
the cable taut or slack: ``dynamics.contact_mode``) is held over each RK4 step, so the forces
are smooth inside the step; a step whose end is in another mode is cut where the mode switches
(entry at x_max / x_min, release where the spring–damper would start to pull, the cable going
slack or taut again at δ = 0), found by bisection on RK4 steps. Steps in buffer contact are
refined to a twentieth of the buffer's period.
"""
from dataclasses import dataclass, field, replace
from math import ceil, cos, pi, sin, sqrt
from typing import NamedTuple

from .dynamics import Drive, GirderPoint, PayloadParameters, buffer_side, contact_mode, derivatives

SWITCH_TOLERANCE = 1e-9   # s


def bang_bang(p: PayloadParameters, t: float) -> float:
    """Bang-bang drive: +F for bb_pulse from bb_start, −F for another bb_pulse, then 0;
    F = bb_distance (m_T + m_p) / bb_pulse² (rigid-body travel bb_distance) [N]."""
    force = p.bb_distance * (p.m_T + p.m_p) / p.bb_pulse**2
    if t < p.bb_start:
        return 0.0
    if t < p.bb_start + p.bb_pulse:
        return force
    if t < p.bb_start + 2.0 * p.bb_pulse:
        return -force
    return 0.0


def breakpoints(p: PayloadParameters) -> tuple:
    return (p.bb_start, p.bb_start + p.bb_pulse, p.bb_start + 2 * p.bb_pulse) if p.profile == Drive.BANG_BANG else ()


class Force(NamedTuple):
    """A drive force over a piece of a step: ``value`` [N] when omega = 0, else value sin(omega t)."""
    value: float
    omega: float = 0.0

    def __call__(self, t: float) -> float:
        return self.value if self.omega == 0.0 else self.value * sin(self.omega * t)


def drive(p: PayloadParameters, f_input: float, t_mid: float) -> Force:
    """The drive force f(t) on a piece of the step whose midpoint is t_mid (a Force)."""
    if p.profile == Drive.BANG_BANG:
        return Force(bang_bang(p, t_mid))
    if p.profile == Drive.HARMONIC:
        return Force(p.hm_amplitude, p.hm_ratio * p.omega_n)
    return Force(f_input)


def rk4(p: PayloadParameters, y: list, t: float, h: float, force: Force, girder: GirderPoint,
        mode: int | None = None) -> list:
    """One classical fourth-order Runge–Kutta step of the 10-entry state (a list); kernel.c
    computes the same (``CompiledPayload``)."""
    n = len(y)
    k1 = derivatives(p, y, force(t), girder, mode)
    k2 = derivatives(p, [y[i] + 0.5 * h * k1[i] for i in range(n)], force(t + 0.5 * h), girder, mode)
    k3 = derivatives(p, [y[i] + 0.5 * h * k2[i] for i in range(n)], force(t + 0.5 * h), girder, mode)
    k4 = derivatives(p, [y[i] + h * k3[i] for i in range(n)], force(t + h), girder, mode)
    c = h / 6.0
    return [y[i] + c * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]) for i in range(n)]


@dataclass
class Contact:
    """One end-buffer contact: when it began [s], the side (+1 right, −1 left), the peak
    compression so far [m], and whether the trolley has left the buffer again."""
    start: float
    side: int
    peak: float
    released: bool = False


@dataclass
class Contacts:
    """End-buffer contacts met so far, oldest first."""
    events: list = field(default_factory=list)

    def track(self, p: PayloadParameters, t: float, x: float, side: int) -> None:
        compression = x - p.x_max if side > 0 else p.x_min - x
        if side and (not self.events or self.events[-1].released):
            self.events.append(Contact(t, side, max(compression, 0.0)))
        elif side:
            self.events[-1].peak = max(self.events[-1].peak, compression)
        elif self.events and not self.events[-1].released:
            self.events[-1].released = True

    def copy(self) -> "Contacts":
        """An independent copy (only the last contact can still change: the others are shared)."""
        if self.events and not self.events[-1].released:
            return Contacts([*self.events[:-1], replace(self.events[-1])])
        return Contacts(list(self.events))


def _switch_fraction(p, y, t, h, force, girder, mode, rk4):
    """Largest fraction s of the step that stays in ``mode`` (bisection on RK4 steps)."""
    lo, hi = 0.0, 1.0
    for _ in range(48):
        mid = 0.5 * (lo + hi)
        y_mid = rk4(p, y, t, mid * h, force, girder, mode)
        if contact_mode(p, y_mid) == mode:
            lo = mid
        else:
            hi = mid
    return hi


AXIAL_RESOLUTION = 0.3    # ω h of an internal RK4 step on the cable's stretching modes
UNRESOLVED_AXIAL = 1.0    # ω h of an internal step where the communication step does not resolve them
SWING_RESOLUTION = 0.1    # ω h of an internal step on the swing with the trolley rolling along


def internal_step(p: PayloadParameters, y: list, H: float) -> float:
    """The longest internal RK4 step [s], for the cable's stretching modes at y and for the swing.
    Stretching, ω² = k/m_p + k e_x²/m_T (the payload on the cable, and the trolley pulled along
    its rail by the cable's x part): ω h ≤ AXIAL_RESOLUTION where the communication step H
    resolves them (ω H ≤ 1; the paper's cable: 19 ms, more than its step), else ω h ≤
    UNRESOLVED_AXIAL, where RK4 damps them by 0.6 % of their amplitude per internal step (a steel
    rope, 1e8 N/m with 200 kg: 1.4 ms). The exchange cannot carry a mode its step does not resolve
    (held over the step, the girder point excites it each step; sampled at the step's end, it
    reaches the frame aliased); left undamped, it fed the girder's vertical mode with the payload
    (docs/stability.md). The frame's ρ∞ < 1 damps its own unresolved modes the same way.
    Swing, ω² = (g/l_p)(1 + m_p/m_T) (the pendulum whose free trolley rolls against it): ω h ≤
    SWING_RESOLUTION. RK4 takes (ω h)⁶/72 of a mode's energy per step, so a long run keeps the
    swing's energy: at the fastest swing of the rope range, 5000 kg on 0.5 m under a 50 kg trolley
    (ω = 44.5 rad/s: 1.7 ms), a rigid girder's run loses 0.071 J of 186 J over 1000 s, at one
    step per 5 ms 16 J (the paper's payload, 15.7 rad/s: 6.4 ms, more than its step)."""
    e_x = sin(y[1]) * cos(y[2])
    omega = sqrt(p.k / p.m_p + p.k * e_x * e_x / p.m_T)
    swing = sqrt(p.g / p.l_p * (1.0 + p.m_p / p.m_T))
    return min((AXIAL_RESOLUTION if omega * H <= 1.0 else UNRESOLVED_AXIAL) / omega, SWING_RESOLUTION / swing)


def advance(p: PayloadParameters, y: list, t: float, H: float, f_input: float, girder: GirderPoint,
            contacts: "Contacts", kernel: object = None) -> tuple:
    """Integrate the state y from t over H [s]; returns (y, force at the end of the step).
    ``kernel``: a ``CompiledPayload`` to compute the same (None: this module's Python)."""
    step = rk4 if kernel is None else kernel
    end = t + H
    h_max = min(p.max_step if p.max_step > 0 else H, internal_step(p, y, H))
    cuts = [b for b in breakpoints(p) if t + SWITCH_TOLERANCE < b < end - SWITCH_TOLERANCE]
    edges = [t] + cuts + [end]
    force = None
    for a, b in zip(edges, edges[1:]):
        force = drive(p, f_input, 0.5 * (a + b))
        n = max(1, ceil((b - a) / h_max - 1e-9))
        free = None
        if kernel is not None and (not contacts.events or contacts.events[-1].released):
            free = kernel.free_steps(y, a, b, n, force, girder)     # None once a buffer pushes or the cable slackens
        if free is not None:
            y = free
            continue
        for i in range(n):
            y = _contact_step(p, y, a + (b - a) * i / n, (b - a) / n, force, girder, contacts, step)
    return y, force(end)


def _contact_step(p, y, t, h, force, girder, contacts, rk4):
    """One RK4 step of size h, cut where the contact mode switches and refined in buffer contact."""
    end = t + h
    mode = contact_mode(p, y)
    h_contact = 2 * pi / sqrt(max(p.k_b, 1e-300) / p.m_T) / 20.0
    while end - t > 1e-12 * max(1.0, abs(end)):
        step = end - t if buffer_side(mode) == 0 else min(end - t, h_contact)
        y1 = rk4(p, y, t, step, force, girder, mode)
        new_mode = contact_mode(p, y1)
        if new_mode != mode:
            s = _switch_fraction(p, y, t, step, force, girder, mode, rk4)
            if s * step > 1e-12:
                step *= s
                y1 = rk4(p, y, t, step, force, girder, mode)
                new_mode = contact_mode(p, y1)
        t += step
        y = y1
        mode = new_mode
        contacts.track(p, t, y[0], buffer_side(mode))
    return y
