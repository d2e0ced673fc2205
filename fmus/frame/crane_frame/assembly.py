"""Global assembly, supports, eigen-analysis and Rayleigh damping of a space frame."""
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse

from .beam import local_axes, local_matrices, transformation
from .mesh import Mesh


@dataclass
class FrameMatrices:
    """Global mass and stiffness on the free DOFs (supports removed), sparse CSR.

    free: global DOF index of each free DOF; T: (e, 12, 12) element transformations;
    length: (e,) element lengths [m]; fixed: global index of each supported DOF, with
    K_cf, M_cf the rows of those DOFs against the free ones (for support reactions).
    """
    M: scipy.sparse.csr_matrix
    K: scipy.sparse.csr_matrix
    free: np.ndarray
    T: np.ndarray
    length: np.ndarray
    fixed: np.ndarray = None
    K_cf: scipy.sparse.csr_matrix = None
    M_cf: scipy.sparse.csr_matrix = None

    def reduced_index(self, n_dof: int) -> np.ndarray:
        """Map global DOF → free DOF index (−1 where fixed)."""
        index = -np.ones(n_dof, int)
        index[self.free] = np.arange(self.free.size)
        return index


def assemble(mesh: Mesh) -> FrameMatrices:
    """Assemble M and K of ``mesh`` (vectorised over elements) and remove the supports."""
    xi, xj = mesh.nodes[mesh.elements[:, 0]], mesh.nodes[mesh.elements[:, 1]]
    lam, length = local_axes(xi, xj, mesh.vecxz)
    props = np.array([[getattr(mesh.sections[s], k) for k in ("E", "G", "A", "Iy", "Iz", "J", "rho")]
                      for s in mesh.section])
    k_loc, m_loc = local_matrices(length, *props.T)
    t = transformation(lam)
    k_glob = np.einsum("eji,ejk,ekl->eil", t, k_loc, t)
    m_glob = np.einsum("eji,ejk,ekl->eil", t, m_loc, t)
    dofs = mesh.element_dofs()
    rows = np.repeat(dofs, 12, axis=1).ravel()
    cols = np.tile(dofs, (1, 12)).ravel()
    shape = (mesh.n_dof, mesh.n_dof)
    K = scipy.sparse.coo_matrix((k_glob.ravel(), (rows, cols)), shape=shape).tocsr()
    M = scipy.sparse.coo_matrix((m_glob.ravel(), (rows, cols)), shape=shape).tocsr()
    free = np.flatnonzero(~mesh.fixed.ravel())
    fixed = np.flatnonzero(mesh.fixed.ravel())
    return FrameMatrices(M=M[free][:, free], K=K[free][:, free], free=free, T=t, length=length, fixed=fixed,
                         K_cf=K[fixed][:, free], M_cf=M[fixed][:, free])


def modes(matrices: FrameMatrices, count: int | None = None) -> tuple:
    """Natural frequencies ω [rad/s] (ascending) and M-orthonormal mode shapes (n_free, count).

    Dense, and solved as the inverse problem M φ = μ K φ with μ = 1/ω² (Cholesky of K): a
    dense solver's eigenvalue errors are of the order ε times the largest eigenvalue, so the
    low frequencies, which carry the response, come out to full relative accuracy this way
    (K φ = ω² M φ directly gives them only to about ε ω_max²/ω² ≈ 1e-8). The full modal basis
    of the integrator when ``count`` is None.
    """
    K, M = matrices.K.toarray(), matrices.M.toarray()
    try:
        mu, phi = scipy.linalg.eigh(M, K)              # ascending μ: descending ω², φᵀ K φ = 1
    except np.linalg.LinAlgError:
        raise ValueError("frame is not stable on its supports (its stiffness matrix is not positive definite)") \
            from None
    mu, phi = mu[::-1], phi[:, ::-1]
    if count is not None:
        mu, phi = mu[:count], phi[:, :count]
    if not mu[-1] > 0:
        raise ValueError(f"frame is not stable on its supports (smallest eigenvalue {mu[-1]:.3g} of M φ = μ K φ)")
    return np.sqrt(1.0 / mu), phi / np.sqrt(mu)


def rayleigh(zeta: float, omega1: float, omega2: float) -> tuple:
    """Rayleigh coefficients (a, b) with C = a M + b K, paper Eq. 16: ζ at ω1 and ω2."""
    factor = 2.0 * zeta / (omega1 + omega2)
    return factor * omega1 * omega2, factor
