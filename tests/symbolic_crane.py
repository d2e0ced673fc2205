"""Independent symbolic derivation of the trolley–cable–payload equations (sympy).

The Lagrangian of trolley and payload on a prescribed girder motion s(x, t) is built from
the positions alone (docs/model.md §1, §3) and differentiated by sympy; nothing is shared with
crane_payload's hand-written equations.
"""
from functools import lru_cache

import numpy as np
import sympy as sp


@lru_cache(maxsize=None)
def lagrange_system():
    """(M, F) as lambdified functions of (q, qd, f, params, girder coefficients).

    The girder displacement is s_i(x, t) = Σ_{j,k≤2} c_ijk x^j t^k (27 coefficients),
    so τ = x̂ + ∂s/∂x and a⁰ come out of the chain rule, as in the paper's Eq. 6.
    """
    t = sp.Symbol("t")
    x, th, ph, de = (sp.Function(n)(t) for n in ("x", "th", "ph", "de"))
    m_T, m_p, l_p, k, g, f, H = sp.symbols("m_T m_p l_p k g f H")
    c = sp.symbols("c0:27")
    X = sp.Symbol("X")
    s = [sum(c[9 * i + 3 * j + kk] * X**j * t**kk for j in range(3) for kk in range(3)) for i in range(3)]
    s = [si.subs(X, x) for si in s]
    r_T = sp.Matrix([x + s[0], H + s[1], s[2]])
    l = l_p + de
    e = sp.Matrix([sp.sin(th) * sp.cos(ph), -sp.cos(th) * sp.cos(ph), -sp.sin(ph)])
    r_p = r_T + l * e
    v_T, v_p = r_T.diff(t), r_p.diff(t)
    T = sp.Rational(1, 2) * m_T * v_T.dot(v_T) + sp.Rational(1, 2) * m_p * v_p.dot(v_p)
    V = g * (m_T * r_T[1] + m_p * r_p[1]) + sp.Rational(1, 2) * k * de**2
    L = T - V
    q = [x, th, ph, de]
    Q = [f, 0, 0, 0]
    eqs = [sp.diff(L.diff(qi.diff(t)), t) - L.diff(qi) - Qi for qi, Qi in zip(q, Q)]
    qd = [qi.diff(t) for qi in q]
    qdd = [qi.diff(t, 2) for qi in q]
    Q_, QD_, QDD_ = sp.symbols("q0:4"), sp.symbols("qd0:4"), sp.symbols("qdd0:4")
    subs = {**dict(zip(qdd, QDD_)), **dict(zip(qd, QD_)), **dict(zip(q, Q_))}
    eqs = [eq.subs(subs) for eq in eqs]
    mass = sp.Matrix([[eq.diff(a) for a in QDD_] for eq in eqs])
    rest = sp.Matrix([eq.subs({a: 0 for a in QDD_}) for eq in eqs])
    args = (t, Q_, QD_, f, (m_T, m_p, l_p, k, g, H), c)
    return sp.lambdify(args, mass, "numpy"), sp.lambdify(args, rest, "numpy")


def accelerations(t, q, qd, f, params, coefficients):
    """[ẍ, θ̈, φ̈, δ̈] from the symbolic Lagrangian at one state."""
    mass, rest = lagrange_system()
    M = np.array(mass(t, q, qd, f, params, coefficients), float)
    R = np.array(rest(t, q, qd, f, params, coefficients), float).ravel()
    return np.linalg.solve(M, -R)


def girder_point(t, x, xd, coefficients):
    """s, ṡ, a⁰, s' of the polynomial girder motion at (x, t), by differentiating numerically exact
    polynomial terms: s_i = Σ c_ijk x^j t^k."""
    c = np.asarray(coefficients, float).reshape(3, 3, 3)
    jx = np.array([1.0, x, x * x]), np.array([0.0, 1.0, 2 * x]), np.array([0.0, 0.0, 2.0])
    kt = np.array([1.0, t, t * t]), np.array([0.0, 1.0, 2 * t]), np.array([0.0, 0.0, 2.0])

    def d(nx, nt):
        return np.einsum("ijk,j,k->i", c, jx[nx], kt[nt])

    s, slope = d(0, 0), d(1, 0)
    return s, d(0, 1) + xd * slope, d(0, 2) + 2 * xd * d(1, 1) + xd * xd * d(2, 0), slope


def reference_rigid_run(params, t_end, sample_times):
    """High-accuracy solution on a rigid girder: symbolic equations, DOP853 (rtol 1e-12),
    restarted at every force switch and buffer event so no step straddles a discontinuity.

    Returns the states (len(sample_times), 8) [x, θ, φ, δ, ẋ, θ̇, φ̇, δ̇].
    """
    from scipy.integrate import solve_ivp

    p = params
    args = (p.m_T, p.m_p, p.l_p, p.k, p.g, 10.6)
    zeros = np.zeros(27)
    force = p.bb_distance * (p.m_T + p.m_p) / p.bb_pulse**2
    switches = [p.bb_start, p.bb_start + p.bb_pulse, p.bb_start + 2 * p.bb_pulse]

    def drive(t):
        return force if switches[0] <= t < switches[1] else (-force if switches[1] <= t < switches[2] else 0.0)

    def buffer(x, xd, contact):
        if contact > 0:
            return min(-p.k_b * (x - p.x_max) - p.c_b * xd, 0.0)
        if contact < 0:
            return max(-p.k_b * (x - p.x_min) - p.c_b * xd, 0.0)
        return 0.0

    delta0 = p.static_stretch if p.delta0 < 0 else p.delta0
    y = np.array([p.x_T0, p.theta0, p.phi0, delta0, 0, 0, 0, 0], float)
    t = 0.0
    out = np.empty((len(sample_times), 8))
    sample_times = np.asarray(sample_times)
    forced = None
    while t < t_end - 1e-12:
        if forced is None:
            contact = 1 if y[0] > p.x_max else (-1 if y[0] < p.x_min else 0)
        else:
            contact = forced
        f_now = drive(t + 1e-9)
        t_next = min([s for s in switches if s > t + 1e-9] + [t_end])

        def rhs(tt, yy):
            f = f_now + buffer(yy[0], yy[4], contact)
            return np.concatenate([yy[4:], accelerations(tt, yy[:4], yy[4:], f, args, zeros)])

        def above(tt, yy):
            return yy[0] - p.x_max
        def below(tt, yy):
            return yy[0] - p.x_min
        def pull(tt, yy):          # the compression-only buffer would start to pull
            if contact > 0:
                return -p.k_b * (yy[0] - p.x_max) - p.c_b * yy[4]
            if contact < 0:
                return p.k_b * (yy[0] - p.x_min) + p.c_b * yy[4]
            return 1.0
        for event, direction in ((above, 1.0 if contact == 0 else -1.0),
                                 (below, -1.0 if contact == 0 else 1.0), (pull, 1.0)):
            event.terminal, event.direction = True, direction
        events = [above, pull] if contact > 0 else ([below, pull] if contact < 0 else [above, below])

        sol = solve_ivp(rhs, (t, t_next), y, method="DOP853", rtol=1e-12, atol=1e-13,
                        dense_output=True, events=events)
        t_stop = sol.t[-1]
        mask = (sample_times >= t - 1e-12) & (sample_times <= t_stop + 1e-12)
        if mask.any():
            out[mask] = sol.sol(sample_times[mask]).T
        y = sol.y[:, -1].copy()
        if sol.status == 1:
            hit_above = events[0] is above and sol.t_events[0].size
            released = contact != 0 and sol.t_events[1].size
            if released or (contact > 0 and sol.t_events[0].size) or (contact < 0 and sol.t_events[0].size):
                forced = 0
            else:
                forced = 1 if hit_above else -1
        else:
            forced = None
        t = t_stop
    return out
