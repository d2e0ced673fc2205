"""AntiSwayController: trolley positioning with anti-sway (crane_control) as a co-simulation
slave (FMI 2.0 and 3.0: fmu_support.fmi2, fmu_support.fmi3).

The controller samples at its own period, design_step: at the first doStep at or after each
sample time it computes the force from the inputs at t and holds it for design_step (a larger
communication step: for that step, with a warning). Stepped before the payload (Gauss-Seidel,
controller first) the payload drives with it over the same step, a sampled controller with a
zero-order hold and no delay; a host's tiny last step (accumulated time) resamples nothing.
Equations and the tuning rule: crane_control/__init__.py; README.md beside this file.
"""
from dataclasses import fields
from typing import Sequence

from fmu_support import DefaultExperiment, ModelSlave, Var, missing

from crane_control import ControllerParameters

try:
    from crane_control.law import AntiSwayLaw
except ImportError as error:            # reported with the fix when initialisation ends
    AntiSwayLaw = missing("AntiSwayController", error)

_DESCRIPTIONS = {
    "m_T": ("kg", "trolley mass of the tuning model"), "m_p": ("kg", "payload mass of the tuning model"),
    "l": ("m", "cable length of the tuning model"), "g": ("m/s2", "gravitational acceleration"),
    "x_start": ("m", "start of the move"), "x_target": ("m", "target position"),
    "t_start": ("s", "start time of the move"), "move_time": ("s", "duration of the unshaped reference move"),
    "max_position_error": ("m", "LQR (Bryson): allowed position error"),
    "max_speed_error": ("m/s", "LQR (Bryson): allowed speed error"),
    "max_swing": ("rad", "LQR (Bryson): allowed swing angle"),
    "max_swing_rate": ("rad/s", "LQR (Bryson): allowed swing rate"),
    "f_max": ("N", "force limit (saturation)"),
    "design_step": ("s", "sampling step the gains are designed for; run at it or below"),
}
_INPUTS = ("x_T", "xd_T", "theta", "theta_d")
# a sample is due at a communication point within this of its time [s, relative to max(1, |t|)]:
# hosts that accumulate time arrive a few ulps early
_DUE = 1e-9


def _parameter(field):
    if field.name == "shaping":
        return Var("shaping", start=field.default, kind=int, description="reference shaping: 0 none, 1 ZV, 2 ZVD")
    if field.name == "sway_feedback":
        return Var("sway_feedback", start=field.default, kind=bool,
                   description="feed back theta and theta_d (LQR); else PD on x_T and xd_T only")
    unit, description = _DESCRIPTIONS[field.name]
    return Var(field.name, unit, field.default, description)


class AntiSwayController(ModelSlave):
    """Trolley positioning (feedforward + discrete LQR) with optional ZV/ZVD input shaping."""

    description = "Anti-sway trolley positioning controller (LQR tuned on the rigid pendulum), drives f_x"
    author = "gantry-cosim"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=25.0, step_size=0.005)

    PARAMETERS = tuple(_parameter(f) for f in fields(ControllerParameters))
    INPUTS = (Var("x_T", "m", 1.0, "trolley position"), Var("xd_T", "m/s", 0.0, "trolley speed"),
              Var("theta", "rad", 0.0, "in-plane swing angle"), Var("theta_d", "rad/s", 0.0, "rate of theta"))
    OUTPUTS = (Var("f_x", "N", description="drive force for the step just taken (saturated)", depends=_INPUTS),
               Var("f_wanted", "N", description="drive force before saturation", depends=_INPUTS),
               Var("x_ref", "m", description="reference position (shaped)", depends=()))

    def build(self) -> None:
        params = self.checked(ControllerParameters)
        self.model = AntiSwayLaw(params)

    def _control(self, t, hold):
        """Sample the inputs at t: the force held over [t, t + hold]."""
        v = self.values
        self.force = self.model.force(t, hold, *(v[n] for n in _INPUTS))
        self.next_sample = t + hold

    def initialize(self) -> None:
        self._warned = False
        self._control(self._time, self.model.p.design_step)
        self.next_sample = self._time                  # the first doStep samples again, at its own point

    def advance(self, t: float, h: float) -> None:
        period = self.model.p.design_step
        if h > period * (1 + 1e-9) and not self._warned:
            self._warned = True
            self.warn(f"step h = {h:g} s exceeds design_step = {period:g} s: the gains were designed for the "
                      "smaller step and the loop may be unstable")
        if t >= self.next_sample - _DUE * max(1.0, abs(t)):
            self._control(t, max(h, period))         # a sample every design_step, held in between

    def outputs(self) -> Sequence[float]:
        r, wanted = self.model.last
        return self.force, wanted, r

    def model_state(self) -> object:
        return self.force, self.model.last, self.next_sample, self._warned

    def restore_model_state(self, state: object) -> None:
        self.force, self.model.last, self.next_sample, self._warned = state
