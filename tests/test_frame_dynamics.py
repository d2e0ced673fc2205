"""Frame dynamics: moving load series, energy, a dense Newmark oracle, trolley kinematics."""
import numpy as np
import pytest

from crane_frame import FrameModel, GantryGeometry, Section, assemble, beam_mesh, newmark_coefficients
from crane_frame.beam import shape_functions

SECTION = Section(A=1.51e-2, Iy=8.563e-5, Iz=2.517e-4, J=1.85e-6)


def fryba_midspan(t, P, c, L, terms=61):
    """Midspan deflection of a simply supported beam under a force −P moving at speed c
    (Frýba, Vibration of Solids and Structures under Moving Loads, undamped, 0 ≤ t ≤ L/c)."""
    mu, EI = SECTION.rho * SECTION.A, SECTION.E * SECTION.Iz
    v = np.zeros_like(t)
    for j in range(1, terms + 1):
        w = (j * np.pi / L) ** 2 * np.sqrt(EI / mu)
        W = j * np.pi * c / L
        v += (2 * P / (mu * L)) / (w**2 - W**2) * np.sin(j * np.pi / 2) * (np.sin(W * t) - W / w * np.sin(w * t))
    return -v


def test_moving_force_on_simply_supported_beam_matches_series_solution():
    L, P, c, h = 12.0, 1e4, 15.0, 2e-4
    model = FrameModel(beam_mesh(L, 24, SECTION, planar=True), m_T=0.0)
    state = model.initial_state(0.0, c, 0.0, np.zeros(3), static=False)
    steps = int(round(L / c / h))
    t = np.arange(1, steps + 1) * h
    mid = np.empty(steps)
    f = np.array([0.0, -P, 0.0])
    for k in range(steps):
        state, _ = model.step(state, h, c * t[k], c, 0.0, f)
        mid[k] = model.midpoint(state)[1]
    exact = fryba_midspan(t, P, c, L)
    # measured 1.3e-4 of the peak (24 cubic elements, ω1Δt = 0.009); 1e-3 leaves margin
    assert np.max(np.abs(mid - exact)) < 1e-3 * np.max(np.abs(exact))


def free_vibration(zeta, m_T, steps=1500, h=0.005):
    model = FrameModel(GantryGeometry().mesh(), m_T=m_T, zeta=zeta)
    x = 4.3
    state = model.initial_state(x, 0.0, 0.0, np.array([3e3, -2e4, 1e3]))   # pre-loaded, then released
    f = np.zeros(3)
    energies, dissipated = [], []
    for _ in range(steps):
        state, point = model.step(state, h, x, 0.0, 0.0, f)
        # trolley kinetic energy and its weight's potential (the trolley is part of the frame here)
        energies.append(model.energy(state) + 0.5 * m_T * point.sd @ point.sd + m_T * 9.81 * point.s[1])
        dissipated.append(state.dissipated)
    return np.array(energies), np.array(dissipated)


def test_undamped_newmark_conserves_energy_of_free_vibration():
    """The average-acceleration rule conserves the quadratic energy of a linear system exactly."""
    for m_T in (0.0, 50.0):
        e, d = free_vibration(0.0, m_T)
        assert np.ptp(e) < 1e-10 * abs(e[0])
        assert np.all(d == 0.0)


def test_damped_energy_plus_dissipation_is_constant():
    e, d = free_vibration(0.02, 50.0)
    assert e[-1] < 0.5 * e[0]                      # it really damps
    np.testing.assert_allclose(e + d, e[0] + d[0], rtol=1e-10)


def physical_shapes(mesh, mats, x):
    """N, N', N'' (n_free, 3) at x from the element shape functions, written independently."""
    index = mats.reduced_index(mesh.n_dof)
    xs = mesh.nodes[mesh.girder_nodes, 0]
    e = min(np.searchsorted(xs, x, side="right") - 1, len(xs) - 2)
    L = xs[e + 1] - xs[e]
    out = []
    for h in shape_functions((x - xs[e]) / L, L):      # local axes = global axes on this girder
        full = np.zeros((mesh.n_dof, 3))
        full[mesh.element_dofs()[e]] = h.T
        out.append(full[mats.free])
    assert np.all(index[mesh.element_dofs()[e]] >= 0)
    return out


def test_modal_woodbury_newmark_equals_dense_physical_newmark():
    """MODEL.md's frame equation with matrices at t+Δt, damping in the effective load (Bathe),
    solved densely in physical coordinates, against the fast modal/Woodbury integrator."""
    mesh = GantryGeometry(n_girder=8, n_leg=2).mesh()
    m_T, zeta, h = 50.0, 0.03, 0.004
    model = FrameModel(mesh, m_T=m_T, zeta=zeta)
    mats = assemble(mesh)
    M, K = mats.M.toarray(), mats.K.toarray()
    w = model.omega
    fac = 2 * zeta / (w[0] + w[1])
    C = fac * w[0] * w[1] * M + fac * K
    a0, a1, a2, a3, a4, a5, a6, a7 = newmark_coefficients(h)

    def inputs(t):
        return (6 + 4 * np.sin(0.8 * t), 3.2 * np.cos(0.8 * t), -2.56 * np.sin(0.8 * t),
                np.array([200 * np.sin(3 * t), -1.2e4 + 500 * np.cos(5 * t), 300 * np.sin(2 * t)]))

    x, xd, xdd, fc = inputs(0.0)
    state = model.initial_state(x, xd, xdd, fc)
    phi = model.phi
    q, qd, qdd = phi @ state.eta, phi @ state.eta_d, phi @ state.eta_dd
    for k in range(1, 151):
        x, xd, xdd, fc = inputs(k * h)
        N, N1, N2 = physical_shapes(mesh, mats, x)
        Mt = M + m_T * N @ N.T
        Ct = C + 2 * m_T * xd * N @ N1.T
        Kt = K + m_T * (xd**2 * N @ N2.T + xdd * N @ N1.T)
        f = fc - m_T * 9.81 * np.array([0, 1, 0]) - m_T * xdd * np.array([1, 0, 0])
        R = N @ f + Mt @ (a0 * q + a2 * qd + a3 * qdd) + Ct @ (a1 * q + a4 * qd + a5 * qdd)
        q_new = np.linalg.solve(Kt + a0 * Mt + a1 * Ct, R)
        qdd_new = a0 * (q_new - q) - a2 * qd - a3 * qdd
        qd = qd + a6 * qdd + a7 * qdd_new
        q, qdd = q_new, qdd_new
        state, _ = model.step(state, h, x, xd, xdd, fc)
    np.testing.assert_allclose(phi @ state.eta, q, rtol=0, atol=1e-9 * np.abs(q).max())
    np.testing.assert_allclose(phi @ state.eta_d, qd, rtol=0, atol=1e-8 * np.abs(qd).max())


def test_trolley_point_kinematics_match_finite_differences():
    """ṡ and s̈ = a⁰ + ẍ s' of MODEL.md against central differences of s(t) = Nᵀ(x(t)) q(t)."""
    model = FrameModel(GantryGeometry().mesh())
    rng = np.random.default_rng(1)
    amp = rng.normal(size=model.n_modes) * 1e-3 / (1 + np.arange(model.n_modes))
    freq = rng.uniform(1, 20, model.n_modes)

    def q_of(t):
        return np.array([amp * np.sin(freq * t), amp * freq * np.cos(freq * t),
                         -amp * freq**2 * np.sin(freq * t)])

    def x_of(t):
        return 5.1 + 0.2 * np.sin(1.3 * t), 0.26 * np.cos(1.3 * t), -0.338 * np.sin(1.3 * t)

    def s_of(t):
        return model.shapes(x_of(t)[0])[0:3] @ q_of(t)[0]

    from crane_frame import ModalState
    eps = 1e-4
    for t in (0.3, 0.9, 2.0):
        x, xd, xdd = x_of(t)
        point = model.trolley_point(ModalState(q_of(t)), x, xd)
        sd_fd = (s_of(t + eps) - s_of(t - eps)) / (2 * eps)
        sdd_fd = (s_of(t + eps) - 2 * s_of(t) + s_of(t - eps)) / eps**2
        scale = np.abs(sdd_fd).max()
        np.testing.assert_allclose(point.sd, sd_fd, atol=1e-6 * np.abs(sd_fd).max())
        np.testing.assert_allclose(point.a0 + xdd * point.slope, sdd_fd, atol=1e-4 * scale)
        ds_dx = (model.shapes(x + 1e-6)[0:3] - model.shapes(x - 1e-6)[0:3]) @ q_of(t)[0] / 2e-6
        np.testing.assert_allclose(point.slope, ds_dx, atol=1e-6 * np.abs(ds_dx).max())


@pytest.mark.parametrize("kwargs, message", [(dict(m_T=-1.0), "m_T = -1.0"), (dict(zeta=1.5), "zeta = 1.5")])
def test_bad_frame_parameters(kwargs, message):
    with pytest.raises(ValueError, match=message.replace(".", r"\.")):
        FrameModel(GantryGeometry(n_girder=4, n_leg=1).mesh(), **kwargs)
