"""The two crane models coupled in-process (no FMI): long runs at the paper's step stay
stable under both explicit exchanges, with the girder undamped (ζ = 0), so that the energy
balance E − E0 − W_drive − W_buffer measures the coupling error alone (docs/model.md)."""
import numpy as np
import pytest

from crane_frame import FrameModel, GantryGeometry
from crane_payload import PayloadModel, PayloadParameters
from gantry_cosim.direct import DirectCrane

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
