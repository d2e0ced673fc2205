"""Trolley, elastic hoist cable and payload on a moving girder point (docs/model.md, "Payload").

Coordinates x_T, θ, φ, δ; l = l_p + δ; cable direction e = (sθcφ, −cθcφ, −sφ) with
e_θ = ∂e/∂θ = (cθcφ, sθcφ, 0), e_φ = ∂e/∂φ = (−sθsφ, cθsφ, −cφ) (mutually orthogonal,
|e_θ| = cφ, |e_φ| = |e| = 1). The trolley point moves with the girder, r̈_T = ẍ_T τ + a⁰,
τ = x̂ + s'; the payload is at r_p = r_T + l e, so

    r̈_p = ẍ_T τ + δ̈ e + l θ̈ e_θ + l φ̈ e_φ + h,
    h = a⁰ + 2δ̇(θ̇ e_θ + φ̇ e_φ) + l(θ̇² e_θθ + 2θ̇φ̇ e_θφ + φ̇² e_φφ).

Lagrange's equations Σ m_i (r̈_i + gŷ)·∂r_i/∂q_j = Q_j with ∂r_p/∂(θ, φ, δ) = (l e_θ, l e_φ, e):
the θ, φ, δ equations are the projections of Newton's law for the payload,
m_p (r̈_p + gŷ) = −kδ e, on the orthogonal basis (e_θ, e_φ, e). Substituting it in the x_T
equation leaves the trolley alone on its rail:

    m_T (ẍ_T τ + a⁰ + gŷ)·τ − kδ e·τ = f_x + F_b,

so the 4×4 system is triangular: ẍ_T first, then
    θ̈ = −(ẍ_T τ + h + gŷ)·e_θ / (l cos²φ),  φ̈ = −(ẍ_T τ + h + gŷ)·e_φ / l,
    δ̈ = −(ẍ_T τ + h + gŷ)·e − kδ/m_p.
tests/test_payload.py checks this against a symbolic Lagrangian (tests/symbolic_crane.py).

The angles and the stretch are measured from the trolley point, so they refer to a girder
point (s, ṡ): the *anchor*. ``reanchor`` moves them to another anchor without moving the
payload, which is how the unit takes the girder motion the frame reports.
"""
from dataclasses import dataclass, fields
from enum import IntEnum
from math import asin, atan2, cos, isfinite, sin, sqrt
from typing import Sequence

GRAVITY = 9.81


class Drive(IntEnum):
    """The drive force on the trolley (the parameter ``profile``): the input f_x, the paper's
    bang-bang pulses, or its harmonic force."""
    INPUT = 0
    BANG_BANG = 1
    HARMONIC = 2


@dataclass
class PayloadParameters:
    """Parameters of the trolley–cable–payload unit (SI, angles in rad).

    delta0 < 0 selects the static stretch k δ0 = m_p g cosθ0 cosφ0. The drive profile is
    0 (input f_x), 1 (bang-bang) or 2 (harmonic F0 sin(r ω_n t), ω_n = √(g/l_p)).
    End buffers act beyond [x_min, x_max] as compression-only spring–dampers (k_b, c_b).
    """
    m_T: float = 50.0
    m_p: float = 1200.0
    l_p: float = 1.0
    k: float = 2.5e5
    g: float = GRAVITY
    theta0: float = 0.08726646259971647    # 5°
    phi0: float = 0.08726646259971647
    delta0: float = -1.0
    x_T0: float = 0.0
    profile: int = 1
    bb_distance: float = 12.0
    bb_start: float = 1.0
    bb_pulse: float = 6.0
    hm_amplitude: float = 100.0
    hm_ratio: float = 0.5
    x_min: float = 0.0
    x_max: float = 12.0
    k_b: float = 1e6
    c_b: float = 1e4
    max_step: float = 0.0                    # ≤ 0: the communication step

    def problems(self) -> list:
        """Every invalid value, as messages naming the parameter and its value."""
        out = [f"{f.name} = {getattr(self, f.name)!r} is not finite" for f in fields(self)
               if not isfinite(getattr(self, f.name))]
        if out:
            return out
        positive = ("m_T", "m_p", "l_p", "k", "g")
        out += [f"{name} = {getattr(self, name)!r} must be > 0" for name in positive
                if not getattr(self, name) > 0]
        for name in ("theta0", "phi0"):
            if not abs(getattr(self, name)) < 1.5:
                out.append(f"{name} = {getattr(self, name)!r} rad must satisfy |{name}| < 1.5 (angles are in rad)")
        if self.profile not in tuple(Drive):
            out.append(f"profile = {self.profile!r} must be 0 (input f_x), 1 (bang-bang) or 2 (harmonic)")
        if self.profile == Drive.BANG_BANG:
            if not self.bb_pulse > 0:
                out.append(f"bb_pulse = {self.bb_pulse!r} must be > 0")
            if not self.bb_start >= 0:
                out.append(f"bb_start = {self.bb_start!r} must be ≥ 0")
        if self.profile == Drive.HARMONIC and not self.hm_ratio > 0:
            out.append(f"hm_ratio = {self.hm_ratio!r} must be > 0")
        if not self.x_max > self.x_min:
            out.append(f"x_max = {self.x_max!r} must exceed x_min = {self.x_min!r}")
        if not self.x_min - 0.1 <= self.x_T0 <= self.x_max + 0.1:
            out.append(f"x_T0 = {self.x_T0!r} lies outside the girder [{self.x_min}, {self.x_max}]")
        if self.k_b < 0 or self.c_b < 0:
            out.append(f"k_b = {self.k_b!r}, c_b = {self.c_b!r} must be ≥ 0")
        if self.max_step < 0:
            out.append(f"max_step = {self.max_step!r} must be ≥ 0")
        return out

    @property
    def static_stretch(self) -> float:
        return self.m_p * self.g * cos(self.theta0) * cos(self.phi0) / self.k

    @property
    def omega_n(self) -> float:
        """Pendulum frequency √(g/l_p) [rad/s] the harmonic ratio refers to (paper)."""
        return sqrt(self.g / self.l_p)


@dataclass
class GirderPoint:
    """The trolley point's motion from the frame: s, ṡ, a⁰, s' (u, v, w; docs/model.md)."""
    s: tuple = (0.0, 0.0, 0.0)
    sd: tuple = (0.0, 0.0, 0.0)
    a0: tuple = (0.0, 0.0, 0.0)
    slope: tuple = (0.0, 0.0, 0.0)


SLACK = 4      # added to a contact mode while the cable is slack


def buffer_mode(p: PayloadParameters, x: float, xd: float) -> int:
    """+1 / −1 while the upper / lower end buffer pushes, else 0."""
    if x > p.x_max and p.k_b * (x - p.x_max) + p.c_b * xd > 0.0:
        return 1
    if x < p.x_min and p.k_b * (x - p.x_min) + p.c_b * xd < 0.0:
        return -1
    return 0


def contact_mode(p: PayloadParameters, y: Sequence[float]) -> int:
    """The state's contact mode: ``buffer_mode``, plus SLACK while the cable is slack (δ ≤ 0).
    An RK4 step holds it, so that the buffers' and the cable's forces are smooth inside the step,
    and a step that ends in another mode is cut where it switches (integrator.py)."""
    return buffer_mode(p, y[0], y[4]) + (SLACK if y[3] <= 0.0 else 0)


def buffer_side(mode: int) -> int:
    """The end buffer pushing in a contact mode: +1, −1 or 0."""
    return mode - SLACK if mode > 1 else mode


def buffer_force(p: PayloadParameters, x: float, xd: float, mode: int | None = None) -> float:
    """End-buffer force on the trolley [N] (docs/model.md §3): beyond x_max (x_min) a spring–damper
    −k_b(x − x_max) − c_b ẋ that only pushes. With a contact ``mode`` given (``contact_mode``) the
    force of its buffer is returned unclamped, smooth in the state, for use inside an RK4 step."""
    mode = buffer_mode(p, x, xd) if mode is None else buffer_side(mode)
    if mode > 0:
        return -p.k_b * (x - p.x_max) - p.c_b * xd
    if mode < 0:
        return -p.k_b * (x - p.x_min) - p.c_b * xd
    return 0.0


def derivatives(p: PayloadParameters, y: Sequence[float], f_drive: float, girder: GirderPoint,
                mode: int | None = None) -> list:
    """Time derivative of the state y = [x, θ, φ, δ, ẋ, θ̇, φ̇, δ̇, W_drive, W_buffer].

    f_drive [N] is the drive force, ``girder`` a GirderPoint (a⁰ and s' are used), ``mode``
    the contact mode held over a step (``contact_mode``; None: from the state): held taut, the
    cable pulls kδ also where δ has just turned negative, until the step is cut there. The last
    two entries integrate the drive and buffer work, f ẋ and F_b ẋ.
    """
    x, th, ph, de, xd, thd, phd, ded = y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7]
    st, ct, sp, cp = sin(th), cos(th), sin(ph), cos(ph)
    length = p.l_p + de
    tx, ty, tz = 1.0 + girder.slope[0], girder.slope[1], girder.slope[2]
    ax, ay, az = girder.a0[0], girder.a0[1] + p.g, girder.a0[2]          # a⁰ + gŷ
    ex, ey, ez = st * cp, -ct * cp, -sp
    etx, ety = ct * cp, st * cp
    epx, epy, epz = -st * sp, ct * sp, -cp
    fb = buffer_force(p, x, xd, mode)
    kd = tension(p, de) if mode is None else (0.0 if mode > 1 else p.k * de)
    xdd = ((f_drive + fb + kd * (ex * tx + ey * ty + ez * tz) - p.m_T * (ax * tx + ay * ty + az * tz))
           / (p.m_T * (tx * tx + ty * ty + tz * tz)))
    w_tt, w_tp, w_pp = thd * thd, 2.0 * thd * phd, phd * phd
    # ẍ τ + h + gŷ, with e_θθ = (−sθcφ, cθcφ, 0), e_θφ = (−cθsφ, −sθsφ, 0), e_φφ = −e
    px = xdd * tx + ax + 2.0 * ded * (thd * etx + phd * epx) + length * (-w_tt * st * cp - w_tp * ct * sp - w_pp * ex)
    py = xdd * ty + ay + 2.0 * ded * (thd * ety + phd * epy) + length * (w_tt * ct * cp - w_tp * st * sp - w_pp * ey)
    pz = xdd * tz + az + 2.0 * ded * phd * epz - length * w_pp * ez
    thdd = -(px * etx + py * ety) / (length * cp * cp)
    phdd = -(px * epx + py * epy + pz * epz) / length
    dedd = -(px * ex + py * ey + pz * ez) - kd / p.m_p
    return [xd, thd, phd, ded, xdd, thdd, phdd, dedd, f_drive * xd, fb * xd]


def tension(p: PayloadParameters, delta: float) -> float:
    """Cable tension k max(δ, 0) [N]: a slack cable (δ ≤ 0) pulls nothing."""
    return p.k * delta if delta > 0.0 else 0.0


def cable_force(p: PayloadParameters, y: Sequence[float]) -> tuple:
    """Force of the cable on the trolley F_c = T e [N], T = k max(δ, 0) (state only)."""
    th, ph = y[1], y[2]
    kd = tension(p, y[3])
    return (kd * sin(th) * cos(ph), -kd * cos(th) * cos(ph), -kd * sin(ph))


def positions(p: PayloadParameters, y: Sequence[float], girder: GirderPoint, height: float) -> tuple:
    """Trolley and payload positions and velocities (r_T, ṙ_T, r_p, ṙ_p), each a 3-tuple [m, m/s]."""
    x, th, ph, de, xd, thd, phd, ded = y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7]
    st, ct, sp, cp = sin(th), cos(th), sin(ph), cos(ph)
    length = p.l_p + de
    ex, ey, ez = st * cp, -ct * cp, -sp
    s, sd = girder.s, girder.sd
    r_t = (x + s[0], height + s[1], s[2])
    v_t = (xd + sd[0], sd[1], sd[2])
    r_p = (r_t[0] + length * ex, r_t[1] + length * ey, r_t[2] + length * ez)
    v_p = (v_t[0] + ded * ex + length * (thd * ct * cp - phd * st * sp),
           v_t[1] + ded * ey + length * (thd * st * cp + phd * ct * sp),
           v_t[2] + ded * ez - length * phd * cp)
    return r_t, v_t, r_p, v_p


def energy(p: PayloadParameters, y: Sequence[float], girder: GirderPoint, height: float, datum: tuple,
           kinematics: tuple | None = None) -> float:
    """Trolley–payload energy ½m_T|ṙ_T|² + ½m_p|ṙ_p|² + g(m_T y_T + m_p y_p) + ½k max(δ, 0)² [J],
    heights measured from ``datum`` = (y_T, y_p) of the initial configuration (docs/model.md §5).
    ``kinematics``: the result of ``positions`` when already computed."""
    r_t, v_t, r_p, v_p = kinematics or positions(p, y, girder, height)
    kinetic = 0.5 * (p.m_T * (v_t[0] ** 2 + v_t[1] ** 2 + v_t[2] ** 2)
                     + p.m_p * (v_p[0] ** 2 + v_p[1] ** 2 + v_p[2] ** 2))
    potential = p.g * (p.m_T * (r_t[1] - datum[0]) + p.m_p * (r_p[1] - datum[1]))
    stretch = y[3] if y[3] > 0.0 else 0.0
    return kinetic + potential + 0.5 * p.k * stretch ** 2


def girder_load(p: PayloadParameters, y: Sequence[float], xdd: float, girder: GirderPoint) -> tuple:
    """The load of the trolley unit on the girder point, global (x, y, z) [N], apart from the
    trolley's weight and vertical and lateral inertia (which ride with the girder):
    the cable's pull F_c and, along x, the trolley's inertia −m_T r̈_T,x with
    r̈_T,x = ẍ_T (1 + s'_u) + a⁰_x. By the trolley's equation this is −(f_x + F_b) plus the
    x-part of the wheels' normal force: the girder feels the drive and the buffers."""
    f_c = cable_force(p, y)
    inertia_x = p.m_T * (xdd * (1.0 + girder.slope[0]) + girder.a0[0])
    return (f_c[0] - inertia_x, f_c[1], f_c[2])


def cable_stiffness(p: PayloadParameters, y: Sequence[float]) -> tuple:
    """(K_yy, K_yz, K_zz) [N/m]: the cable's pull on the trolley changes by −K d when the girder
    point moves by d = (d_v, d_w) and the payload does not, K the v–w block of
    k e eᵀ + (T/l)(I − e eᵀ) (axial and geometric stiffness). Along x the load is the drive's
    and the buffers' reaction, which the girder's displacement does not change; the cable's
    small v–u cross term (k − T/l) e_y e_x stays explicit."""
    th, ph = y[1], y[2]
    e_y, e_z = -cos(th) * cos(ph), -sin(ph)
    if y[3] <= 0.0:                                  # slack: no pull, no stiffness
        return 0.0, 0.0, 0.0
    axial, geometric = p.k, p.k * y[3] / (p.l_p + y[3])
    d = axial - geometric
    return geometric + d * e_y * e_y, d * e_y * e_z, geometric + d * e_z * e_z


def reanchor(p: PayloadParameters, y: Sequence[float], old: tuple, new: tuple) -> list:
    """The state y measured from the girder point ``new`` = (s, ṡ) instead of ``old``, with the
    payload's position and velocity unchanged; the trolley keeps its place x_T on the girder and
    goes with it, but keeps its speed along x: it rolls on the girder, so a change of the
    girder's axial velocity goes into ẋ_T (taken into the trolley's absolute speed instead, each
    step's axial prediction error changed the energy by m_T ẋ Δṡ_u: 0.36 J/s with 2500 kg on
    10 m). Returns a new list; entries past the eighth are kept. (Keeping the trolley's absolute
    x instead, as a free-rolling trolley would, moves the load point along the girder by every
    step's axial prediction error; measured, it drifts more: docs/model.md §7.)"""
    th, ph, de, thd, phd, ded = y[1], y[2], y[3], y[5], y[6], y[7]
    st, ct, sp, cp = sin(th), cos(th), sin(ph), cos(ph)
    length = p.l_p + de
    e = (st * cp, -ct * cp, -sp)
    e_t = (ct * cp, st * cp, 0.0)
    e_p = (-st * sp, ct * sp, -cp)
    (s0, v0), (s1, v1) = old, new
    d = [length * e[i] + s0[i] - s1[i] for i in range(3)]                 # trolley point → payload
    dd = [ded * e[i] + length * (thd * e_t[i] + phd * e_p[i]) + (v0[i] - v1[i] if i else 0.0) for i in range(3)]
    length = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    e = [c / length for c in d]
    ph = asin(max(-1.0, min(1.0, -e[2])))
    th = atan2(e[0], -e[1])
    st, ct, sp, cp = sin(th), cos(th), sin(ph), cos(ph)
    e_t = (ct * cp, st * cp, 0.0)
    e_p = (-st * sp, ct * sp, -cp)
    out = list(y)
    out[1], out[2], out[3], out[4] = th, ph, length - p.l_p, y[4] + v0[0] - v1[0]
    out[5] = (e_t[0] * dd[0] + e_t[1] * dd[1]) / (length * cp * cp)
    out[6] = (e_p[0] * dd[0] + e_p[1] * dd[1] + e_p[2] * dd[2]) / length
    out[7] = e[0] * dd[0] + e[1] * dd[1] + e[2] * dd[2]
    return out
