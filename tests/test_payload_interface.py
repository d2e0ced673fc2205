"""What the payload unit gives the frame and takes from it: re-anchoring, the cable's
stiffness and the load on the girder (docs/model.md, "Interface"), checked against geometry,
finite differences and Newton's law for the trolley."""
import numpy as np
import pytest

from crane_payload import (GirderPoint, PayloadParameters, cable_force, cable_stiffness, derivatives,
                           girder_load, positions, reanchor)

P = PayloadParameters()
RNG = np.random.default_rng(3)


def random_state():
    y = [RNG.uniform(1, 11), RNG.uniform(-0.5, 0.5), RNG.uniform(-0.5, 0.5), RNG.uniform(0.01, 0.08)]
    return y + list(RNG.normal(size=4)) + [0.0, 0.0]


def anchor():
    return tuple(RNG.normal(size=3) * 1e-2), tuple(RNG.normal(size=3) * 1e-1)


def test_reanchoring_keeps_the_payload_where_it_is():
    """The payload does not move; the trolley keeps its place on the girder and goes with it,
    but keeps its speed along x (it rolls on the girder): the x-momentum is unchanged."""
    for _ in range(20):
        y, old, new = random_state(), anchor(), anchor()
        moved = reanchor(P, y, old, new)
        before = positions(P, y, GirderPoint(*old), 10.6)
        after = positions(P, moved, GirderPoint(*new), 10.6)
        np.testing.assert_allclose(after[2], before[2], atol=1e-12)       # payload position
        np.testing.assert_allclose(after[3], before[3], atol=1e-12)       # payload velocity
        np.testing.assert_allclose(np.subtract(after[0], before[0]), np.subtract(new[0], old[0]), atol=1e-12)
        np.testing.assert_allclose(np.subtract(after[1], before[1])[1:], np.subtract(new[1], old[1])[1:], atol=1e-12)
        assert after[1][0] == pytest.approx(before[1][0], abs=1e-12)      # the trolley's speed along x
        assert moved[0] == y[0] and moved[4] == pytest.approx(y[4] + old[1][0] - new[1][0], abs=1e-15)
        np.testing.assert_allclose(reanchor(P, moved, new, old), y, atol=1e-12)   # and back


def test_cable_stiffness_is_the_derivative_of_the_cable_force():
    """−∂F_c/∂s at an unmoved payload, by central differences of re-anchored states: the v–w
    block the payload reports."""
    for _ in range(10):
        y = random_state()
        yy, yz, zz = cable_stiffness(P, y)
        K = np.array([[0.0, 0.0, 0.0], [0.0, yy, yz], [0.0, yz, zz]])
        numeric = np.empty((3, 3))
        eps = 1e-7
        for j in range(3):
            d = np.zeros(3)
            d[j] = eps
            plus = reanchor(P, y, ((0, 0, 0), (0, 0, 0)), (tuple(d), (0, 0, 0)))
            minus = reanchor(P, y, ((0, 0, 0), (0, 0, 0)), (tuple(-d), (0, 0, 0)))
            numeric[:, j] = -(np.array(cable_force(P, plus)) - np.array(cable_force(P, minus))) / (2 * eps)
        np.testing.assert_allclose(numeric[1:, 1:], K[1:, 1:], rtol=1e-6, atol=1e-6 * np.abs(K).max())


def test_load_on_the_girder_balances_the_trolley_along_the_rail():
    """Newton for the trolley: m_T r̈_T = F_c − m_T g ŷ + R, where R, the girder's force on it
    (wheels, drive, buffers), has R·τ = f_x + F_b along the rail τ = x̂ + s'. The load's x part
    is the x part of −R; along y and z the load is the cable's pull (the frame adds the
    trolley's weight and inertia there)."""
    for _ in range(20):
        y = random_state()
        girder = GirderPoint(tuple(RNG.normal(size=3) * 1e-3), tuple(RNG.normal(size=3) * 1e-2),
                             tuple(RNG.normal(size=3)), tuple(RNG.normal(size=3) * 1e-3))
        f = RNG.normal() * 1e3
        xdd = derivatives(P, y, f, girder)[4]
        load = np.array(girder_load(P, y, xdd, girder))
        f_c = np.array(cable_force(P, y))
        tau = np.array([1.0, 0, 0]) + girder.slope
        acc = xdd * tau + np.array(girder.a0)
        minus_R = f_c - P.m_T * 9.81 * np.array([0, 1, 0]) - P.m_T * acc
        np.testing.assert_allclose(load[0], minus_R[0], rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(load[1:], f_c[1:], rtol=1e-12)
        np.testing.assert_allclose(-minus_R @ tau, f, rtol=1e-9, atol=1e-9 * abs(f))


def _stepped(params, girder=GirderPoint(), t=0.0, h=0.005, steps=1):
    from crane_payload import PayloadModel
    model = PayloadModel(params)
    model.follow_girder(girder)
    for k in range(steps):
        if k:
            model.follow_girder(girder)
        model.step(t + k * h, h)
    return model


def test_the_prediction_is_the_next_step_when_the_girder_does_what_was_predicted():
    """On a still girder (a rigid frame) the look-ahead is the next step itself: next_x_T ...
    at t are the values at t + h, bit for bit (the drive profile is known ahead)."""
    params = PayloadParameters(profile=1, bb_distance=3.0, bb_start=0.0)
    one, two = _stepped(params, steps=40), _stepped(params, steps=41)
    xdd = two.acceleration
    expected = (two.y[0], two.y[4], xdd, *girder_load(two.p, two.y, xdd, two.point), two.anchor[0][1],
                two.anchor[0][2])
    assert one.ahead == expected


def test_the_step_taken_again_follows_the_girder_path_the_frame_reports():
    """A girder point that moved with a constant vertical acceleration a over the last step
    (s = ½ a h², reported after it): taking the step again gives the state of a step taken with
    a held from the start, and the anchor lands on the reported point."""
    from crane_payload import PayloadModel
    a, h = 0.7, 0.005
    moving = PayloadModel(P)
    moving.follow_girder(GirderPoint(a0=(0.0, a, 0.0)))
    moving.step(0.0, h)
    reported = GirderPoint(s=(0.0, 0.5 * a * h * h, 0.0), sd=(0.0, a * h, 0.0), a0=(0.0, a, 0.0))
    still = _stepped(P)                                  # took a⁰ = 0, learns of a afterwards
    still.follow_girder(reported)
    moving.follow_girder(reported)
    np.testing.assert_allclose(still.y, moving.y, rtol=0, atol=1e-13)
    assert still.anchor == (reported.s, reported.sd)


def test_the_dynamic_stiffness_is_the_cable_s_for_a_soft_cable_and_less_for_a_stiff_one():
    """The paper's cable: the payload hardly moves within 5 ms, so K_yy is the unmoved
    payload's k (within 1 %); a steel rope (1e7 N/m, ω h = 0.46) carries part of the girder's
    motion into the payload within the step (measured 9.7e6)."""
    soft = _stepped(P, steps=2)
    assert soft.stiffness[0] == pytest.approx(cable_stiffness(P, soft.y)[0], rel=1e-2)
    steel = PayloadParameters(k=1e7)
    stiff = _stepped(steel, steps=2)
    assert 0.9 * steel.k < stiff.stiffness[0] < 0.99 * cable_stiffness(steel, stiff.y)[0]


def test_the_prediction_moved_onto_the_frame_s_start_is_the_load_the_payload_then_computes():
    """Coupled in-process under Gauss–Seidel (1e7 N/m, 1200 kg, parked, 1 s at 5 ms): the load
    the payload predicts after its step to t + h for t + 2h (next_load, from the girder point it
    predicted for t + h) against the load it computes at t + 2h after its step from the frame's
    real point at t + h, both at the same end displacement (K). Moved onto the frame's point with the start
    sensitivity (crane_frame.start_followed) the prediction's largest error falls from 13.4 N to
    0.23 N (measured): bound a factor 20."""
    from crane_frame import FrameModel, GantryGeometry, start_followed
    from crane_payload import PayloadModel
    from gantry_cosim.crane import DirectCrane, TrolleyValues, girder_of
    crane = DirectCrane(FrameModel(GantryGeometry().mesh(), m_T=50.0), PayloadModel(PayloadParameters(
        k=1e7, profile=0, x_T0=6.0)))
    h, payload, previous, worst = 0.005, crane.payload, None, []
    for k in range(200):
        point = crane.point
        payload.follow_girder(girder_of(point))
        payload.step(k * h, h)
        now = TrolleyValues(payload)
        if previous is not None:
            end = now.reference[1:]
            predicted = np.array(previous.load[1:]) - previous.stiffness[1:, 1:] @ (end - previous.reference[1:])
            at = (point.s[1], point.s[2], point.sd[1], point.sd[2])
            moved = np.array(start_followed((0.0, *predicted), 1.0, previous.sensitivity, at, previous.start)[1:])
            worst.append((np.abs(now.load[1:] - predicted).max(), np.abs(now.load[1:] - moved).max()))
        previous = TrolleyValues(payload, ahead=True)
        crane.state, crane.point = now.step(crane.frame, crane.state, point, h)
    errors = np.array(worst[10:])
    assert errors[:, 0].max() > 1.0                      # the prediction alone misses by newtons
    assert errors[:, 1].max() <= errors[:, 0].max() / 20, errors.max(axis=0)


def test_a_frame_takes_the_payload_s_values_for_its_step_s_end():
    """crane_frame.end_values: as given when they hold for the step's end (Gauss–Seidel with
    the payload first) or carry no times (unconnected), the prediction when they are those of
    the step's start (Jacobi), linear in time in between (another step size)."""
    from crane_frame import end_values
    now, ahead = (1.0, 2.0), (3.0, 6.0)
    assert end_values(now, [0.105, 0.11, *ahead], 0.105) == now
    assert end_values(now, [0.0, 0.0, *ahead], 0.105) == now
    assert end_values(now, [0.1, 0.105, *ahead], 0.105) == pytest.approx(ahead, abs=1e-12)
    assert end_values(now, [0.1, 0.105, *ahead], 0.1025) == pytest.approx((2.0, 4.0), abs=1e-12)


def test_the_frame_moves_the_prediction_s_share_of_the_load_onto_its_start():
    """crane_frame.start_followed: (y, z) − w (Ks Δs + Cs Δṡ), x untouched, nothing when the
    values are taken as given (w = 0): the arithmetic the C frame mirrors."""
    from crane_frame import start_followed
    load, sensitivity, reference = (1.0, 2.0, 3.0), (10.0, 1.0, 20.0, 100.0, 5.0, 200.0), (0.5, 0.25, 1.0, -1.0)
    start = tuple(r + d for r, d in zip(reference, (1e-3, -2e-3, 1e-2, 2e-2)))
    assert start_followed(load, 0.0, sensitivity, start, reference) == load
    y = 2.0 - 0.5 * (10.0 * 1e-3 + 1.0 * -2e-3 + 100.0 * 1e-2 + 5.0 * 2e-2)
    z = 3.0 - 0.5 * (1.0 * 1e-3 + 20.0 * -2e-3 + 5.0 * 1e-2 + 200.0 * 2e-2)
    assert start_followed(load, 0.5, sensitivity, start, reference) == pytest.approx((1.0, y, z), abs=1e-14)


def test_a_slack_cable_lets_the_payload_fly_free_and_catches_it_again():
    """Released 2 cm above its unstretched length (δ = −0.02 m) on a still girder, straight
    below the trolley: the payload falls freely (δ = δ0 + g t²/2, exact for RK4 on a parabola)
    until the cable is taut, then bounces on it; the RK4 step is cut where δ = 0 (the catch is
    located as a buffer contact is), so the energy, with the cable's ½k max(δ, 0)², is conserved
    through the catch and 2 s of bouncing at the paper's step: measured 1.26e-6 of the fall's
    m g Δ at 5 ms and 3.95e-8 at 2.5 ms (2.5e-4 and 2.4e-4 when the step was not cut)."""
    from crane_payload import PayloadModel
    params = PayloadParameters(profile=0, x_T0=6.0, theta0=0.0, phi0=0.0, k=2.5e5)
    errors = []
    for h in (0.005, 0.0025):
        model = PayloadModel(params)
        model.y[3] = -0.02
        model.follow_girder(GirderPoint())
        e0, t = model.energy, 0.0
        while model.y[3] < -1e-4:
            model.follow_girder(GirderPoint())
            model.step(t, h)
            t += h
            if model.y[3] <= 0.0:                        # a step that ends in free flight
                assert model.y[3] == pytest.approx(-0.02 + 0.5 * params.g * t * t, abs=1e-12)
                assert model.tension == 0.0 and model.cable_force == (0.0, 0.0, 0.0)
        for _ in range(int(round(2.0 / h))):            # 2 s on the cable after the catch
            model.follow_girder(GirderPoint())
            model.step(t, h)
            t += h
        errors.append(abs(model.energy - e0) / (params.m_p * params.g * 0.02))
    assert errors[0] < 5e-6 and errors[1] < errors[0] / 8, errors
