"""Time integration of a modal structure carrying a moving trolley (docs/model.md, "Frame").

In the full M-orthonormal modal basis q = Φη (Φᵀ M Φ = I, Φᵀ K Φ = Ω², Φᵀ C Φ = diag(c))
the recurrence is the same as in physical coordinates, exactly, but the effective stiffness
is diagonal. The trolley rides the girder vertically and laterally, so its mass m_T moves with
the girder point in v and w (rows Ñ_vw of Ñ = Φᵀ N, primes d/dx_T):

    (I + m_T Ñ_vw Ñ_vwᵀ) η̈ + (diag(c) + 2 m_T ẋ Ñ_vw Ñ'_vwᵀ) η̇
        + (Ω² + m_T ẋ² Ñ_vw Ñ''_vwᵀ + m_T ẍ Ñ_vw Ñ'_vwᵀ) η = Ñ f,
    f = L − m_T g ŷ − K_L (Ñᵀη − s_L).

L is the load the trolley unit puts on the girder point (its along-girder inertia, drive and
buffer reactions included: the frame carries no trolley mass along x), K_L the stiffness of
that load against the girder displacement and s_L the displacement L was evaluated at.

The integrator is the generalized-α method (Chung & Hulbert 1993): the equation of motion is
balanced as (1 − α_m)[M η̈]ₙ₊₁ + α_m[M η̈]ₙ + (1 − α_f)[C η̇ + K η − F]ₙ₊₁ + α_f[…]ₙ = 0 with
Newmark's update (β, γ), all four from the spectral radius ρ∞ at infinite frequency, chosen per
mode: ρ∞ for the modes up to f_high, ρ∞,high above (the modal equations are uncoupled but for
the trolley's terms, so each mode may take its own). ρ∞ = 1 gives α_m = α_f = ½, β = ¼, γ = ½:
the paper's trapezoidal Newmark-β, the equation of motion enforced at t + Δt with the matrices
there. ρ∞ < 1 damps the modes the step does not resolve (ωΔt ≫ 1) and leaves the resolved
ones second-order accurate. The mass, moving-mass and K_L terms couple the modes through the
girder point: a rank-6 change of the diagonal effective matrix (the mass terms weighted by each
mode's 1 − α_m, the others by its 1 − α_f), solved with the Woodbury identity, so nothing is
refactored.
"""
from typing import Sequence

import numpy as np

GRAVITY = 9.81
_I3 = np.eye(3)
_RIDING = np.array([0.0, 1.0, 1.0])              # the trolley's mass moves with the girder in v, w


# the default spectral radii at infinite frequency: 1 is the paper's Newmark-β; 0.9 damps the
# modes a step does not resolve, 0.7 the modes above F_HIGH, which a stiff rope couples to a heavy
# payload at frequencies the paper's step does not resolve (docs/model.md)
RHO_INF = 0.9
RHO_INF_HIGH = 0.7
F_HIGH = 30.0           # Hz


def generalized_alpha(rho_inf: float | np.ndarray) -> tuple:
    """(α_m, α_f, β, γ) of the generalized-α method for spectral radius ρ∞ ∈ [0, 1] (or an
    array of them, elementwise)."""
    alpha_m = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0)
    alpha_f = rho_inf / (rho_inf + 1.0)
    gamma = 0.5 - alpha_m + alpha_f
    return alpha_m, alpha_f, 0.25 * (1.0 - alpha_m + alpha_f) ** 2, gamma


class ModalState:
    """Modal displacement, velocity and acceleration as rows of one (3, n) array; the
    generalized-α balance α_m[M η̈] + α_f[C η̇ + K η − F] carried to the next step (n); the
    energy dissipated by damping so far [J]. ``energy`` [J] and ``midpoint`` (u, v, w [m])
    are the state's frame energy and midpoint displacement when the step that made it
    computed them (the compiled step does), else None; ``address``: where x and then the
    balance lie in memory, one block, when the compiled step made them (else None); ``load``:
    (x [m], f [N]) the load the truncated modes of a reduced frame respond to (else None)."""
    __slots__ = ("x", "balance", "dissipated", "energy", "midpoint", "address", "load")

    def __init__(self, x, balance=None, dissipated=0.0):
        self.x = np.asarray(x, float)
        self.balance = np.zeros(self.x.shape[1]) if balance is None else np.asarray(balance, float)
        self.dissipated = float(dissipated)
        self.energy = self.midpoint = self.address = self.load = None

    @classmethod
    def zeros(cls, n: int) -> "ModalState":
        return cls(np.zeros((3, n)))

    @property
    def eta(self) -> np.ndarray:
        return self.x[0]

    @property
    def eta_d(self) -> np.ndarray:
        return self.x[1]

    @property
    def eta_dd(self) -> np.ndarray:
        return self.x[2]

    def copy(self) -> "ModalState":
        new = ModalState(self.x.copy(), self.balance.copy(), self.dissipated)
        new.energy, new.midpoint, new.load = self.energy, self.midpoint, self.load   # address: None, new arrays
        return new


def solve3(a: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Solve the 3×3 system a x = r (Cramer's rule on floats; a is well conditioned here)."""
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a.tolist()
    r0, r1, r2 = r.tolist()
    c00, c01, c02 = a11 * a22 - a12 * a21, a12 * a20 - a10 * a22, a10 * a21 - a11 * a20
    det = a00 * c00 + a01 * c01 + a02 * c02
    x0 = (r0 * c00 + r1 * (a02 * a21 - a01 * a22) + r2 * (a01 * a12 - a02 * a11)) / det
    x1 = (r0 * c01 + r1 * (a00 * a22 - a02 * a20) + r2 * (a02 * a10 - a00 * a12)) / det
    x2 = (r0 * c02 + r1 * (a01 * a20 - a00 * a21) + r2 * (a00 * a11 - a01 * a10)) / det
    return np.array([x0, x1, x2])


class MovingMassIntegrator:
    """Generalized-α (ρ∞; 1: Newmark-β with β = 1/4, γ = 1/2) on modal coordinates with a
    moving trolley mass.

    omega: natural frequencies [rad/s], ascending; damping: modal damping diag(c) [1/s]; m_T
    [kg]; rho_inf for the modes up to f_high [Hz], rho_inf_high above (``high``: the first of
    them). ``bands``: (α_m, α_f, β, γ) of the two bands, each a pair; ``alpha_m``, ``alpha_f``,
    ``beta``, ``gamma``: per mode (n). Point shapes ``shapes`` are (9, n): rows Ñᵀ, Ñ'ᵀ, Ñ''ᵀ,
    each for u, v, w.
    """

    def __init__(self, omega, damping, m_T, g=GRAVITY, rho_inf=RHO_INF, rho_inf_high=RHO_INF_HIGH, f_high=F_HIGH):
        for name, value in (("rho_inf", rho_inf), ("rho_inf_high", rho_inf_high)):
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} = {value!r} must be in [0, 1]")
        if not f_high >= 0:
            raise ValueError(f"f_high = {f_high!r} must be ≥ 0")
        omega = np.asarray(omega, float)
        self.omega2 = omega ** 2
        self.c = np.asarray(damping, float)
        self.damped = bool(self.c.any())
        self.m_T = float(m_T)
        self.g = float(g)
        self.high = int(np.searchsorted(omega, 2.0 * np.pi * f_high, side="right"))
        self.bands = generalized_alpha(np.array([rho_inf, rho_inf_high], float))
        band = (np.arange(omega.size) >= self.high).astype(int)
        self.alpha_m, self.alpha_f, self.beta, self.gamma = (p[band] for p in self.bands)
        self._diagonal = {}                       # step h → 1 / diag of the effective matrix

    def inverse_diagonal(self, h: float) -> np.ndarray:
        """1 / diag of the effective matrix for step h [s] (n), computed once per h."""
        d_inv = self._diagonal.get(h)
        if d_inv is None:
            if len(self._diagonal) > 32:
                self._diagonal.clear()
            d_inv = self._diagonal[h] = 1.0 / ((1.0 - self.alpha_m) + (1.0 - self.alpha_f) * (
                self.gamma * h * self.c + self.beta * h * h * self.omega2))
        return d_inv

    def load(self, load: Sequence[float]) -> np.ndarray:
        """The total load f = L − m_T g ŷ at the trolley point [N] (global axes)."""
        return np.array([load[0], load[1] - self.m_T * self.g, load[2]], float)

    def static(self, shapes: np.ndarray, f: np.ndarray) -> np.ndarray:
        """Static equilibrium η with K q = N f (pure stiffness)."""
        return f @ shapes[0:3] / self.omega2

    def _mass(self, shapes, a):
        """[M η̈] with the riding trolley: η̈ + Ñ_vwᵀ m_T Ñ_vw η̈."""
        N = shapes[0:3]
        return a + (self.m_T * _RIDING * (N @ a)) @ N

    def start(self, state: ModalState, shapes: np.ndarray, xd: float, xdd: float, f: np.ndarray) -> ModalState:
        """Complete ``state`` (η, η̇ set) with η̈ from the equation of motion and its balance."""
        N, N1, N2 = shapes[0:3], shapes[3:6], shapes[6:9]
        m = self.m_T * _RIDING
        inertia = m * (2 * xd * (N1 @ state.eta_d) + xd * xd * (N2 @ state.eta) + xdd * (N1 @ state.eta))
        r = (f - inertia) @ N - self.c * state.eta_d - self.omega2 * state.eta
        state.x[2] = r - solve3(_I3 + m[:, None] * (N @ N.T), m * (N @ r)) @ N
        state.balance = (self.alpha_m - self.alpha_f) * self._mass(shapes, state.eta_dd)   # [C η̇ + K η − F] = −[M η̈]
        return state

    def step(self, state: ModalState, h: float, shapes: np.ndarray, xd: float, xdd: float, f: np.ndarray,
             stiffness: np.ndarray | None = None, reference: np.ndarray | None = None) -> ModalState:
        """Advance ``state`` by h [s]; shapes, xd [m/s], xdd [m/s²], f [N] taken at t + h.

        ``stiffness`` K_L (3×3 [N/m]) and ``reference`` s_L (3 [m]): the load f holds at the
        girder displacement s_L and changes by −K_L (s − s_L) with the displacement s = Ñᵀη
        at t + h, which the step solves for (None: f is independent of the displacement).
        """
        am, af, beta, gamma = self.alpha_m, self.alpha_f, self.beta, self.gamma
        ca, cf = 1.0 - am, 1.0 - af
        N, N1, N2 = shapes[0:3], shapes[3:6], shapes[6:9]
        m = self.m_T * _RIDING
        eta, eta_d, eta_dd = state.x
        d = eta + h * eta_d + (h * h * (0.5 - beta)) * eta_dd          # predictors: η, η̇ without η̈ₙ₊₁
        v = eta_d + (h * (1.0 - gamma)) * eta_dd
        if stiffness is not None:
            f = f + stiffness @ reference
        # point values the low-rank terms act on: moving mass on v, w; K_L on u, v, w
        point = m * ((2 * xd) * (N1 @ v) + (xd * xd) * (N2 @ d) + xdd * (N1 @ d))
        if stiffness is not None:
            point = point + stiffness @ (N @ d)
        rhs = cf * ((f - point) @ N) - cf * (self.c * v + self.omega2 * d) - state.balance
        # the girder point's terms in η̈ₙ₊₁: μ = m N η̈ (inertia, weighted by 1 − α_m) and φ = W_f η̈
        # (moving mass and K_L through η̇ₙ₊₁ and ηₙ₊₁, weighted by 1 − α_f)
        W_f = (2 * xd * m)[:, None] * N1 * (gamma * h) + (m[:, None] * (xd * xd * N2 + xdd * N1)) * (beta * h * h)
        if stiffness is not None:
            W_f = W_f + (stiffness @ N) * (beta * h * h)
        d_inv = self.inverse_diagonal(h)
        y = rhs * d_inv
        V = np.vstack([m[:, None] * N, W_f])                     # (μ, φ) = V η̈
        Z = np.vstack([N * (ca * d_inv), N * (cf * d_inv)])       # η̈ = y − (μ, φ) Z
        a = y - np.linalg.solve(np.eye(6) + V @ Z.T, V @ y) @ Z
        x_new = np.array([d + (beta * h * h) * a, v + (gamma * h) * a, a])
        mass = self._mass(shapes, a)
        balance = am * mass - (af / cf) * (state.balance + ca * mass)
        dissipated = state.dissipated
        if self.damped:
            v_mid = 0.5 * (eta_d + x_new[1])
            dissipated += h * float(v_mid @ (self.c * v_mid))
        return ModalState(x_new, balance, dissipated)

    def energy(self, state: ModalState) -> float:
        """Strain plus kinetic energy of the bare frame ½η̇ᵀη̇ + ½ηᵀΩ²η [J]."""
        if state.energy is not None:
            return state.energy
        return 0.5 * float(state.eta_d @ state.eta_d + state.eta @ (self.omega2 * state.eta))
