"""Beam element and assembly against beam theory (independent closed forms)."""
import numpy as np
import pytest
import scipy.sparse.linalg

from crane_frame import FrameModel, GantryGeometry, Section, assemble, beam_mesh, modes
from crane_frame.beam import local_matrices, shape_functions

SECTION = Section(A=1.51e-2, Iy=8.563e-5, Iz=2.517e-4, J=1.85e-6)


def static_tip(load, n=8, length=3.0):
    """Tip displacement (6 DOFs) of a cantilever under a tip load vector (Fx..Mz)."""
    mesh = beam_mesh(length, n, SECTION, supports="cantilever")
    mats = assemble(mesh)
    f = np.zeros(mesh.n_dof)
    f[6 * n:6 * n + 6] = load
    q = scipy.sparse.linalg.spsolve(mats.K.tocsc(), f[mats.free])
    full = np.zeros(mesh.n_dof)
    full[mats.free] = q
    return full[6 * n:6 * n + 6]


def test_cantilever_vertical_bending_matches_euler_bernoulli():
    P, L, E, I = 1e4, 3.0, SECTION.E, SECTION.Iz
    tip = static_tip([0, -P, 0, 0, 0, 0], length=L)
    # cubic Hermite elements are exact for a tip load: round-off only
    assert tip[1] == pytest.approx(-P * L**3 / (3 * E * I), rel=1e-9)
    assert tip[5] == pytest.approx(-P * L**2 / (2 * E * I), rel=1e-9)


def test_cantilever_lateral_bending_uses_iy_and_sign_of_theta_y():
    P, L, E, I = 1e4, 3.0, SECTION.E, SECTION.Iy
    tip = static_tip([0, 0, P, 0, 0, 0], length=L)
    assert tip[2] == pytest.approx(P * L**3 / (3 * E * I), rel=1e-9)
    # right-hand rule: +w deflection along +x rotates about −y
    assert tip[4] == pytest.approx(-P * L**2 / (2 * E * I), rel=1e-9)


def test_cantilever_torsion_and_axial():
    T, L = 2e3, 3.0
    tip = static_tip([5e5, 0, 0, T, 0, 0], length=L)
    assert tip[3] == pytest.approx(T * L / (SECTION.G * SECTION.J), rel=1e-9)
    assert tip[0] == pytest.approx(5e5 * L / (SECTION.E * SECTION.A), rel=1e-9)


def test_consistent_mass_is_the_integral_of_the_shape_functions():
    """M = ∫ ρA HᵀH dx + torsional ρ(Iy+Iz) ∫ N_θᵀN_θ dx, by 6-point Gauss quadrature."""
    L = 1.7
    _, m = local_matrices(np.array([L]), SECTION.E, SECTION.G, SECTION.A, SECTION.Iy,
                          SECTION.Iz, SECTION.J, SECTION.rho)
    x, w = np.polynomial.legendre.leggauss(6)
    xi, w = (x + 1) / 2, w / 2
    expected = np.zeros((12, 12))
    for xk, wk in zip(xi, w):
        h, _, _ = shape_functions(xk, L)
        expected += wk * L * SECTION.rho * SECTION.A * h.T @ h
        nt = np.zeros(12)
        nt[3], nt[9] = 1 - xk, xk
        expected += wk * L * SECTION.rho * (SECTION.Iy + SECTION.Iz) * np.outer(nt, nt)
    np.testing.assert_allclose(m[0], expected, rtol=1e-12, atol=1e-9 * np.abs(expected).max())


def test_shape_function_derivatives_are_consistent():
    L, xi, eps = 0.5, 0.37, 1e-6
    h, h1, h2 = shape_functions(xi, L)
    hp, h1p, _ = shape_functions(xi + eps, L)
    hm, h1m, _ = shape_functions(xi - eps, L)
    np.testing.assert_allclose(h1, (hp - hm) / (2 * eps * L), atol=1e-7)
    np.testing.assert_allclose(h2[1:], (h1p - h1m)[1:] / (2 * eps * L), atol=1e-5)


def test_simply_supported_girder_frequencies():
    """First three vertical bending frequencies n²π²√(EI/ρA)/L² on the default girder mesh."""
    L = 12.0
    mesh = beam_mesh(L, 24, SECTION, planar=True)
    omega, _ = modes(assemble(mesh), count=3)
    exact = (np.arange(1, 4) * np.pi / L) ** 2 * np.sqrt(SECTION.E * SECTION.Iz / (SECTION.rho * SECTION.A))
    np.testing.assert_allclose(omega, exact, rtol=5e-3)


def test_default_gantry_midpoint_deflection_between_clamped_and_pinned_bounds():
    model = FrameModel(GantryGeometry().mesh())
    P = (50 + 1200) * 9.81
    v = model.static_deflection(6.0, [0.0, -P, 0.0])[1]
    EI = SECTION.E * SECTION.Iz
    assert P * 12**3 / (192 * EI) < -v < P * 12**3 / (48 * EI)


@pytest.mark.parametrize("bad, message", [
    (dict(span=0.0), "span = 0.0"),
    (dict(n_girder=0), "n_girder = 0"),
    (dict(girder=Section(A=-1.0, Iy=1e-5, Iz=1e-5, J=1e-6)), "girder.A = -1.0"),
    (dict(leg=Section(A=1e-2, Iy=1e-5, Iz=1e-5, J=1e-6, E=0.0)), "leg.E = 0.0"),
])
def test_bad_geometry_is_refused_naming_the_value(bad, message):
    with pytest.raises(ValueError, match=message.replace(".", r"\.")):
        GantryGeometry(**bad).mesh()


def test_bending_moment_and_reactions_of_a_simply_supported_beam():
    """PL/4 at midspan, Pa/2 at a quarter span (load P at midspan), reactions P/2 each."""
    model = FrameModel(beam_mesh(12.0, 24, SECTION), m_T=0.0)
    state = model.static_state(6.0, [0.0, -1e4, 0.0])
    assert model.bending_moment(state, 6.0) == pytest.approx(1e4 * 12 / 4, rel=1e-9)
    assert model.bending_moment(state, 3.0) == pytest.approx(1e4 / 2 * 3, rel=1e-9)
    vertical = model.reactions(state)[np.isin(model.support_dofs % 6, [1])]
    np.testing.assert_allclose(vertical, [5e3, 5e3], rtol=1e-9)


def test_gantry_feet_carry_the_load_symmetrically():
    model = FrameModel(GantryGeometry().mesh())
    P = (50 + 1200) * 9.81
    forces = model.foot_forces(model.static_state(6.0, [0.0, -P, 0.0]))
    assert forces.shape == (4, 3)
    np.testing.assert_allclose(forces.sum(axis=0), [0.0, P, 0.0], atol=1e-6 * P)
    np.testing.assert_allclose(forces[:, 1], P / 4, rtol=1e-9)                 # trolley at midspan
    np.testing.assert_allclose(np.abs(forces[:, 0]), abs(forces[0, 0]), rtol=1e-9)


def test_step_moments_equal_the_general_bending_moment():
    model = FrameModel(GantryGeometry().mesh())
    state = model.static_state(4.3, [0.0, -1.2e4, 0.0])
    point = model.girder_point(state, 4.3, 0.0)
    at_cp, at_trolley = model.bending_moments(state, point, 4.3)
    assert at_cp == pytest.approx(model.bending_moment(state, 6.0), rel=1e-12)
    assert at_trolley == pytest.approx(model.bending_moment(state, 4.3), rel=1e-12) and at_trolley > 0
