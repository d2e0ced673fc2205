"""Frame dynamics: moving load series, energy, a dense Newmark oracle, trolley kinematics."""
import numpy as np
import pytest

from crane_frame import FrameModel, GantryGeometry, Section, assemble, beam_mesh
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
    state = model.initial_state(0.0, c, 0.0, np.zeros(3), undeformed=True)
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


def free_vibration(zeta, m_T, steps=1500, h=0.005, rho_inf=1.0):
    model = FrameModel(GantryGeometry().mesh(), m_T=m_T, zeta=zeta, rho_inf=rho_inf, rho_inf_high=rho_inf)
    x = 4.3
    state = model.initial_state(x, 0.0, 0.0, np.array([3e3, -2e4, 1e3]))   # pre-loaded, then released
    f = np.zeros(3)
    energies, dissipated = [], []
    for _ in range(steps):
        state, point = model.step(state, h, x, 0.0, 0.0, f)
        # the trolley's vertical and lateral kinetic energy and its weight's potential (the frame
        # carries that part of the trolley; along x the trolley unit owns it)
        energies.append(model.energy(state) + 0.5 * m_T * point.sd[1:] @ point.sd[1:] + m_T * 9.81 * point.s[1])
        dissipated.append(state.dissipated)
    return np.array(energies), np.array(dissipated)


def test_undamped_newmark_conserves_energy_of_free_vibration():
    """The average-acceleration rule conserves the quadratic energy of a linear system exactly."""
    for m_T in (0.0, 50.0):
        e, d = free_vibration(0.0, m_T)
        assert np.ptp(e) < 1e-10 * abs(e[0])
        assert np.all(d == 0.0)


def test_high_frequency_dissipation_spares_the_resolved_modes():
    """Generalized-α with ρ∞ < 1: a mode far beyond the step's resolution (ωΔt ≫ 1) dies out
    (its amplification matrix has the triple root −ρ∞ there, so after a transient rise its
    energy falls like n⁴ρ∞²ⁿ), while a resolved mode keeps its energy: the first mode
    (ωΔt = 0.04) over 400 steps."""
    model = FrameModel(GantryGeometry().mesh(), m_T=0.0, rho_inf=0.9)
    h, w = 0.005, model.omega
    fast = int(np.argmax(w * h > 500.0))
    for mode, steps in ((fast, 200), (0, 400)):
        state = model.initial_state(6.0, 0.0, 0.0, np.zeros(3), undeformed=True)
        state.x[0, mode] = 1e-3 / w[mode]                 # free vibration of one mode
        state = model.integrator.start(state, model.shapes(6.0), 0.0, 0.0, model.integrator.load(np.zeros(3)))
        e0 = model.energy(state)
        for _ in range(steps):
            state, _ = model.step(state, h, 6.0, 0.0, 0.0, np.zeros(3))
        ratio = model.energy(state) / e0
        if mode == fast:        # n⁴ρ∞²ⁿ ≈ 1e-9 · 200⁴ / 4 = 4e-1 bounds it; measured 8e-14
            assert ratio < 200**4 * 0.9 ** (2 * steps), ratio
            assert ratio < 1e-10, ratio
        else:                   # measured 1 - ratio = 1.3e-6 over the 2 s
            assert 0 <= 1 - ratio < 1e-5, ratio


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


@pytest.mark.parametrize("rho_inf, rho_inf_high", [(1.0, 1.0), (0.8, 0.8), (0.9, 0.7)])
def test_modal_woodbury_integrator_equals_dense_physical_generalized_alpha(rho_inf, rho_inf_high):
    """docs/model.md's frame equation (trolley mass riding in v and w, a load with a stiffness
    about a reference displacement), damped, with the matrices of each time level, integrated
    by the generalized-α method written densely from Chung & Hulbert's balance, each mode's
    equation (the rows of Φᵀ(…)) with its own α_m, α_f, β, γ (ρ∞ up to f_high, ρ∞,high above),
    against the fast modal/Woodbury integrator. At ρ∞ = 1 the oracle is also the paper's
    Newmark-β in Bathe's form (Table 1's a0…a7, matrices at t+Δt, damping in the load)."""
    mesh = GantryGeometry(n_girder=8, n_leg=2).mesh()
    m_T, zeta, h = 50.0, 0.03, 0.004
    model = FrameModel(mesh, m_T=m_T, zeta=zeta, rho_inf=rho_inf, rho_inf_high=rho_inf_high)
    mats = assemble(mesh)
    M, K = mats.M.toarray(), mats.K.toarray()
    w = model.omega
    fac = 2 * zeta / (w[0] + w[1])
    C = fac * w[0] * w[1] * M + fac * K
    band = w > 2 * np.pi * 30.0                             # the default f_high
    assert 0 < band.sum() < w.size
    rho = np.where(band, rho_inf_high, rho_inf)
    am, af = (2 * rho - 1) / (rho + 1), rho / (rho + 1)
    gamma, beta = 0.5 - am + af, 0.25 * (1 - am + af) ** 2

    def inputs(t):
        return (6 + 4 * np.sin(0.8 * t), 3.2 * np.cos(0.8 * t), -2.56 * np.sin(0.8 * t),
                np.array([200 * np.sin(3 * t), -1.2e4 + 500 * np.cos(5 * t), 300 * np.sin(2 * t)]))

    rng = np.random.default_rng(7)
    root = rng.normal(size=(3, 3))
    stiffness = 2e5 * (root @ root.T + np.eye(3))          # symmetric positive definite [N/m]

    def reference(t):
        return np.array([1e-4 * np.sin(t), -2e-3 + 1e-4 * np.cos(2 * t), 5e-5 * np.sin(3 * t)])

    riding = np.diag([0.0, 1.0, 1.0])

    def matrices(t, with_stiffness=True):
        x, xd, xdd, load = inputs(t)
        N, N1, N2 = physical_shapes(mesh, mats, x)
        Kl = stiffness if with_stiffness else np.zeros((3, 3))
        Mt = M + m_T * N @ riding @ N.T
        Ct = C + 2 * m_T * xd * N @ riding @ N1.T
        Kt = K + m_T * (xd**2 * N @ riding @ N2.T + xdd * N @ riding @ N1.T) + N @ Kl @ N.T
        F = N @ (load - m_T * 9.81 * np.array([0, 1, 0]) + Kl @ reference(t))
        return Mt, Ct, Kt, F

    x, xd, xdd, load = inputs(0.0)
    state = model.initial_state(x, xd, xdd, load)
    phi = model.phi
    q, qd, qdd = phi @ state.eta, phi @ state.eta_d, phi @ state.eta_dd
    Mt, Ct, Kt, F = matrices(0.0, with_stiffness=False)
    np.testing.assert_allclose(Mt @ qdd + Ct @ qd + Kt @ q, F, atol=1e-9 * np.abs(F).max())   # EOM at t0
    eta, eta_d, eta_dd = state.eta.copy(), state.eta_d.copy(), state.eta_dd.copy()
    modal = [phi.T @ X @ phi for X in (Mt, Ct, Kt)] + [phi.T @ F]
    for k in range(1, 151):
        t = k * h
        Mn, Cn, Kn, Fn = modal
        Mt, Ct, Kt, F = matrices(t)
        modal = [phi.T @ X @ phi for X in (Mt, Ct, Kt)] + [phi.T @ F]
        Mm, Cm, Km, Fm = modal
        d_pred, v_pred = eta + h * eta_d + h * h * (0.5 - beta) * eta_dd, eta_d + h * (1 - gamma) * eta_dd
        lhs = (1 - am)[:, None] * Mm + (1 - af)[:, None] * (Cm * (gamma * h) + Km * (beta * h * h))
        rhs = ((1 - af) * (Fm - Cm @ v_pred - Km @ d_pred) - am * (Mn @ eta_dd)
               - af * (Cn @ eta_d + Kn @ eta - Fn))
        a_new = np.linalg.solve(lhs, rhs)
        if rho_inf == rho_inf_high == 1.0:
            q, qd, qdd = phi @ eta, phi @ eta_d, phi @ eta_dd
            a0, a1, a2, a3, a4, a5 = 4 / h**2, 2 / h, 4 / h, 1.0, 1.0, 0.0     # Table 1, β = 1/4, γ = 1/2
            R = F + Mt @ (a0 * q + a2 * qd + a3 * qdd) + Ct @ (a1 * q + a4 * qd + a5 * qdd)
            q_bathe = np.linalg.solve(Kt + a0 * Mt + a1 * Ct, R)
            q_new = phi @ (d_pred + beta * h * h * a_new)
            np.testing.assert_allclose(q_new, q_bathe, atol=1e-9 * np.abs(q_bathe).max())
        eta, eta_d, eta_dd = d_pred + beta * h * h * a_new, v_pred + gamma * h * a_new, a_new
        x, xd, xdd, load = inputs(t)
        state, _ = model.step(state, h, x, xd, xdd, load, stiffness, reference(t))
    q, qd, qdd = phi @ eta, phi @ eta_d, phi @ eta_dd
    np.testing.assert_allclose(phi @ state.eta, q, rtol=0, atol=1e-9 * np.abs(q).max())
    np.testing.assert_allclose(phi @ state.eta_d, qd, rtol=0, atol=1e-8 * np.abs(qd).max())


def test_trolley_point_kinematics_match_finite_differences():
    """ṡ and s̈ = a⁰ + ẍ s' of docs/model.md against central differences of s(t) = Nᵀ(x(t)) q(t)."""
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
        point = model.girder_point(ModalState(q_of(t)), x, xd)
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
