"""The flexible crane framework: mesh → matrices → modes → trolley point → Newmark-β.

Trolley-point kinematics (docs/model.md, "Frame"), with s = Nᵀq the girder displacement at x_T:
    ṡ = Nᵀq̇ + ẋ_T N'ᵀq,   a⁰ = Nᵀq̈ + 2ẋ_T N'ᵀq̇ + ẋ_T² N''ᵀq,   s' = N'ᵀq.
"""
import ctypes
from bisect import bisect_right
from typing import Sequence
from dataclasses import dataclass

import numpy as np

from .assembly import assemble, modes, rayleigh
from .beam import shape_functions
from .kernel import CompiledStep
from .newmark import F_HIGH, GRAVITY, RHO_INF, RHO_INF_HIGH, ModalState, MovingMassIntegrator
from .reduction import ResidualFlexibility, truncated_modes

_I3, _ZERO3 = np.eye(3), np.zeros(3)

# girder stations whose displacement the frame reports (for drawing the girder's shape)
STATIONS = 5


@dataclass
class GirderPoint:
    """The girder point under the trolley: s, ṡ, a⁰, s' and the curvature s'' = N''ᵀq
    (each a 3-vector u, v, w, SI); crane_payload.GirderPoint is the same point without the
    curvature (the two packages are separate FMUs)."""
    s: np.ndarray
    sd: np.ndarray
    a0: np.ndarray
    slope: np.ndarray
    curvature: np.ndarray = None


class FrameModel:
    """Flexible frame of a mesh with a trolley of mass m_T riding on its girder.

    mesh: a ``Mesh`` whose girder runs along +x from x = 0 (e.g. ``GantryGeometry().mesh()``);
    zeta: Rayleigh damping ratio at the first two modes; ``rigid`` gives q ≡ 0; rho_inf: the
    integrator's spectral radius at infinite frequency (1: the paper's Newmark-β; see newmark.py)
    for the modes up to f_high [Hz], rho_inf_high for those above;
    library: the compiled step (kernel.c loaded, ``kernel.declare``d), None for numpy (the reference); n_modes:
    keep the lowest n_modes modes and correct the trolley point statically for the others
    (reduction.py; 0: every mode, no correction).
    """

    def __init__(self, mesh, m_T=50.0, zeta=0.0, rigid=False, g=GRAVITY, rho_inf=RHO_INF, library=None, n_modes=0,
                 rho_inf_high=RHO_INF_HIGH, f_high=F_HIGH):
        if not m_T >= 0 or not np.isfinite(m_T):
            raise ValueError(f"m_T = {m_T!r} must be ≥ 0")
        if not 0 <= zeta < 1:
            raise ValueError(f"zeta = {zeta!r} must be in [0, 1)")
        self.mesh = mesh
        self.rigid = bool(rigid)
        ends = mesh.nodes[[mesh.girder_nodes[0], mesh.girder_nodes[-1]], 0]
        if abs(ends[0]) > 1e-12 or not ends[1] > 0:
            raise ValueError(f"girder must run along +x from x = 0, found x = {ends.tolist()}")
        self.span = float(ends[1])
        self.matrices = assemble(self.mesh)
        self.omega, self.phi = truncated_modes(self.matrices, n_modes) if n_modes else modes(self.matrices)
        a, b = rayleigh(zeta, self.omega[0], self.omega[1])
        self.integrator = MovingMassIntegrator(self.omega, a + b * self.omega**2, m_T, g, rho_inf, rho_inf_high,
                                               f_high)
        index = self.matrices.reduced_index(self.mesh.n_dof)
        girder = self.mesh.girder_elements
        self._girder_x0 = self.mesh.nodes[self.mesh.elements[girder, 0], 0]
        self._girder_L = self.matrices.length[girder]
        self._girder_starts = self._girder_x0.tolist()
        padded = np.vstack([self.phi, np.zeros(self.n_modes)])     # row −1: fixed DOF, no motion
        girder_dofs = index[self.mesh.element_dofs()[girder]]
        self._girder_phi = padded[girder_dofs]
        self._girder_poly = np.stack([_point_polynomial(t, length).reshape(4, -1)
                                      for t, length in zip(self.matrices.T[girder], self._girder_L)])
        self.residual = None if not n_modes or self.rigid else ResidualFlexibility(
            self.matrices, self.omega, self.phi, girder_dofs, self._girder_poly, self._local(self.span / 2))
        self._cp_rows = self.point_rows(self.span / 2)
        self._station_rows = np.concatenate([self.point_rows(x) for x in self.station_positions()])
        self._cp_curvature = self.shapes(self.span / 2)[7]                         # v'' row at c_p
        # support reactions R = K_cf q + C_cf q̇ + M_cf q̈ on the fixed DOFs, in modal form
        self.support_dofs = self.matrices.fixed
        k_cf = self.matrices.K_cf @ self.phi
        m_cf = self.matrices.M_cf @ self.phi
        self._reactions = np.concatenate([k_cf, a * m_cf + b * k_cf, m_cf], axis=1)   # against [η; η̇; η̈]
        fixed_nodes, fixed_dof = np.divmod(self.support_dofs, 6)
        self._foot_force_index = np.array([i for node in np.unique(fixed_nodes) for d in range(3)
                                           for i in np.flatnonzero((fixed_nodes == node) & (fixed_dof == d))])
        self._girder_EIz = np.array([self.mesh.sections[self.mesh.section[e]].E *
                                     self.mesh.sections[self.mesh.section[e]].Iz for e in girder])
        self._cp_EIz = float(self._girder_EIz[self._element_at(self.span / 2)])
        self.compiled = None if library is None or self.rigid else CompiledStep(
            library, self._girder_phi, self._girder_poly, self._cp_rows, self.integrator, self.residual)

    @property
    def n_modes(self) -> int:
        return self.omega.size

    def _element_at(self, x):
        e = bisect_right(self._girder_starts, x) - 1
        return min(max(e, 0), len(self._girder_starts) - 1)

    def _local(self, x):
        """(girder element, ξ ∈ [0, 1]) of girder coordinate x (clamped)."""
        x = min(max(x, 0.0), self.span)
        e = self._element_at(x)
        return e, float((x - self._girder_x0[e]) / self._girder_L[e])

    def shapes(self, x: float) -> np.ndarray:
        """Modal point shapes (9, n): rows Ñᵀ, Ñ'ᵀ, Ñ''ᵀ (u, v, w) at girder coordinate x (clamped)."""
        e, xi = self._local(x)
        point = (np.array([1.0, xi, xi * xi, xi * xi * xi]) @ self._girder_poly[e]).reshape(9, 12)
        return point @ self._girder_phi[e]

    def point_rows(self, x: float) -> np.ndarray:
        """(3, n) rows mapping η to the girder displacement (u, v, w) at x."""
        return self.shapes(x)[0:3]

    def initial_state(self, x: float, xd: float, xdd: float, load: Sequence[float],
                      undeformed: bool = False) -> ModalState:
        """Static equilibrium under the trolley's load (default) or undeformed; q̇ = 0, q̈ from EOM.
        ``load``: the trolley unit's load on the girder point (global 3-vector [N], see ``step``)."""
        state = ModalState.zeros(self.n_modes)
        if self.rigid:
            return state
        shapes = self.shapes(x)
        f = self.integrator.load(load)
        if not undeformed:
            state.x[0] = self.integrator.static(shapes, f)
        state = self.integrator.start(state, shapes, xd, xdd, f)
        return self._with_residual(state, x, f)

    def _with_residual(self, state, x, f, response=None):
        """``state`` with the reduced frame's static load (x, f), energy and midpoint set;
        ``response``: ``residual.at`` for x when known."""
        if self.residual is None:
            return state
        point, midpoint = response or self.residual.at(*self._local(x))
        modal = self.integrator.energy(state) if state.energy is None else state.energy
        f = np.asarray(f, float)
        state.load = (x, f)
        state.energy = modal + 0.5 * float(f @ point[0:3] @ f)
        state.midpoint = (self._cp_rows @ state.eta if state.midpoint is None else state.midpoint) \
            + midpoint[0:3] @ f
        return state

    def _static_split(self, f, stiffness, reference, g):
        """(load, stiffness, reference) for the retained modes of the reduced frame, G the
        static flexibility at the trolley point: with s = Ñᵀη + G f_total and
        f_total = f + K_L (s_L − s), the modes see f_total = (I − K' G)(f + K_L s_L) − K' Ñᵀη,
        K' = K_L (I + G K_L)⁻¹."""
        if stiffness is None:
            return f, None, None
        f0 = f + stiffness @ reference
        k_eff = stiffness @ np.linalg.inv(_I3 + g @ stiffness)
        return f0 - k_eff @ (g @ f0), k_eff, _ZERO3

    def step(self, state: ModalState, h: float, x: float, xd: float, xdd: float, load: Sequence[float],
             stiffness: np.ndarray | None = None, reference: np.ndarray | None = None) -> tuple:
        """Advance by h [s] with the trolley at x [m], speed xd, acceleration xdd along the girder.

        ``load``: what the trolley unit puts on the girder point, global (x, y, z) [N], apart
        from the trolley's weight and its vertical and lateral inertia, which the frame adds.
        ``stiffness`` (3×3 [N/m]) and ``reference`` (3 [m]): the load holds at the girder
        displacement ``reference`` and changes by −stiffness·(s − reference) with the girder
        displacement s at t + h (an elastic cable to a payload the step does not move).
        Returns the new state and the trolley point at x.
        """
        if self.rigid:
            return state, self.girder_point(state, x, xd)
        e, xi = self._local(x)
        f = (load[0], load[1] - self.integrator.m_T * self.integrator.g, load[2])
        if self.compiled is not None:                  # the same arithmetic, the reduction included
            x_new, balance, p, address = self.compiled.step(state, e, xi, h, xd, xdd, f, stiffness, reference)
            new = ModalState(x_new, balance, state.dissipated + float(p[15]))
            new.energy, new.midpoint, new.address = float(p[16]), p[17:20], address
            if self.residual is not None:
                new.load = (x, p[20:23])
            return new, GirderPoint(p[0:3], p[3:6], p[6:9], p[9:12], p[12:15])
        if self.residual is not None:
            response = self.residual.at(e, xi)
            f, stiffness, reference = self._static_split(np.array(f), stiffness, reference, response[0][0:3])
        shapes = self.shapes(x)
        new = self.integrator.step(state, h, shapes, xd, xdd, np.asarray(f, float), stiffness, reference)
        point = self._point(new, shapes, xd)
        if self.residual is None:
            return new, point
        f_total = f - (0.0 if stiffness is None else stiffness @ point.s)
        return self._with_residual(new, x, f_total, response), self._corrected(point, x, f_total, response)

    def _corrected(self, point, x, f, response=None):
        """The trolley point with the static response of the truncated modes to f added."""
        response = (response or self.residual.at(*self._local(x)))[0] @ f
        return GirderPoint(point.s + response[0:3], point.sd, point.a0, point.slope + response[3:6],
                            point.curvature + response[6:9])

    def girder_point(self, state: ModalState, x: float, xd: float) -> GirderPoint:
        """s, ṡ, a⁰, s' at girder coordinate x for trolley speed xd."""
        if self.rigid:
            z = np.zeros(3)
            return GirderPoint(z, z.copy(), z.copy(), z.copy(), z.copy())
        point = self._point(state, self.shapes(x), xd)
        return point if state.load is None else self._corrected(point, *state.load)

    @staticmethod
    def _point(state, shapes, xd):
        g = (shapes @ state.x.T).tolist()      # (9, 3): [N; N'; N''] against [η, η̇, η̈]
        s = [g[i][0] for i in range(3)]
        slope = [g[i + 3][0] for i in range(3)]
        sd = [g[i][1] + xd * slope[i] for i in range(3)]
        a0 = [g[i][2] + 2 * xd * g[i + 3][1] + xd * xd * g[i + 6][0] for i in range(3)]
        return GirderPoint(s=np.array(s), sd=np.array(sd), a0=np.array(a0), slope=np.array(slope),
                            curvature=np.array([g[i + 6][0] for i in range(3)]))

    def reactions(self, state: ModalState) -> np.ndarray:
        """Forces and moments of the supports on the frame at their fixed DOFs [N, N m]:
        R = K_cf q + C_cf q̇ + M_cf q̈ (the trolley's load acts on the girder only)."""
        if self.rigid:
            return np.zeros(self.support_dofs.size)
        return self._reactions @ state.x.reshape(-1)

    def foot_forces(self, state: ModalState) -> np.ndarray:
        """(feet, 3) forces of the supports on the frame (x, y, z) [N], feet in mesh order."""
        return self.reactions(state)[self._foot_force_index].reshape(-1, 3)

    def bending_moment(self, state: ModalState, x: float) -> float:
        """Girder bending moment in its vertical plane, M = E I_z d²v/dx² [N m] at girder
        coordinate x: positive in sagging (concave up, as under a downward load)."""
        if self.rigid:
            return 0.0
        x = min(max(x, 0.0), self.span)
        return float(self._girder_EIz[self._element_at(x)] * (self.shapes(x)[7] @ state.eta))

    def station_positions(self) -> np.ndarray:
        """The girder stations x = k L_b / (STATIONS − 1), k = 0 … STATIONS − 1 [m]: both girder
        ends (the legs' tops), the quarter points and the midpoint."""
        return np.linspace(0.0, self.span, STATIONS)

    def stations(self, state: ModalState) -> np.ndarray:
        """(STATIONS, 3) girder displacement (u, v, w) [m] at the stations, from the modes (the
        reduced frame's static correction, which s and c_p carry, is left out); zero when rigid."""
        if self.rigid:
            return np.zeros((STATIONS, 3))
        return (self._station_rows @ state.eta).reshape(STATIONS, 3)

    def bending_moments(self, state: ModalState, point: GirderPoint, x: float) -> tuple:
        """(M at c_p, M under the trolley) [N m] from the step's trolley point (no shape evaluation)."""
        if self.rigid:
            return 0.0, 0.0
        x = min(max(x, 0.0), self.span)
        cp_curvature = float(self._cp_curvature @ state.eta)
        if state.load is not None:
            cp_curvature += float(self.residual.at(*self._local(state.load[0]))[1][3] @ state.load[1])
        return (self._cp_EIz * cp_curvature, float(self._girder_EIz[self._element_at(x)] * point.curvature[1]))

    def midpoint(self, state: ModalState) -> np.ndarray:
        """Displacement (u, v, w) of the girder midpoint c_p [m]."""
        return self._cp_rows @ state.eta if state.midpoint is None else state.midpoint

    def energy(self, state: ModalState) -> float:
        """½q̇ᵀMq̇ + ½qᵀKq [J] (0 when rigid)."""
        return 0.0 if self.rigid else self.integrator.energy(state)

    def mode_shapes(self, count: int = 10) -> np.ndarray:
        """(count, nodes, 6) M-orthonormal mode shapes at the mesh's nodes (u, v, w, θx, θy, θz)."""
        shapes = np.zeros((count, self.mesh.n_dof))
        shapes[:, self.matrices.free] = self.phi[:, :count].T
        return shapes.reshape(count, -1, 6)

    def frequencies_hz(self, count: int = 10) -> np.ndarray:
        return self.omega[:count] / (2 * np.pi)

    def static_state(self, x: float, load: Sequence[float]) -> ModalState:
        """Static equilibrium under a point load (global 3-vector [N]) at girder coordinate x."""
        state = ModalState.zeros(self.n_modes)
        f = np.asarray(load, float)
        state.x[0] = self.integrator.static(self.shapes(x), f)
        return self._with_residual(state, x, f)

    def static_deflection(self, x: float, load: Sequence[float]) -> np.ndarray:
        """Static girder displacement at x under a point load (global 3-vector [N]) at x."""
        return self.girder_point(self.static_state(x, load), x, 0.0).s


def riding_load(k_yy: float, k_yz: float, k_zz: float, s_v: float, s_w: float) -> tuple:
    """(3×3 stiffness [N/m], 3 reference [m]) of ``FrameModel.step`` from the load's stiffness
    against the girder's vertical and lateral displacement and the (v, w) it holds at (along x
    the load does not depend on the girder's displacement)."""
    return (np.array([[0.0, 0.0, 0.0], [0.0, k_yy, k_yz], [0.0, k_yz, k_zz]]), np.array([0.0, s_v, s_w]))


def prediction_weight(values_time: float, next_time: float, end: float) -> float:
    """How far [0: the values as given, 1: the prediction] the trolley unit's values for the
    time ``end`` [s] lie towards its next_ values: 0 if the values hold for ``end`` (or nothing
    is predicted), else linear in time from values_time to next_time, as flexible_frame.c does."""
    tolerance = 1e-9 * max(1.0, abs(end))
    if next_time <= values_time + tolerance or abs(end - values_time) <= tolerance:
        return 0.0
    return (end - values_time) / (next_time - values_time)


def end_values(now: tuple, timed: list, end: float) -> tuple:
    """The trolley unit's values ``now`` for the time ``end`` [s]: as given if they hold for it,
    else taken linearly in time from them (at values_time) and its next_ values (at next_time,
    later), as flexible_frame.c does. ``timed`` = [values_time, next_time, next_ values]."""
    w = prediction_weight(timed[0], timed[1], end)
    return now if w == 0.0 else tuple(a + w * (b - a) for a, b in zip(now, timed[2:]))


def start_followed(load: tuple, weight: float, sensitivity: Sequence[float], start: Sequence[float],
                   reference: Sequence[float]) -> tuple:
    """``load`` (x, y, z) [N] with the weighted part of the trolley unit's prediction moved onto
    the girder point at the step's start: (y, z) change by −weight (Ks Δs + Cs Δṡ), ``sensitivity``
    = (Ks_yy, Ks_yz, Ks_zz [N/m], Cs_yy, Cs_yz, Cs_zz [N s/m]), Δ = ``start`` − ``reference``,
    each (s_v, s_w [m], ṡ_v, ṡ_w [m/s]): the frame's girder point at the step's start and the one
    the prediction started from (s_ref, sd_ref). The prediction then follows the girder the
    payload will follow, not the one it predicted a step earlier (Jacobi: docs/model.md §4)."""
    if weight == 0.0:
        return load
    ks_yy, ks_yz, ks_zz, cs_yy, cs_yz, cs_zz = sensitivity
    dv, dw, dvd, dwd = (a - b for a, b in zip(start, reference))
    return (load[0], load[1] - weight * (ks_yy * dv + ks_yz * dw + cs_yy * dvd + cs_yz * dwd),
            load[2] - weight * (ks_yz * dv + ks_zz * dw + cs_yz * dvd + cs_zz * dwd))


def _point_polynomial(t, length):
    """Coefficients P_k (4, 9, 12) with [Nᵀ; N'ᵀ; N''ᵀ](ξ) = Σ ξ^k P_k in global axes.

    The element's point interpolation Λᵀ H(ξ) T is a cubic in ξ: it is sampled at four
    points and the Vandermonde system solved, so the shape functions stay the one source.
    """
    lam = t[:3, :3]
    samples = np.array([0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0])
    values = np.stack([np.concatenate([lam.T @ hk @ t for hk in shape_functions(xi, length)])
                       for xi in samples])                                  # (4, 9, 12)
    vandermonde = samples[:, None] ** np.arange(4)
    return np.linalg.solve(vandermonde, values.reshape(4, -1)).reshape(4, 9, 12)


def frame_from_parameters(v: dict, library: ctypes.PyDLL | None = None) -> "FrameModel":
    """FrameModel from the FlexibleFrame FMU's parameter values (a dict keyed by FMU names);
    ``library``: the compiled step (None: numpy)."""
    from .mesh import GantryGeometry, Section
    material = dict(E=v["E"], G=v["G"], rho=v["rho"])
    geometry = GantryGeometry(
        span=v["L_b"], height=v["H_F"], base=v["base"], n_girder=v["n_girder"], n_leg=v["n_leg"],
        girder=Section(A=v["girder_A"], Iy=v["girder_Iy"], Iz=v["girder_Iz"], J=v["girder_J"], **material),
        leg=Section(A=v["leg_A"], Iy=v["leg_Iy"], Iz=v["leg_Iz"], J=v["leg_J"], **material),
        clamped_feet=v["clamped_feet"])
    return FrameModel(geometry.mesh(), m_T=v["m_T"], zeta=v["zeta"], rigid=v["rigid"], rho_inf=v["rho_inf"],
                      library=library, n_modes=v["n_modes"], rho_inf_high=v["rho_inf_high"], f_high=v["f_high"])
