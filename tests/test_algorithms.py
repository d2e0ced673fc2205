"""Algorithms on mock slaves (no FMU): errors against the exact solution of a two-mass
oscillator and the convergence orders theory gives."""
import numpy as np
import pytest
from scipy.linalg import expm

from cosim_master.running.algorithms import GaussSeidel, Iterative, Jacobi
from cosim_master.running.session import recorded_reader
from cosim_master.running.stepping import StepLoop
from cosim_master.results.recording import memory_recorder
from cosim_master.scenario.model import Iteration, Simulation
from cosim_master.running.system import CoupledSystem, lagrange
from mock_units import two_mass_oscillator

T = 2.0


def simulate(algorithm, h, p, order=("a", "b")):
    units, connections, A, x0 = two_mass_oscillator()
    system = CoupledSystem(units, connections, order, extrapolation=p)
    system.commit(0.0, {n: system.read(n) for n in system.outputs})
    recorder = memory_recorder(["a.x1", "b.x2"], recorded_reader(units, ["a.x1", "b.x2"]))
    recorder.record(0.0)
    sim = Simulation(start=0.0, stop=T, step=h)
    loop = StepLoop(system, algorithm, recorder, sim)
    loop.run()
    iterations = loop.iterations
    data = recorder.result()
    exact = np.array([(expm(A * t) @ x0)[0] for t in data["time"]])
    return np.max(np.abs(data["a.x1"] - exact)), iterations


def orders(algorithm, p, steps=(0.004, 0.002, 0.001)):
    errors = [simulate(algorithm, h, p)[0] for h in steps]
    return np.log2(np.array(errors[:-1]) / np.array(errors[1:])), errors


@pytest.mark.parametrize("make, p, expected", [
    (Jacobi, 0, 1), (Jacobi, 1, 2), (Jacobi, 2, 2),
    (GaussSeidel, 0, 1), (GaussSeidel, 1, 2),
])
def test_convergence_orders_match_theory(make, p, expected):
    """Held inputs: order 1 with constant extrapolation, 2 with linear; quadratic extrapolation
    evaluated at the step midpoint still gives 2 (docs/model.md §4)."""
    observed, errors = orders(make(), p)
    assert np.all(np.abs(observed - expected) < 0.25), (observed, errors)


def test_iterative_coupling_converges_to_the_small_step_answer():
    """Each step is iterated to a fixed point (more than one iteration per step), and the
    result converges to the exact solution: order 1 with end-of-step inputs (p = 0, an
    implicit exchange), order 2 with midpoint inputs (p = 1)."""
    it = Iterative(Iteration(abs_tol=1e-13, rel_tol=1e-12, max_iterations=50))
    for p, expected in ((0, 1), (1, 2)):
        observed, errors = orders(it, p)
        assert np.all(np.abs(observed - expected) < 0.25), (p, observed, errors)
    error, iterations = simulate(it, 0.001, 1)
    assert error < 2e-5 and iterations > 2 * int(T / 0.001)


def test_iterative_with_constant_relaxation_reaches_the_same_fixed_point():
    aitken = simulate(Iterative(Iteration(abs_tol=1e-13, rel_tol=1e-12)), 0.002, 1)[0]
    constant = simulate(Iterative(Iteration(abs_tol=1e-13, rel_tol=1e-12, max_iterations=200,
                                            relaxation=0.5)), 0.002, 1)[0]
    assert constant == pytest.approx(aitken, rel=1e-6)


def test_gauss_seidel_order_changes_the_answer_but_not_the_order():
    """Which slave goes first changes the error by more than round-off, and both orders stay
    first order with held inputs."""
    a = simulate(GaussSeidel(), 0.002, 0, order=("a", "b"))[0]
    b = simulate(GaussSeidel(), 0.002, 0, order=("b", "a"))[0]
    assert abs(a - b) > 1e-3 * max(a, b)
    for order in (("a", "b"), ("b", "a")):
        errors = [simulate(GaussSeidel(), h, 0, order=order)[0] for h in (0.004, 0.002, 0.001)]
        observed = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
        assert np.all(np.abs(observed - 1.0) < 0.25), (order, observed)


def test_lagrange_extrapolation_is_exact_for_polynomials():
    times = [0.0, 0.1, 0.2]
    values = [np.array([t**2 - 3 * t + 1.0]) for t in times]
    assert lagrange(times, values, 0.25)[0] == pytest.approx(0.25**2 - 0.75 + 1.0, rel=1e-12)


def test_a_connection_can_hold_its_input_while_the_others_extrapolate():
    """Per-connection order: velocities held (0), positions linear (1) → the held ones limit
    the order to 1, and the result differs from both uniform choices."""
    from mock_units import two_mass_oscillator
    units, connections, A, x0 = two_mass_oscillator()
    for c in connections:
        if c.source[1].startswith("v"):
            c.extrapolation = 0

    def run(h, conns, p):
        units, _, A, x0 = two_mass_oscillator()
        system = CoupledSystem(units, conns, ("a", "b"), extrapolation=p)
        system.commit(0.0, {n: system.read(n) for n in system.outputs})
        recorder = memory_recorder(["a.x1"], recorded_reader(units, ["a.x1"]))
        recorder.record(0.0)
        StepLoop(system, Jacobi(), recorder, Simulation(start=0.0, stop=T, step=h)).run()
        data = recorder.result()
        exact = np.array([(expm(A * t) @ x0)[0] for t in data["time"]])
        return np.max(np.abs(data["a.x1"] - exact))

    mixed = [run(h, connections, 1) for h in (0.002, 0.001)]
    uniform = run(0.002, two_mass_oscillator()[1], 1)
    held = run(0.002, two_mass_oscillator()[1], 0)
    assert np.log2(mixed[0] / mixed[1]) == pytest.approx(1.0, abs=0.25)
    assert mixed[0] not in (uniform, held)


@pytest.mark.parametrize("sweep", ["jacobi", "gauss-seidel"])
def test_quasi_newton_reaches_the_same_fixed_point_in_two_iterations(sweep):
    """IQN-ILS with reuse: on this linear problem the secant pairs of earlier steps give the
    interface Jacobian, so a step needs one update and one check (measured 2.00 per step;
    Aitken 4.0-5.0, a constant 0.5 about 33)."""
    def run(relaxation):
        options = Iteration(abs_tol=1e-13, rel_tol=1e-12, max_iterations=200, relaxation=relaxation, sweep=sweep)
        error, iterations = simulate(Iterative(options), 0.002, 1)
        return error, iterations / int(T / 0.002)
    (newton, per_step), (aitken, aitken_per_step) = run("iqn-ils"), run("aitken")
    assert newton == pytest.approx(aitken, rel=1e-6)
    assert per_step <= 2.1 < aitken_per_step
