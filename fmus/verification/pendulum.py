"""Pendulum: the pendulum of the verification system (RK4) as a co-simulation
slave (FMI 2.0 and 3.0: fmu_support.fmi2, fmu_support.fmi3).

Equations: coupled_oscillators/__init__.py and docs/model.md §6.
"""
from dataclasses import fields
from typing import Sequence

from coupled_oscillators import PendulumParameters, PendulumRK4
from fmu_support import DefaultExperiment, ModelSlave, StepRejected, Var

_UNITS = {"m": ("kg", "bob mass"), "l": ("m", "rod length"), "g": ("m/s2", "gravitational acceleration"),
          "theta0": ("rad", "initial angle"), "omega0": ("rad/s", "initial angular velocity")}


class Pendulum(ModelSlave):
    """Pendulum on a horizontally accelerated pivot; outputs the rod's pull on the pivot."""

    description = "Pendulum on a moving pivot (RK4), verification system of the paper"
    author = "gantry-cosim"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.005)

    PARAMETERS = tuple(Var(f.name, _UNITS[f.name][0], f.default, _UNITS[f.name][1])
                       for f in fields(PendulumParameters)) + (
        Var("max_step", "s", 0.0, "largest internal RK4 step; <= 0: the communication step"),)
    INPUTS = (Var("a_pivot", "m/s2", 0.0, "horizontal pivot (cart) acceleration"),)
    OUTPUTS = (Var("theta", "rad", description="angle from the downward vertical", depends=()),
               Var("omega", "rad/s", description="angular velocity", depends=()),
               Var("F_x", "N", description="horizontal force of the rod on the pivot", depends=("a_pivot",)))

    def build(self) -> None:
        params = self.checked(PendulumParameters)
        self.model = PendulumRK4(params, self.values["max_step"])

    def initialize(self) -> None:
        self.model.theta, self.model.omega = self.model.p.theta0, self.model.p.omega0
        self.a_pivot = self.values["a_pivot"]

    def advance(self, t: float, h: float) -> None:
        self.a_pivot = self.values["a_pivot"]          # the pull is reported for this step's pivot motion
        self.model.step(h, self.a_pivot)
        if abs(self.model.omega) > 1e6:
            raise StepRejected(f"omega = {self.model.omega:.6g} rad/s at t = {t + h:.9g} s: diverged")

    def outputs(self) -> Sequence[float]:
        m = self.model
        return m.theta, m.omega, m.pull(self.a_pivot)

    def model_state(self) -> object:
        return self.model.theta, self.model.omega, self.a_pivot

    def restore_model_state(self, state: object) -> None:
        self.model.theta, self.model.omega, self.a_pivot = state
