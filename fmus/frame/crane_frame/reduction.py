"""The reduced frame: the first N modes plus a static (residual-flexibility) correction at the
trolley point (docs/model.md, "Reduced frame").

The modes left out respond quasi-statically to the trolley's load f: their displacement at a
point is F_res f with the residual flexibility F_res = K⁻¹ − Φ_N Ω_N⁻² Φ_Nᵀ. On girder element
e at ξ the point interpolation P(ξ) (rows N, N', N'' for u, v, w; 9 × 12) gives, with
R_e = F_res on the element's twelve DOFs,

    s_res = P₀ R_e P₀ᵀ f = G f,    s'_res = P₁ R_e P₀ᵀ f,    s''_res = P₂ R_e P₀ᵀ f,

and at the midpoint c_p (element c, ξ_c) u_res = P₀(ξ_c) F_res[c, e] P₀ᵀ f. Their strain energy
is ½ fᵀ G f. The truncated modes carry no inertia: the moving mass, the rates ṡ and a⁰ and the
support reactions come from the N modes alone.
"""
import numpy as np
import scipy.linalg
import scipy.sparse.linalg

from .assembly import FrameMatrices


def truncated_modes(matrices: FrameMatrices, count: int) -> tuple:
    """The ``count`` lowest natural frequencies ω [rad/s] and M-orthonormal mode shapes
    (n_free, count), from a sparse shift-invert eigensolver refined by a subspace iteration
    (no dense matrices of the mesh's size). The same
    mesh gives the same modes every time: a fixed start vector, and each shape's largest
    component positive."""
    n = matrices.K.shape[0]
    if not 0 < count < n - 1:
        raise ValueError(f"n_modes = {count} must be between 1 and {n - 2} for this mesh ({n} DOFs); 0 keeps all")
    start = np.random.default_rng(0).standard_normal(n)
    K, M = matrices.K.tocsc(), matrices.M.tocsc()
    _, phi = scipy.sparse.linalg.eigsh(K, k=count, M=M, sigma=0.0, which="LM", v0=start)
    # one subspace iteration with Rayleigh–Ritz: ARPACK leaves ω about 4e-12 off; this brings
    # the modes to round-off (the native frame's dense modes agree to 1e-14)
    x = scipy.sparse.linalg.splu(K).solve(M @ phi)
    k_r, m_r = x.T @ (M @ phi), x.T @ (M @ x)
    w2, q = scipy.linalg.eigh(0.5 * (k_r + k_r.T), 0.5 * (m_r + m_r.T))
    phi = x @ q
    phi *= np.sign(phi[np.argmax(np.abs(phi), axis=0), np.arange(count)])
    if w2[0] <= 0:
        raise ValueError(f"frame is not stable on its supports (smallest eigenvalue {w2[0]:.3g})")
    phi /= np.sqrt(np.einsum("ij,ij->j", phi, matrices.M @ phi))
    return np.sqrt(w2), phi


class ResidualFlexibility:
    """F_res on the girder, as per-element blocks for the trolley point and the midpoint.

    element_dofs: (elements, 12) free-DOF index of each girder element's DOFs (−1: fixed);
    poly: (elements, 4, 108) the point-interpolation coefficients (model._point_polynomial);
    midpoint: (element, ξ) of c_p. ``blocks`` (elements, 12, 12): R_e; ``midpoint_blocks``
    (elements, 4, 12): from element e's DOFs to the midpoint's u, v, w and v''.
    """

    def __init__(self, matrices, omega, phi, element_dofs, poly, midpoint):
        girder = np.unique(element_dofs[element_dofs >= 0])
        unit = np.zeros((matrices.K.shape[0], girder.size))
        unit[girder, np.arange(girder.size)] = 1.0
        static = scipy.sparse.linalg.splu(matrices.K.tocsc()).solve(unit)[girder]       # K⁻¹ on girder DOFs
        modal = phi[girder]
        residual = static - (modal / omega**2) @ modal.T
        residual = 0.5 * (residual + residual.T)
        local = np.searchsorted(girder, np.where(element_dofs >= 0, element_dofs, girder[0]))
        valid = element_dofs >= 0
        self._poly = poly
        n_el = len(element_dofs)
        self.blocks = np.zeros((n_el, 12, 12))
        for e in range(n_el):
            block = residual[np.ix_(local[e], local[e])]
            self.blocks[e] = block * np.outer(valid[e], valid[e])
        c, xi_c = midpoint
        p_c = self.interpolation(c, xi_c)
        self.midpoint_blocks = np.zeros((n_el, 4, 12))       # rows u, v, w, v'' at c_p against element e's DOFs
        for e in range(n_el):
            cross = residual[np.ix_(local[c], local[e])] * np.outer(valid[c], valid[e])
            self.midpoint_blocks[e] = np.vstack([p_c[0:3], p_c[7:8]]) @ cross

    def interpolation(self, e: int, xi: float) -> np.ndarray:
        """P(ξ) of element e: (9, 12), rows N, N', N'' (u, v, w) against its global DOFs."""
        return (np.array([1.0, xi, xi * xi, xi * xi * xi]) @ self._poly[e]).reshape(9, 12)

    def at(self, e: int, xi: float) -> tuple:
        """(the trolley point's (9, 3) response [s; s'; s''], the midpoint's (4, 3) [u, v, w, v''])
        to a load at element e, ξ: each maps the load f [N] to metres (and 1/m); G is the
        first three rows of the first."""
        p = self.interpolation(e, xi)
        return p @ (self.blocks[e] @ p[0:3].T), self.midpoint_blocks[e] @ p[0:3].T
