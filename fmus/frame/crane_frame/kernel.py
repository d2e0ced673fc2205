"""The frame's step compiled from kernel.c (built into the FMU by ``gantry-cosim build-fmus``;
the FMU finds and loads it), called through ctypes; numpy (newmark.py) is the reference and the
fallback when there is no library. Both give the same results to round-off (docs/performance.md)."""
import ctypes
from pathlib import Path
from typing import Sequence

import numpy as np

from .newmark import ModalState

SOURCE = Path(__file__).with_name("kernel.c")
_POINTER = ctypes.c_void_p


def declare(library: ctypes.PyDLL) -> ctypes.PyDLL:
    """``library`` (kernel.c compiled, loaded as a PyDLL: it holds the GIL, so instances that
    share a model cannot race on its buffers) with its function's signature declared."""
    library.frame_step.restype = ctypes.c_int
    library.frame_step.argtypes = [ctypes.c_int] + [_POINTER] * 18
    return library


class CompiledStep:
    """FrameModel.step's arithmetic for one model. ``step`` returns views of one new block:
    x_new (3, n), balance_new (n) and point (24): s, ṡ, a⁰, s', s'' (3 each), the energy
    dissipated over the step, the new state's energy, the midpoint displacement (3) and, for a
    reduced frame (``residual``, a ResidualFlexibility), the total load (3) and the midpoint
    curvature of the truncated modes' response."""

    def __init__(self, library: ctypes.PyDLL, girder_phi: np.ndarray, girder_poly: np.ndarray, midpoint_rows,
                 integrator, residual=None):
        self._call = library.frame_step
        self.n = girder_phi.shape[2]
        self._phi = np.ascontiguousarray(girder_phi.transpose(0, 2, 1))      # (elements, n, 12)
        self._poly = np.ascontiguousarray(girder_poly.reshape(len(girder_poly), -1))
        self._cp = np.ascontiguousarray(midpoint_rows)
        self._integrator = integrator
        i = integrator
        self._coef = np.array([i.m_T, *(p[0] for p in i.bands), *(p[1] for p in i.bands), float(i.damped),
                               0.0, 0.0, 0.0, 0.0, float(i.high)])
        self._f, self._K, self._ref = np.zeros(3), np.zeros((3, 3)), np.zeros(3)
        self._by_step = {}                 # h → (d_inv (n), M_e (elements, 2, 12, 12), their addresses)
        self._block = ctypes.c_double * (4 * self.n + 24)     # a new state: η, η̇, η̈, balance, point
        self._residual = None if residual is None else (np.ascontiguousarray(residual.blocks),
                                                         np.ascontiguousarray(residual.midpoint_blocks))
        self._residual_address = (None, None) if residual is None else tuple(a.ctypes.data for a in self._residual)
        self._strides = (self._phi[0].nbytes, self._poly[0].nbytes, 288 * 8, 144 * 8)
        self._address = tuple(a.ctypes.data for a in (self._phi, self._poly, self._cp, self._coef, self._f, self._K,
                                                       self._ref, integrator.omega2, integrator.c))

    def _step_matrices(self, h):
        """(d_inv, M_e, their addresses) for step h, computed once per h: M_e per element and band
        (the modes below and from ``integrator.high``), Φ_e diag(d_inv) Φ_eᵀ over the band's modes."""
        known = self._by_step.get(h)
        if known is None:
            if len(self._by_step) > 32:
                self._by_step.clear()
            i = self._integrator
            d_inv = np.ascontiguousarray(i.inverse_diagonal(h))
            bands = (slice(0, i.high), slice(i.high, None))
            m_e = np.ascontiguousarray(np.stack([np.einsum("enk,n,enl->ekl", self._phi[:, b], d_inv[b], self._phi[:, b])
                                                 for b in bands], axis=1))
            known = self._by_step[h] = (d_inv, m_e, d_inv.ctypes.data, m_e.ctypes.data)
        return known

    def step(self, state: ModalState, e: int, xi: float, h: float, xd: float, xdd: float, f: Sequence[float],
             stiffness: np.ndarray | None, reference: np.ndarray | None) -> tuple:
        """(x_new, balance_new, point, the block they are views of, its address) after ``state``
        (a ModalState) with the trolley in girder element e at ξ."""
        _, _, d_inv, m_e = self._step_matrices(h)
        coef = self._coef
        coef[10], coef[11], coef[12], coef[13] = xi, h, xd, xdd
        self._f[:] = f
        if stiffness is not None:
            self._K[:] = stiffness
            self._ref[:] = reference
        x_address = state.address
        if x_address is None:                  # a state the numpy path made: copied into one block
            block = np.concatenate([state.x.ravel(), state.balance])
            x_address = block.ctypes.data
        n = self.n
        out = self._block()
        address = ctypes.addressof(out)
        phi, poly, cp, coef_, f_, K, ref, omega2, c = self._address
        s_phi, s_poly, s_m, s_r = self._strides
        r, rm = self._residual_address
        if r is not None:
            r, rm = r + e * s_r, rm + e * 48 * 8
        status = self._call(n, phi + e * s_phi, poly + e * s_poly, m_e + e * s_m, cp, r, rm, coef_, f_,
                            K if stiffness is not None else None, ref, omega2, c, d_inv, x_address,
                            x_address + 24 * n, address, address + 24 * n, address + 32 * n)
        if status:
            raise FloatingPointError("singular 6×6 system in the frame step")
        values = np.frombuffer(out)
        return values[:3 * n].reshape(3, n), values[3 * n:4 * n], values[4 * n:], address
