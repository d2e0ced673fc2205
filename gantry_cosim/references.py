"""Reference solutions for step-size studies, by the name a scenario's [validation] gives.

Each provider takes (scenario, step, stop) and returns a structured array with ``time`` and
columns named like the scenario's outputs ("instance.variable"). FMU instances are found by
their model name, so a scenario may call them anything.
"""
import numpy as np
from scipy.linalg import expm

from cosim_master import Scenario
from coupled_oscillators import OscillatorParameters, PendulumParameters, monolithic

from .monolithic import crane_run


def instances_of(scenario: Scenario, model_name: str) -> list:
    return [n for n, spec in scenario.fmus.items() if spec.interface.model.modelName == model_name]


def parameter_values(scenario: Scenario, model_name: str) -> tuple:
    """(instance, values) of the scenario's (first) instance of ``model_name``."""
    names = instances_of(scenario, model_name)
    if not names:
        raise KeyError(f"scenario {scenario.name} has no {model_name} FMU")
    return names[0], scenario.instance_values(names[0])


def _rename(data, mapping):
    names = ["time"] + [mapping.get(n, n) for n in data.dtype.names[1:]]
    return np.rec.fromarrays([data[n] for n in data.dtype.names], names=names)


def crane(scenario: Scenario, step: float, stop: float) -> np.ndarray:
    """Monolithic crane (gantry_cosim.monolithic) at ``step``."""
    frame, fv = parameter_values(scenario, "FlexibleFrame")
    payload, pv = parameter_values(scenario, "TrolleyPayload")
    data = crane_run(fv, pv, step, stop)
    return _rename(data, {n: n.replace("payload.", f"{payload}.", 1).replace("frame.", f"{frame}.", 1)
                          for n in data.dtype.names})


def msd_pendulum(scenario: Scenario, step: float, stop: float) -> np.ndarray:
    """RK45 at rtol 1e-11 on the verification system's monolithic equations."""
    cart, cv = parameter_values(scenario, "MassSpringDamper")
    pend, pv = parameter_values(scenario, "Pendulum")
    cart_p = OscillatorParameters(**{k: cv[k] for k in OscillatorParameters.__dataclass_fields__})
    pend_p = PendulumParameters(**{k: pv[k] for k in PendulumParameters.__dataclass_fields__})
    times = np.linspace(0.0, stop, int(round(stop / step)) + 1)
    y = monolithic(cart_p, pend_p, times)
    return np.rec.fromarrays([times, y[:, 0], y[:, 1], y[:, 2], y[:, 3]],
                             names=["time", f"{cart}.x", f"{cart}.v", f"{pend}.theta", f"{pend}.omega"])


def two_mass(scenario: Scenario, step: float, stop: float) -> np.ndarray:
    """Exact solution (matrix exponential) of two MassSpringDamper FMUs tied by their coupling."""
    names = instances_of(scenario, "MassSpringDamper")
    if len(names) != 2:
        raise KeyError("the two-mass reference needs exactly two MassSpringDamper instances")
    (a, va), (b, vb) = [(n, scenario.instance_values(n)) for n in names]
    kc, dc = va["k_c"], va["d_c"]
    A = np.array([[0, 1, 0, 0],
                  [-(va["k"] + kc) / va["M"], -(va["c"] + dc) / va["M"], kc / va["M"], dc / va["M"]],
                  [0, 0, 0, 1],
                  [kc / vb["M"], dc / vb["M"], -(vb["k"] + kc) / vb["M"], -(vb["c"] + dc) / vb["M"]]])
    x0 = np.array([va["x0"], va["v0"], vb["x0"], vb["v0"]])
    times = np.linspace(0.0, stop, int(round(stop / step)) + 1)
    phi = expm(A * step)
    states = [x0]
    for _ in times[1:]:
        states.append(phi @ states[-1])
    s = np.array(states)
    return np.rec.fromarrays([times, s[:, 0], s[:, 1], s[:, 2], s[:, 3]],
                             names=["time", f"{a}.x", f"{a}.v", f"{b}.x", f"{b}.v"])


# name → (provider, description, own order, default step as a fraction of the ladder's smallest)
REFERENCES = {
    "crane": (crane, "monolithic crane: Newmark-β + RK4 with the exchange iterated to convergence "
                     "every step (gantry_cosim.monolithic)", 1, 1 / 4),
    "msd-pendulum": (msd_pendulum, "monolithic RK45 (rtol 1e-11) of the pendulum on a mass-spring-damper", None, 1.0),
    "two-mass": (two_mass, "exact solution (matrix exponential)", None, 1.0),
}
