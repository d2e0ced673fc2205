"""Trolley–cable–payload physics against a symbolic Lagrangian, invariants and linear theory."""
import math

import numpy as np
import pytest

from crane_payload import GirderPoint, PayloadModel, PayloadParameters, StepFailure, derivatives
from symbolic_crane import accelerations, girder_point


def test_equations_match_symbolic_lagrangian_with_moving_girder():
    rng = np.random.default_rng(0)
    p = PayloadParameters()
    for _ in range(20):
        c = rng.normal(size=27) * 0.02
        t = rng.uniform(0, 3)
        q = [rng.uniform(0.5, 11.5), rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6), rng.uniform(0.01, 0.1)]
        qd = rng.normal(size=4)
        f = rng.normal() * 2e3
        ref = accelerations(t, q, qd, f, (p.m_T, p.m_p, p.l_p, p.k, p.g, 10.6), c)
        s, sd, a0, slope = girder_point(t, q[0], qd[0], c)
        got = derivatives(p, list(q) + list(qd) + [0.0, 0.0], f, GirderPoint(s, sd, a0, slope))
        np.testing.assert_allclose(got[4:8], ref, rtol=1e-10, atol=1e-10 * np.abs(ref).max())


def run(params, steps, h, f_input=0.0, girder=None):
    unit = PayloadModel(params)
    if girder is not None:
        unit.start(girder)
    unit.f_input = f_input
    history = np.empty((steps + 1, 10))
    history[0] = unit.y
    energy = [unit.energy]
    momentum = [unit.momentum_x]
    for n in range(steps):
        unit.step(n * h, h)
        history[n + 1] = unit.y
        energy.append(unit.energy)
        momentum.append(unit.momentum_x)
    return unit, history, np.array(energy), np.array(momentum)


def peak_kinetic(params, history):
    """Largest payload swing kinetic energy ½ m_p (l θ̇)² seen, the scale of drift bounds [J]."""
    return 0.5 * params.m_p * np.max((params.l_p * history[:, 5]) ** 2 + (params.l_p * history[:, 6]) ** 2)


def test_energy_and_momentum_are_conserved_without_drive():
    params = PayloadParameters(profile=0, x_T0=6.0, theta0=0.1, phi0=0.08)
    unit, history, energy, momentum = run(params, 4000, 0.005)
    scale = peak_kinetic(params, history)
    # RK4 (not symplectic) at 5 ms, 20 s: measured 1.0e-6 of the peak swing energy and
    # 2.3e-8 of the peak payload momentum; bounds leave a factor 10 and 40
    assert np.ptp(energy) < 1e-5 * scale
    assert np.ptp(momentum) < 1e-6 * params.m_p * np.sqrt(2 * scale / params.m_p)


def test_energy_balance_with_drive_work():
    params = PayloadParameters(profile=1, bb_distance=6.0)
    unit, history, energy, _ = run(params, 4000, 0.005)
    assert unit.y[8] != 0.0
    balance = energy - energy[0] - history[:, 8] - history[:, 9]
    assert not unit.contacts.events
    assert np.max(np.abs(balance)) < 1e-4 * peak_kinetic(params, history)


def frequency(signal, h):
    """Mean angular frequency from the upward zero crossings of signal − mean (linear interpolation)."""
    z = signal - signal.mean()
    idx = np.flatnonzero((z[:-1] < 0) & (z[1:] >= 0))
    times = (idx + z[idx] / (z[idx] - z[idx + 1])) * h
    return 2 * np.pi * (len(times) - 1) / (times[-1] - times[0])


def test_small_swing_with_trolley_held():
    params = PayloadParameters(profile=0, x_T0=6.0, m_T=1e9, theta0=0.01, phi0=0.0)
    h = 0.002
    _, history, _, _ = run(params, 5000, h)
    ls = params.l_p + params.static_stretch
    assert frequency(history[:, 1], h) == pytest.approx(math.sqrt(params.g / ls), rel=2e-4)


def test_small_swing_with_trolley_free():
    params = PayloadParameters(profile=0, x_T0=6.0, theta0=0.01, phi0=0.0)
    h = 0.0005
    _, history, _, _ = run(params, 8000, h)
    ls = params.l_p + params.static_stretch
    expected = math.sqrt(params.g * (params.m_T + params.m_p) / (params.m_T * ls))
    assert frequency(history[:, 1], h) == pytest.approx(expected, rel=2e-3)


def test_cable_bounce():
    params = PayloadParameters(profile=0, x_T0=6.0, theta0=0.0, phi0=0.0,
                               delta0=1200 * 9.81 / 2.5e5 + 1e-3)
    h = 0.001
    _, history, _, _ = run(params, 5000, h)
    assert frequency(history[:, 3], h) == pytest.approx(math.sqrt(params.k / params.m_p), rel=2e-4)


def test_lateral_girder_acceleration_tilts_the_equilibrium():
    a_z = 1.5
    p = PayloadParameters(profile=0, x_T0=6.0, theta0=0.0, phi0=math.atan(a_z / 9.81))
    girder = GirderPoint(a0=(0.0, 0.0, a_z))
    delta = p.m_p * math.hypot(9.81, a_z) / p.k
    acc = derivatives(p, [6.0, 0.0, p.phi0, delta, 0, 0, 0, 0, 0, 0], 0.0, girder)
    np.testing.assert_allclose(acc[4:8], 0.0, atol=1e-9)
    # released from the vertical, the payload swings symmetrically about tan φ = a_z / g
    released = PayloadParameters(profile=0, x_T0=6.0, theta0=0.0, phi0=0.0)
    _, history, _, _ = run(released, 10000, 0.001, girder=girder)
    centre = 0.5 * (history[:, 2].max() + history[:, 2].min())
    assert centre == pytest.approx(math.atan(a_z / 9.81), rel=1e-4)


def test_vertical_girder_acceleration_changes_the_stretch():
    a_y = 2.0
    p = PayloadParameters(profile=0, x_T0=6.0, theta0=0.0, phi0=0.0)
    acc = derivatives(p, [6.0, 0, 0, p.m_p * (9.81 + a_y) / p.k, 0, 0, 0, 0, 0, 0], 0.0,
                      GirderPoint(a0=(0.0, a_y, 0.0)))
    np.testing.assert_allclose(acc[4:8], 0.0, atol=1e-9)


def test_rk4_is_fourth_order():
    params = PayloadParameters(profile=2, x_T0=6.0, hm_amplitude=500.0, hm_ratio=0.5, theta0=0.2)
    T = 1.0

    def final(h):
        return run(params, int(round(T / h)), h)[1][-1, :8]

    ref = final(T / 5120)                 # steps below internal_step (6.4 ms here): RK4 alone
    errors = [np.abs(final(h) - ref).max() for h in (T / 160, T / 320, T / 640)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((orders > 3.7) & (orders < 4.3)), orders


def test_internal_step_refines_the_communication_step():
    """max_step splits a communication step: 10 ms with max_step 1 ms equals ten 1 ms steps."""
    a = run(PayloadParameters(profile=2, x_T0=6.0, max_step=0.001), 100, 0.01)[1][-1]
    b = run(PayloadParameters(profile=2, x_T0=6.0), 1000, 0.001)[1][-1]
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-14)


def test_an_axial_mode_the_step_does_not_resolve_is_damped_as_rk4_damps_it():
    """The payload bouncing on its cable (θ = φ = 0: a linear oscillator in δ) decays by RK4's
    amplification |R(iωh)| per internal step: negligibly where the communication step resolves
    the mode (the paper's cable, ω H = 0.07), by up to 0.6 % per internal step where it does not
    (a steel rope, 1e8 N/m with 200 kg: ω H = 3.5, four internal steps of ω h = 0.88)."""
    def rk4_gain(z):
        return abs(1 + 1j * z - z * z / 2 - 1j * z**3 / 6 + z**4 / 24)

    H, steps = 0.005, 200
    for k, m_p, internal in ((2.5e5, 1200.0, 1), (1e8, 200.0, 4)):
        static = m_p * 9.81 / k
        params = PayloadParameters(profile=0, x_T0=6.0, theta0=0.0, phi0=0.0, k=k, m_p=m_p,
                                   delta0=static * 1.001)
        omega = math.sqrt(k / m_p)
        _, history, _, _ = run(params, steps, H)
        amplitude = np.hypot(history[:, 3] - static, history[:, 7] / omega)
        expected = rk4_gain(omega * H / internal) ** (internal * steps)
        assert amplitude[-1] / amplitude[0] == pytest.approx(expected, rel=1e-9)
    assert expected < 0.1                  # the steel rope's bounce decays to 9 % within a second


def test_a_heavy_swing_on_a_free_trolley_keeps_its_energy():
    """5000 kg on 0.5 m of the paper's cable under the 50 kg trolley, parked from 5°: the trolley
    rolls against the swing, ω² = (g/l_p)(1 + m_p/m_T) = (44.5 rad/s)², and RK4 takes (ω h)⁶/72 of
    a mode's energy per step. At 5 ms (ω h = 0.22) that was 0.68 J over 40 s; internal steps of
    ω h ≤ 0.1 (three per 5 ms, ω h = 0.074) bound it by 5.6e-5 of the 186 J swing, 0.0104 J
    (measured 0.0028 J)."""
    params = PayloadParameters(profile=0, x_T0=6.0, m_p=5000.0, l_p=0.5)
    unit = PayloadModel(params)
    held = params.m_p * params.g * params.l_p * (1.0 - math.cos(params.theta0) * math.cos(params.phi0))
    omega_h = math.sqrt(params.g / params.l_p * (1.0 + params.m_p / params.m_T)) * 0.005 / 3
    energy = [unit.energy]
    for n in range(8000):
        unit.step(n * 0.005, 0.005, coupled=False)
        energy.append(unit.energy)
    bound = held * 8000 * 3 * omega_h**6 / 72
    assert bound < 0.011 and np.max(np.abs(np.array(energy) - energy[0])) < bound


def test_bang_bang_travel_and_release_at_13s():
    params = PayloadParameters(profile=1, bb_distance=6.0)
    unit, history, _, _ = run(params, 4000, 0.005)
    # the trolley ends near 6 m (the swing moves it about its mean), force off after 13 s
    assert history[-1, 0] == pytest.approx(6.0, abs=0.2)
    assert unit.f_drive == 0.0


def test_end_buffer_stops_the_trolley_and_reports_contact():
    params = PayloadParameters(profile=1, bb_distance=12.0)
    unit, history, energy, _ = run(params, 4000, 0.005)
    first = unit.contacts.events[0]
    assert first.start == pytest.approx(12.33, abs=0.01) and first.side == 1 and first.released
    assert 0 < first.peak < 0.02                       # peak compression [m]
    assert history[:, 0].max() < 12.02
    assert unit.y[9] < 0                                # the damper dissipated energy
    balance = energy - energy[0] - history[:, 8] - history[:, 9]
    assert np.max(np.abs(balance)) < 1e-3 * peak_kinetic(params, history)


@pytest.mark.parametrize("kwargs, message", [
    (dict(m_p=0.0), "m_p = 0.0 must be > 0"),
    (dict(k=-1.0), "k = -1.0 must be > 0"),
    (dict(l_p=float("nan")), "l_p = nan is not finite"),
    (dict(profile=3), "profile = 3"),
    (dict(profile=1, bb_pulse=0.0), "bb_pulse = 0.0"),
    (dict(theta0=5.0), "theta0 = 5.0 rad"),
    (dict(x_T0=14.0), "x_T0 = 14.0"),
])
def test_bad_parameters_are_named(kwargs, message):
    with pytest.raises(ValueError, match=message):
        PayloadModel(PayloadParameters(**kwargs))


def test_a_refused_step_leaves_the_state_unchanged():
    """The girder falling faster than g: the cable goes slack, the payload flies free, and once
    it is within half the rope's length of the trolley the step is refused, the state kept."""
    unit = PayloadModel(PayloadParameters(profile=0, x_T0=6.0, theta0=0, phi0=0))
    unit.girder = GirderPoint(a0=(0.0, -30.0, 0.0))     # girder falling faster than g
    before = list(unit.y)
    with pytest.raises(StepFailure, match="half the rope"):
        for n in range(100):
            unit.step(n * 0.005, 0.005)
    assert unit.y != before and all(math.isfinite(v) for v in unit.y)
    failing = list(unit.y)
    with pytest.raises(StepFailure):
        unit.step(1.0, 0.005)
    assert unit.y == failing


def test_a_slack_bounce_converges_at_rk4_s_order():
    """Released 3 static stretches down on a still girder at θ0 = 0.3, φ0 = 0.1: the payload
    bounces up 0.108 m past the cable's unstretched length, flies free and is caught again.
    With the step cut where the cable slackens and where it is taut again, the state at 2 s
    converges with the step as RK4 does (measured x_T 6.285303, 6.284984, 6.284968, 6.284967 m
    at 5, 2.5, 1.25, 0.625 ms; not cut, 6.28126, 6.28411, 6.28524, 6.28490) and the energy holds
    (1.7e-5 J at 1.25 ms; 3.7e-3 J not cut)."""
    def state_at_2s(h):
        p = PayloadParameters(profile=0, x_T0=6.0, theta0=0.3, phi0=0.1)
        unit = PayloadModel(PayloadParameters(**{**p.__dict__, "delta0": 3.0 * p.static_stretch}))
        e0, lowest = unit.energy, 0.0
        for k in range(int(round(2.0 / h))):
            unit.take_girder(GirderPoint())
            unit.step(k * h, h, coupled=False)
            lowest = min(lowest, unit.y[3])
        return np.array(unit.y[:8]), unit.energy - e0, lowest
    (y1, _, lowest), (y2, _, _), (y3, e3, _), (y4, _, _) = (state_at_2s(h) for h in (0.005, 0.0025, 0.00125, 0.000625))
    assert lowest < -0.1                                  # it went slack, 0.108 m
    d1, d2, d3 = (np.abs(y - y4).max() for y in (y1, y2, y3))
    assert d2 < d1 / 8 and d3 < d2 / 4 and abs(e3) < 1e-4, (d1, d2, d3, e3)


def test_bang_bang_12m_rigid_girder_matches_adaptive_reference_over_20s():
    """Issue check: 5 ms RK4 against DOP853 on the symbolic equations, through 4 buffer contacts.
    Measured 2.8e-6 rad (θ), 1.0e-7 rad (φ), 9.4e-6 m (x_T); targets 1e-4 rad and 1 mm."""
    from symbolic_crane import reference_rigid_run
    params = PayloadParameters(profile=1, bb_distance=12.0)
    h, steps = 0.005, 4000
    unit, history, _, _ = run(params, steps, h)
    assert len(unit.contacts.events) >= 1
    ref = reference_rigid_run(params, steps * h, np.arange(steps + 1) * h)
    err = np.abs(history[:, :8] - ref)
    assert err[:, 1].max() < 1e-4 and err[:, 2].max() < 1e-4 and err[:, 0].max() < 1e-3


def test_a_step_is_a_function_of_the_state_it_is_given():
    """step_state(p, state, t, h) returns the next state and changes nothing it was given, like
    the frame's step; the unit's own step is that function (bit for bit)."""
    import copy
    from crane_payload import step_state
    unit = PayloadModel(PayloadParameters(profile=1, bb_distance=12.0))
    for k in range(2466):                               # into the buffer contact at 12.33 s
        unit.step(k * 0.005, 0.005)
    assert unit.contacts.events and not unit.contacts.events[-1].released
    before = unit.state()
    frozen = copy.deepcopy(before)
    after = step_state(unit.p, before, 12.33, 0.005)
    assert before == frozen                               # the given state is untouched
    unit.step(12.33, 0.005)
    assert after.y == unit.y and after.anchor == unit.anchor and after.contacts == unit.contacts
