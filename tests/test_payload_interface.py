"""What the payload unit gives the frame and takes from it: re-anchoring, the cable's
stiffness and the load on the girder (docs/model.md, "Interface"), checked against geometry,
finite differences and Newton's law for the trolley."""
import numpy as np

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
    """The payload does not move; the trolley keeps its place on the girder and goes with it."""
    for _ in range(20):
        y, old, new = random_state(), anchor(), anchor()
        moved = reanchor(P, y, old, new)
        before = positions(P, y, GirderPoint(*old), 10.6)
        after = positions(P, moved, GirderPoint(*new), 10.6)
        np.testing.assert_allclose(after[2], before[2], atol=1e-12)       # payload position
        np.testing.assert_allclose(after[3], before[3], atol=1e-12)       # payload velocity
        np.testing.assert_allclose(np.subtract(after[0], before[0]), np.subtract(new[0], old[0]), atol=1e-12)
        np.testing.assert_allclose(np.subtract(after[1], before[1]), np.subtract(new[1], old[1]), atol=1e-12)
        assert moved[0] == y[0] and moved[4] == y[4]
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
