"""The two crane models coupled in-process (no FMI): long runs at the paper's step stay
stable under both explicit exchanges, with the girder undamped (ζ = 0), so that the energy
balance E − E0 − W_drive − W_buffer measures the coupling error alone (docs/model.md)."""
import numpy as np
import pytest

from crane_frame import FrameModel, GantryGeometry
from crane_payload import PayloadModel, PayloadParameters
from gantry_cosim.crane import DirectCrane

MESH = GantryGeometry().mesh()


def energy_history(algorithm, stop, h=0.005, every=1.0, **payload):
    crane = DirectCrane(FrameModel(MESH, m_T=50.0, zeta=0.0), PayloadModel(PayloadParameters(**payload)),
                        algorithm)
    n, stride = int(round(stop / h)), int(round(every / h))
    errors = []
    for k in range(n):
        crane.step(k * h, h)
        if (k + 1) % stride == 0:
            errors.append(abs(crane.energy_error()))
    return np.array(errors)


@pytest.mark.parametrize("algorithm, bound", [("gauss-seidel", 1.0), ("jacobi", 15.0)])
def test_parked_trolley_energy_drifts_at_most_linearly(algorithm, bound):
    """Trolley parked at midspan (on a node of the girder mesh), released at θ0 = φ0 = 5°,
    no drive, 60 s at 5 ms. Before the interface of docs/model.md this diverged at 35 s
    (Gauss–Seidel) and 13 s (Jacobi). Measured |ΔE| at 60 s: 0.36 J and 9.6 J; no faster than
    linear growth (30 → 60 s ratio ≤ 2.5)."""
    e = energy_history(algorithm, 60.0, profile=0, x_T0=6.0)
    assert e.max() < bound, e.max()
    assert e[59] <= 2.5 * max(e[29], 1e-3), (e[29], e[59])


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_a_fast_trolley_under_a_heavy_payload_keeps_its_energy(algorithm):
    """5000 kg on 10 m of the paper's cable, parked, 30 s at 5 ms: the 50 kg trolley swings at
    up to 8.6 m/s under the payload, so the girder's a⁰ and slope change within a step. The
    payload's outputs at the step's end use them extrapolated there (model.extrapolated);
    with the ones held from the step's start the energy error grew by first order (measured
    |ΔE| at 30 s: 4.14 J under Gauss–Seidel, 8.09 J under Jacobi; halving with the step). Bound
    0.5 J, about 3x what is measured with them (0.141 J and 0.181 J; the monolithic reference,
    the exchange converged every step: 0.015 J at 40 s)."""
    e = energy_history(algorithm, 30.0, profile=0, x_T0=6.0, m_p=5000.0, l_p=10.0)
    assert e.max() < 0.5, e.max()


def test_jacobi_with_held_inputs_runs_a_steel_rope_as_gauss_seidel_does():
    """1e7 N/m (1 m of 16 mm steel rope), 1200 kg, parked, 20 s at 5 ms under Jacobi: the frame
    takes the payload's prediction moved onto its own girder point at the step's start
    (next_Ks_*, next_Cs_*). Without that move this diverged (measured 3.7 J at 10 s, 1.6e3 J at
    20 s); with it 0.083 J at most, Gauss–Seidel 0.081 J. Bound 0.5 J: 6x that, 3000x below the
    divergence."""
    jacobi = energy_history("jacobi", 20.0, profile=0, x_T0=6.0, k=1e7)
    seidel = energy_history("gauss-seidel", 20.0, profile=0, x_T0=6.0, k=1e7)
    assert jacobi.max() < 0.5 and seidel.max() < 0.5, (jacobi.max(), seidel.max())


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_the_in_process_coupling_is_the_two_fmu_run(fmus, algorithm):
    """DirectCrane (the numpy models with the exchange of gantry_cosim.crane, the one copy the
    monolithic reference and the benchmark use) against the two native FMUs under the master,
    the paper's 12 m case, 20 s at 5 ms: every compared column within 1e-10 of its range. The
    two differ only in summation order (C against numpy/BLAS): test_native.py and
    test_kernels.py measure 1e-12–7e-11 of range for that, so 1e-10 leaves room for nothing else."""
    from cosim_master import load_scenario, run
    from crane_frame import frame_from_parameters
    from crane_payload import payload_from_parameters
    from gantry_cosim.options import SCENARIOS
    from gantry_cosim.references import parameter_values

    scenario = load_scenario(SCENARIOS / "paper" / "bang-bang-12m.toml", algorithm=algorithm)
    result = run(scenario)
    assert result.completed, result.error
    _, fv = parameter_values(scenario, "FlexibleFrame")
    _, pv = parameter_values(scenario, "TrolleyPayload")
    crane = DirectCrane(frame_from_parameters(fv), payload_from_parameters(pv), algorithm, fv["undeformed_start"])
    sim = scenario.simulation
    rows = [[crane.payload.y[1], crane.payload.y[2], crane.payload.y[0], crane.frame.midpoint(crane.state)[1]]]
    for k in range(sim.steps):
        crane.step(sim.start + k * sim.step, sim.step)
        rows.append([crane.payload.y[1], crane.payload.y[2], crane.payload.y[0], crane.frame.midpoint(crane.state)[1]])
    direct = np.array(rows)
    for i, column in enumerate(("payload.theta", "payload.phi", "payload.x_T", "frame.cp_v")):
        master = result.data[column]
        scale = np.ptp(master)
        worst = np.max(np.abs(direct[:, i] - master)) / scale
        assert worst <= 1e-10, (column, worst)
