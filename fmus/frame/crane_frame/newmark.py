"""Newmark-β for a modal structure carrying a moving trolley mass (MODEL.md §2).

In the full M-orthonormal modal basis q = Φη (Φᵀ M Φ = I, Φᵀ K Φ = Ω², Φᵀ C Φ = diag(c))
Newmark-β is the same recurrence as in physical coordinates, exactly, but the effective
stiffness is diagonal. The trolley adds, with Ñ = Φᵀ N (n×3) and primes d/dx_T,

    (I + m_T Ñ Ñᵀ) η̈ + (diag(c) + 2 m_T ẋ Ñ Ñ'ᵀ) η̇ + (Ω² + m_T ẋ² Ñ Ñ''ᵀ + m_T ẍ Ñ Ñ'ᵀ) η = Ñ f,
    f = F_c − m_T g ŷ − m_T ẍ x̂,

a rank-3 change of the effective stiffness solved with the Woodbury identity, so nothing is
refactored. Matrices are taken at t + Δt and damping enters the effective load (Bathe):
R̂ = R + M(a0 q + a2 q̇ + a3 q̈) + C(a1 q + a4 q̇ + a5 q̈).
"""
import numpy as np

GRAVITY = 9.81
_I3 = np.eye(3)
_EYE = {2: np.eye(2), 3: _I3}
_ALL = (slice(0, 3), slice(3, 6), slice(6, 9))   # rows of N, N', N'' in the (9, n) shapes
_VW = (slice(1, 3), slice(4, 6), slice(7, 9))    # the same, vertical and lateral only


def newmark_coefficients(h, beta=0.25, gamma=0.5):
    """a0…a7 of the paper's Table 1 (Bathe's notation) for step h [s]."""
    a0 = 1.0 / (beta * h * h)
    return (a0, gamma / (beta * h), 1.0 / (beta * h), 1.0 / (2.0 * beta) - 1.0,
            gamma / beta - 1.0, h / 2.0 * (gamma / beta - 2.0), h * (1.0 - gamma), gamma * h)


class ModalState:
    """Modal displacement, velocity and acceleration as rows of one (3, n) array, plus the
    energy dissipated by damping so far [J]."""
    __slots__ = ("x", "dissipated")

    def __init__(self, x, dissipated=0.0):
        self.x = np.asarray(x, float)
        self.dissipated = float(dissipated)

    @classmethod
    def zeros(cls, n):
        return cls(np.zeros((3, n)))

    @property
    def eta(self):
        return self.x[0]

    @property
    def eta_d(self):
        return self.x[1]

    @property
    def eta_dd(self):
        return self.x[2]

    def copy(self):
        return ModalState(self.x.copy(), self.dissipated)


def solve_small(a, r):
    """Solve a 2×2 or 3×3 system a x = r on floats (closed form, a well conditioned)."""
    if len(r) == 3:
        return solve3(a, r)
    (a00, a01), (a10, a11) = a.tolist()
    r0, r1 = r.tolist()
    det = a00 * a11 - a01 * a10
    return np.array([(r0 * a11 - r1 * a01) / det, (a00 * r1 - a10 * r0) / det])


def solve3(a, r):
    """Solve the 3×3 system a x = r (Cramer's rule on floats; a is well conditioned here)."""
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a.tolist()
    r0, r1, r2 = r.tolist()
    c00, c01, c02 = a11 * a22 - a12 * a21, a12 * a20 - a10 * a22, a10 * a21 - a11 * a20
    det = a00 * c00 + a01 * c01 + a02 * c02
    x0 = (r0 * c00 + r1 * (a02 * a21 - a01 * a22) + r2 * (a01 * a12 - a02 * a11)) / det
    x1 = (r0 * c01 + r1 * (a00 * a22 - a02 * a20) + r2 * (a02 * a10 - a00 * a12)) / det
    x2 = (r0 * c02 + r1 * (a01 * a20 - a00 * a21) + r2 * (a00 * a11 - a01 * a10)) / det
    return np.array([x0, x1, x2])


class MovingMassNewmark:
    """Newmark-β (β = 1/4, γ = 1/2) on modal coordinates with a moving trolley mass.

    omega: natural frequencies [rad/s]; damping: modal damping diag(c) [1/s]; m_T [kg].
    Point shapes ``shapes`` are (9, n): rows Ñᵀ, Ñ'ᵀ, Ñ''ᵀ, each for u, v, w.
    """

    def __init__(self, omega, damping, m_T, g=GRAVITY):
        self.omega2 = np.asarray(omega, float) ** 2
        self.c = np.asarray(damping, float)
        self.damped = bool(self.c.any())
        self.m_T = float(m_T)
        self.g = float(g)
        self._cache = {}

    def load(self, f_c, xdd):
        """The trolley's load vector f [N] (global axes)."""
        m = self.m_T
        return np.array([f_c[0] - m * xdd, f_c[1] - m * self.g, f_c[2]], float)

    def static(self, shapes, f):
        """Static equilibrium η with K q = N f (pure stiffness, MODEL.md §2)."""
        return f @ shapes[0:3] / self.omega2

    def acceleration(self, state, shapes, xd, xdd, f):
        """η̈ from the equation of motion at the given state (Woodbury on I + m_T ÑÑᵀ)."""
        N, N1, N2 = shapes[0:3], shapes[3:6], shapes[6:9]
        m = self.m_T
        inertia = m * (2 * xd * (N1 @ state.eta_d) + xd * xd * (N2 @ state.eta) + xdd * (N1 @ state.eta))
        r = (f - inertia) @ N - self.c * state.eta_d - self.omega2 * state.eta
        return r - solve3(_I3 + m * (N @ N.T), m * (N @ r)) @ N

    def _coefficients(self, h):
        """Per-step constants for step h: (a, 1/diag(K̂0), [u1; u2] = A X, X_new = B [X; η_new])."""
        entry = self._cache.get(h)
        if entry is None:
            if len(self._cache) > 32:
                self._cache.clear()
            a = newmark_coefficients(h)
            a0, a1, a2, a3, a4, a5, a6, a7 = a
            d_inv = 1.0 / (self.omega2 + a0 + a1 * self.c)
            u = np.array([[a0, a2, a3], [a1, a4, a5]])
            update = np.array([[0.0, 0.0, 0.0, 1.0],
                               [-a7 * a0, 1.0 - a7 * a2, a6 - a7 * a3, a7 * a0],
                               [-a0, -a2, -a3, a0]])
            entry = (a, d_inv, u, update)
            self._cache[h] = entry
        return entry

    def step(self, state, h, shapes, xd, xdd, f, lagged_x=None):
        """Advance ``state`` by h [s]; shapes, xd [m/s], xdd [m/s²], f [N] taken at t + h.

        lagged_x = (a⁰_x, s'_u) of the previous step moves the trolley's inertia along the
        girder, m_T N_u (ẍ_T s'_u + a⁰_x), from the t + Δt matrices to the load, evaluated with
        the girder motion the trolley unit held over the step (see FrameModel.step). None
        keeps every moving-mass term in the matrices at t + Δt.
        """
        a, d_inv, u_coef, update = self._coefficients(h)
        m = self.m_T
        rows, rows1, rows2 = _ALL if lagged_x is None else _VW
        if lagged_x is not None:
            f = f.copy()
            f[0] -= m * (xdd * lagged_x[1] + lagged_x[0])
        N = shapes[rows]
        N1 = shapes[rows1]
        u = u_coef @ state.x                                   # rows u1, u2
        b = (f @ shapes[0:3] + (m * (N @ u[0]) + (2 * m * xd) * (N1 @ u[1])) @ N
             + u[0] + self.c * u[1])
        W = (m * a[0]) * N + (m * (2 * a[1] * xd + xdd)) * N1 + (m * xd * xd) * shapes[rows2]
        y = b * d_inv
        Z = N * d_inv
        eta_new = y - solve_small(_EYE[len(N)] + W @ Z.T, W @ y) @ Z
        x_new = update @ np.vstack((state.x, eta_new))
        dissipated = state.dissipated
        if self.damped:
            v_mid = 0.5 * (state.x[1] + x_new[1])
            dissipated += h * float(v_mid @ (self.c * v_mid))
        return ModalState(x_new, dissipated)

    def energy(self, state):
        """Strain plus kinetic energy of the bare frame ½η̇ᵀη̇ + ½ηᵀΩ²η [J]."""
        return 0.5 * float(state.eta_d @ state.eta_d + state.eta @ (self.omega2 * state.eta))
