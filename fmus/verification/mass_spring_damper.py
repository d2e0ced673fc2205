"""MassSpringDamper: the cart of the verification system (Newmark-β) as a co-simulation
slave (FMI 2.0 and 3.0: fmu_support.fmi2, fmu_support.fmi3).

Equations: coupled_oscillators/__init__.py and docs/model.md §6.
"""
from dataclasses import fields
from typing import Sequence

from coupled_oscillators import CartNewmark, OscillatorParameters
from fmu_support import DefaultExperiment, ModelSlave, StepRejected, Var

_UNITS = {"M": ("kg", "cart mass"), "k": ("N/m", "spring stiffness"), "c": ("N.s/m", "damper"),
          "F0": ("N", "drive amplitude F0 of F0 sin(Omega t)"), "Omega": ("rad/s", "drive frequency"),
          "x0": ("m", "initial position"), "v0": ("m/s", "initial velocity"),
          "k_c": ("N/m", "coupling spring to another body at x_c (0: none)"),
          "d_c": ("N.s/m", "coupling damper to another body moving at v_c (0: none)")}
_INPUTS = ("F_ext", "x_c", "v_c")


class MassSpringDamper(ModelSlave):
    """Cart on a spring and damper, driven by F0 sin(Omega t) plus an external force."""

    description = "Mass-spring-damper cart (Newmark-beta), verification system of the paper"
    author = "gantry-cosim"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.005)

    PARAMETERS = tuple(Var(f.name, _UNITS[f.name][0], f.default, _UNITS[f.name][1])
                       for f in fields(OscillatorParameters))
    INPUTS = (Var("F_ext", "N", 0.0, "external horizontal force on the cart"),
              Var("x_c", "m", 0.0, "position of the body the coupling spring ties the cart to"),
              Var("v_c", "m/s", 0.0, "velocity of that body"))
    OUTPUTS = (Var("x", "m", description="cart position", depends=()),
               Var("v", "m/s", description="cart velocity", depends=()),
               Var("a", "m/s2", description="cart acceleration", depends=_INPUTS),
               Var("energy", "J", description="kinetic + own spring energy", depends=()),
               Var("dissipated", "J", description="energy dissipated by the damper", depends=()))

    def build(self) -> None:
        params = self.checked(OscillatorParameters)
        self.model = CartNewmark(params)

    def initialize(self) -> None:
        self.model.x, self.model.v, self.model.dissipated = self.model.p.x0, self.model.p.v0, 0.0
        v = self.values
        self.model.initialize(v["F_ext"], x_c=v["x_c"], v_c=v["v_c"])

    def advance(self, t: float, h: float) -> None:
        v = self.values
        self.model.step(t, h, v["F_ext"], x_c=v["x_c"], v_c=v["v_c"])
        if abs(self.model.x) > 1e6:
            raise StepRejected(f"x = {self.model.x:.6g} m at t = {t + h:.9g} s: the cart diverged")

    def outputs(self) -> Sequence[float]:
        m = self.model
        return m.x, m.v, m.a, m.energy, m.dissipated

    def model_state(self) -> object:
        m = self.model
        return m.x, m.v, m.a, m.dissipated

    def restore_model_state(self, state: object) -> None:
        m = self.model
        m.x, m.v, m.a, m.dissipated = state
