"""3D Euler–Bernoulli space-frame element (12 DOF), vectorised over elements.

DOF order per node: u, v, w, θx, θy, θz (local or global axes). Local axes follow
OpenSees' elasticBeamColumn: x along the element, y = vecxz × x, z = x × y; ``Iz`` is the
second moment for bending in the local x–y plane (v, θz), ``Iy`` for the x–z plane (w, θy).
Consistent mass includes the torsional inertia ρ(Iy + Iz) (docs/model.md §2), no rotary inertia
of bending.
"""
import numpy as np


def local_axes(xi: np.ndarray, xj: np.ndarray, vecxz: np.ndarray) -> tuple:
    """Rotation matrices Λ (n, 3, 3), rows = local x, y, z in global coordinates.

    xi, xj: (n, 3) end coordinates [m]; vecxz: (n, 3) a vector in the local x–z plane.
    Returns (Λ, L) with L the element lengths [m].
    """
    d = np.asarray(xj, float) - np.asarray(xi, float)
    length = np.linalg.norm(d, axis=1)
    ex = d / length[:, None]
    ey = np.cross(np.asarray(vecxz, float), ex)
    ny = np.linalg.norm(ey, axis=1)
    if np.any(ny < 1e-9):
        bad = int(np.argmax(ny < 1e-9))
        raise ValueError(f"element {bad}: vecxz is parallel to the element axis")
    ey /= ny[:, None]
    ez = np.cross(ex, ey)
    return np.stack([ex, ey, ez], axis=1), length


def transformation(lam: np.ndarray) -> np.ndarray:
    """12×12 transformation T (n, 12, 12) with d_local = T d_global."""
    n = lam.shape[0]
    t = np.zeros((n, 12, 12))
    for k in range(4):
        t[:, 3 * k:3 * k + 3, 3 * k:3 * k + 3] = lam
    return t


def _bending_blocks(length):
    """Hermite bending stiffness (×EI/L³) and mass (×ρAL/420) blocks for (v, θz) pairs."""
    L = length[:, None, None]
    ones = np.ones_like(L)
    k = np.concatenate([
        np.concatenate([12 * ones, 6 * L, -12 * ones, 6 * L], axis=2),
        np.concatenate([6 * L, 4 * L**2, -6 * L, 2 * L**2], axis=2),
        np.concatenate([-12 * ones, -6 * L, 12 * ones, -6 * L], axis=2),
        np.concatenate([6 * L, 2 * L**2, -6 * L, 4 * L**2], axis=2)], axis=1)
    m = np.concatenate([
        np.concatenate([156 * ones, 22 * L, 54 * ones, -13 * L], axis=2),
        np.concatenate([22 * L, 4 * L**2, 13 * L, -3 * L**2], axis=2),
        np.concatenate([54 * ones, 13 * L, 156 * ones, -22 * L], axis=2),
        np.concatenate([-13 * L, -3 * L**2, -22 * L, 4 * L**2], axis=2)], axis=1)
    return k, m


# Index sets of the local 12-vector.
_AXIAL = [0, 6]
_TORSION = [3, 9]
_XY = [1, 5, 7, 11]    # v1, θz1, v2, θz2
_XZ = [2, 4, 8, 10]    # w1, θy1, w2, θy2
_XZ_SIGN = np.array([1.0, -1.0, 1.0, -1.0])   # θy = −dw/dx flips the coupling terms


def local_matrices(length: np.ndarray, E: np.ndarray, G: np.ndarray, A: np.ndarray, Iy: np.ndarray,
                   Iz: np.ndarray, J: np.ndarray, rho: np.ndarray) -> tuple:
    """Local stiffness and consistent mass (n, 12, 12) of n elements (SI units)."""
    length = np.asarray(length, float)
    n = length.size
    E, G, A, Iy, Iz, J, rho = (np.broadcast_to(np.asarray(v, float), (n,)) for v in (E, G, A, Iy, Iz, J, rho))
    kb, mb = _bending_blocks(length)
    k = np.zeros((n, 12, 12))
    m = np.zeros((n, 12, 12))
    bar = np.array([[1.0, -1.0], [-1.0, 1.0]])
    lump = np.array([[2.0, 1.0], [1.0, 2.0]]) / 6.0
    ix = np.ix_(range(n), _AXIAL, _AXIAL)
    k[ix] = (E * A / length)[:, None, None] * bar
    m[ix] = (rho * A * length)[:, None, None] * lump
    it = np.ix_(range(n), _TORSION, _TORSION)
    k[it] = (G * J / length)[:, None, None] * bar
    m[it] = (rho * (Iy + Iz) * length)[:, None, None] * lump
    s = np.outer(_XZ_SIGN, _XZ_SIGN)
    k[np.ix_(range(n), _XY, _XY)] = (E * Iz / length**3)[:, None, None] * kb
    k[np.ix_(range(n), _XZ, _XZ)] = (E * Iy / length**3)[:, None, None] * kb * s
    mass_scale = (rho * A * length / 420.0)[:, None, None]
    m[np.ix_(range(n), _XY, _XY)] = mass_scale * mb
    m[np.ix_(range(n), _XZ, _XZ)] = mass_scale * mb * s
    return k, m


def shape_functions(xi: float, length: float) -> tuple:
    """Displacement interpolation at ξ ∈ [0, 1] and its x-derivatives, local axes.

    Returns H, H1, H2, each (3, 12): local displacement (u, v, w) = H d_local,
    H1 = dH/dx, H2 = d²H/dx² (x along the element, [1/m], [1/m²]).
    """
    L = length
    h = np.zeros((3, 3, 12))
    # Hermite cubics N1..N4 and their ξ-derivatives
    n = [1 - 3 * xi**2 + 2 * xi**3, L * (xi - 2 * xi**2 + xi**3), 3 * xi**2 - 2 * xi**3, L * (-xi**2 + xi**3)]
    d1 = [(-6 * xi + 6 * xi**2) / L, 1 - 4 * xi + 3 * xi**2, (6 * xi - 6 * xi**2) / L, -2 * xi + 3 * xi**2]
    d2 = [(-6 + 12 * xi) / L**2, (-4 + 6 * xi) / L, (6 - 12 * xi) / L**2, (-2 + 6 * xi) / L]
    h[0, 0, 0], h[0, 0, 6] = 1 - xi, xi
    h[1, 0, 0], h[1, 0, 6] = -1 / L, 1 / L
    for order, vals in enumerate((n, d1, d2)):
        h[order, 1, _XY] = vals
        h[order, 2, _XZ] = np.asarray(vals) * _XZ_SIGN
    return h[0], h[1], h[2]
