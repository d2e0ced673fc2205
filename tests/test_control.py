"""The anti-sway controller: its law against the rigid pendulum it is tuned on (no FMI), and
the closed loop on the flexible crane through the three FMUs."""
import math

import numpy as np
import pytest
from scipy.linalg import expm

from conftest import REPOSITORY
from crane_control import ControllerParameters
from crane_control.law import AntiSwayLaw, Reference, lqr_gain, linear_model, sampled

CONTROL = REPOSITORY / "scenarios" / "control"


def test_the_linear_model_is_the_pendulum_on_a_free_trolley():
    """Independent check of (A, B): zero force, the trolley-pendulum swings at
    ω² = g (m_T + m_p) / (m_T l) and the centre of mass does not move."""
    p = ControllerParameters()
    A, B = linear_model(p)
    omega = math.sqrt(p.g * (p.m_T + p.m_p) / (p.m_T * p.l))
    assert sorted(np.linalg.eigvals(A).imag) == pytest.approx([-omega, 0, 0, omega], abs=1e-9)
    z = expm(A * 0.37) @ np.array([0.0, 0.0, 0.05, 0.0])
    centre = (p.m_T + p.m_p) * z[0] + p.m_p * p.l * z[2]         # x_T (m_T + m_p) + m_p l θ, linearised
    assert centre == pytest.approx(p.m_p * p.l * 0.05, rel=1e-9)


def test_the_sampled_lqr_stabilises_the_model_it_is_tuned_on():
    for feedback in (True, False):
        p = ControllerParameters(sway_feedback=feedback)
        A, B = linear_model(p)
        Ad, Bd = sampled(A, B, 0.005)
        assert np.allclose(Ad, expm(A * 0.005))
        K = lqr_gain(p, 0.005)
        poles = np.linalg.eigvals(Ad - Bd @ K[None, :])
        swing = poles[np.argmin(np.abs(np.abs(np.angle(poles)) / 0.005 - 2.9))]     # near the swing's 2.9 rad/s
        assert np.abs(poles).max() < 1.0                    # every mode decays
        if feedback:                                        # the swing within about 1 s
            assert -np.log(abs(swing)) / 0.005 > 0.5
        else:                                               # position only: the swing is barely damped
            assert K[2] == K[3] == 0 and -np.log(abs(swing)) / 0.005 < 0.2


def _residual_swing(shaping, move_time=7.3):
    """Largest |θ| after the move of a linear pendulum whose trolley follows the reference
    exactly: θ̈ = −(g θ + r̈) / l (symplectic Euler at 0.1 ms)."""
    p = ControllerParameters(shaping=shaping, move_time=move_time)
    reference = Reference(p)
    h, theta, omega, peak = 1e-4, 0.0, 0.0, 0.0
    for k in range(int((reference.end + 6) / h)):
        t = k * h
        omega += -(p.g * theta + reference(t + h / 2)[2]) / p.l * h
        theta += omega * h
        if t > reference.end:
            peak = max(peak, abs(theta))
    assert reference(reference.end)[0] == pytest.approx(p.x_target)
    return peak


def test_a_shaped_reference_leaves_the_linear_pendulum_at_rest():
    """ZV and ZVD shapers cancel the residual swing of the undamped pendulum (Singer &
    Seering 1990); unshaped, a move of 7.3 s (not a multiple of the 2.0 s period) leaves one."""
    unshaped = _residual_swing(0)
    assert unshaped > 0.02                                   # rad: a visible swing
    for kind in (1, 2):
        assert _residual_swing(kind) < 2e-3 * unshaped, kind


def test_saturation_limits_the_force():
    law = AntiSwayLaw(ControllerParameters(f_max=100.0))
    assert law.force(0.0, 0.005, -10.0, 0.0, 0.0, 0.0) == 100.0 and law.last[1] > 100.0


def _residual_and_arrival(data, target=13.0, after=15.0):
    t, x, theta = data["time"], data["payload.x_T"], data["payload.theta"]
    outside = np.flatnonzero(np.abs(x - target) > 0.05)
    arrival = t[outside[-1] + 1] if len(outside) and outside[-1] + 1 < len(t) else (t[0] if not len(outside) else None)
    return float(np.max(np.abs(theta[t >= after]))), arrival


@pytest.mark.fmu
def test_feedback_on_the_flexible_crane_arrives_and_removes_the_swing(fmus):
    """Targets of the control issue, measured from the recorded data: on the flexible frame
    the feedback run reaches ±5 cm of 13 m and stays, with a residual swing ≤ 10 % of the
    open loop's."""
    from cosim_master import load_scenario, run
    closed = run(load_scenario(CONTROL / "feedback.toml"))
    open_loop = run(load_scenario(CONTROL / "open-loop.toml"))
    assert closed.completed and open_loop.completed
    residual, arrival = _residual_and_arrival(closed.data)
    open_residual, _ = _residual_and_arrival(open_loop.data)
    assert arrival is not None and arrival < 20.0
    assert residual <= 0.1 * open_residual, (residual, open_residual)
    assert np.max(np.abs(closed.data["payload.f_drive"])) <= 5000.0 + 1e-9


@pytest.mark.parametrize("build", ["native", "python"])
def test_the_controller_samples_at_its_own_period(fmus, python_fmus, build):
    """At 1.25 ms communication steps the force changes every fourth step (design_step = 5 ms)
    and is held in between, whatever the inputs do. A 6.9e-13 s step (a host's accumulated time
    at the end of a run) at a sample time gives the force a regular step there gives (the
    reference's mean acceleration is taken over the sample period, not the step), and one
    between samples changes nothing."""
    from fmu_driver import instance, reals, step
    path = (fmus if build == "native" else python_fmus)["AntiSwayController"]
    twins = [instance(path, name=f"c{i}", parameters={"t_start": 0.0}, inputs={"x_T": 1.0}) for i in range(2)]
    forces, t = [], 0.0
    for k in range(12):
        for slave in twins:
            step(slave, t, 0.00125, inputs={"x_T": 1.0 + 0.01 * k, "theta": 0.001 * k})
        t += 0.00125
        forces.append(reals(twins[0], ["f_x"])[0])
    assert [k for k in range(1, 12) if forces[k] != forces[k - 1]] == [4, 8], forces
    tiny, regular = twins
    step(tiny, t, 6.9e-13, inputs={"x_T": 1.2})
    step(regular, t, 0.00125, inputs={"x_T": 1.2})
    sampled = reals(tiny, ["f_x"])[0]
    assert sampled == reals(regular, ["f_x"])[0] != forces[-1]
    step(tiny, t + 6.9e-13, 6.9e-13, inputs={"x_T": 3.0})
    assert reals(tiny, ["f_x"])[0] == sampled
    for slave in twins:
        slave.close()
