"""TrolleyPayload: trolley, elastic hoist cable and 3D payload (RK4) as a co-simulation
slave (FMI 2.0 and 3.0: fmu_support.fmi2, fmu_support.fmi3).

Equations, conventions and the interface: fmus/payload/README.md and docs/model.md.
"""
from dataclasses import fields
from typing import Sequence

from crane_payload import GirderPoint, PayloadParameters, StepFailure, kernel, payload_from_parameters
from fmu_support import DefaultExperiment, ModelSlave, StepRejected, Var

_GIRDER_INPUTS = {"s": ("m", "girder displacement under the trolley"), "sd": ("m/s", "its velocity"),
                  "a0": ("m/s2", "its acceleration without the x_T-acceleration term"),
                  "slope": ("1", "its derivative along x_T")}
_GIRDER = tuple(f"{prefix}_{c}" for prefix in _GIRDER_INPUTS for c in "uvw")
_DESCRIPTIONS = {
    "m_T": ("kg", "trolley mass"), "m_p": ("kg", "payload mass"), "l_p": ("m", "unstretched cable length"),
    "k": ("N/m", "cable stiffness"), "g": ("m/s2", "gravitational acceleration"),
    "theta0": ("rad", "initial in-plane swing angle"), "phi0": ("rad", "initial out-of-plane swing angle"),
    "delta0": ("m", "initial cable stretch; < 0: static stretch m_p g cos(theta0) cos(phi0) / k"),
    "x_T0": ("m", "initial trolley position"),
    "bb_distance": ("m", "bang-bang: rigid-body travel distance"), "bb_start": ("s", "bang-bang: start time"),
    "bb_pulse": ("s", "bang-bang: duration of each of the two pulses"),
    "hm_amplitude": ("N", "harmonic: force amplitude F0"), "hm_ratio": ("1", "harmonic: Omega / sqrt(g / l_p)"),
    "x_min": ("m", "left end buffer position"), "x_max": ("m", "right end buffer position"),
    "k_b": ("N/m", "end buffer stiffness"), "c_b": ("N.s/m", "end buffer damping"),
    "max_step": ("s", "largest internal RK4 step; <= 0: the communication step; shorter where the cable's "
                 "stretching needs it (omega h <= 0.3; <= 1 where omega H > 1)"),
}


def _parameter(field):
    if field.name == "profile":
        return Var("profile", start=field.default, kind=int,
                   description="drive force: 0 input f_x, 1 bang-bang, 2 harmonic")
    unit, description = _DESCRIPTIONS[field.name]
    return Var(field.name, unit, field.default, description)


def _state_output(name, unit, description):
    return Var(name, unit, description=description, depends=())


_STIFFNESS = ("K_yy", "K_yz", "K_zz")
_LOAD_DEPENDS = ("f_x", "a0_u", "a0_v", "a0_w", "slope_u", "slope_v", "slope_w")   # through xdd_T and a0_x
# the values predicted for the next step's end (model.look_ahead), in this order
# (name, unit, what it follows in initialisation mode: the current value's dependencies)
_AHEAD = (("x_T", "m", ()), ("xd_T", "m/s", ()), ("xdd_T", "m/s2", ("f_x",) + _GIRDER[6:]),
          ("load_x", "N", _LOAD_DEPENDS), ("load_y", "N", ()), ("load_z", "N", ()), ("s_ref_v", "m", ("s_v",)),
          ("s_ref_w", "m", ("s_w",)))
# how the predicted load follows the girder point at the prediction's start (model.start_sensitivity)
_SENSITIVITY = (("Ks_yy", "N/m"), ("Ks_yz", "N/m"), ("Ks_zz", "N/m"), ("Cs_yy", "N.s/m"), ("Cs_yz", "N.s/m"),
                ("Cs_zz", "N.s/m"))




class TrolleyPayload(ModelSlave):
    """Trolley on the girder, elastic cable and payload swinging in two angles."""

    description = "Gantry crane trolley, elastic hoist cable and 3D payload on a moving girder point (RK4)"
    author = "gantry-cosim"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=20.0, step_size=0.005)

    PARAMETERS = tuple(_parameter(f) for f in fields(PayloadParameters)) + (
        Var("H_F", "m", 10.6, "girder height (absolute payload position only)"),
        Var("compiled", start=True, kind=bool, description="pythonfmu build: step with the compiled kernel shipped "
            "in the FMU when it loads (else, and when false, in Python: the same state bit for bit); the native "
            "build always steps with the compiled C and ignores it"),)
    INPUTS = (Var("f_x", "N", 0.0, "drive force on the trolley (profile 0)"),) + tuple(
        Var(f"{prefix}_{c}", unit, 0.0, f"{what} ({c})")
        for prefix, (unit, what) in _GIRDER_INPUTS.items() for c in "uvw")
    OUTPUTS = (
        _state_output("x_T", "m", "trolley position along the girder"),
        _state_output("xd_T", "m/s", "trolley speed"),
        Var("xdd_T", "m/s2", description="trolley acceleration", depends=("f_x",) + _GIRDER[6:]),
    ) + tuple(Var(f"load_{c}", "N", depends=_LOAD_DEPENDS if c == "x" else (),
                  description=f"load of this unit on the girder point ({c}): the cable's pull, and along x the "
                  "trolley's inertia (so the drive and buffer reactions), without the trolley's weight and "
                  "vertical and lateral inertia, which ride with the girder") for c in "xyz") + tuple(
        _state_output(name, "N/m", f"stiffness {name[2:]} of the load against the girder's vertical and lateral "
                      "displacement at the step's end, the payload following the girder over the step (dynamic "
                      "stiffness): (load_y, load_z) changes by -K (s - s_ref)")
        for name in _STIFFNESS) + tuple(
        Var(f"s_ref_{c}", "m", depends=(f"s_{c}",),
            description=f"girder displacement under the trolley that the state and the load refer to ({c})")
        for c in "vw") + (
        _state_output("F_c_x", "N", "force of the cable on the trolley (x)"),
        _state_output("F_c_y", "N", "force of the cable on the trolley (y)"),
        _state_output("F_c_z", "N", "force of the cable on the trolley (z)"),
        _state_output("theta", "rad", "in-plane swing angle"),
        _state_output("phi", "rad", "out-of-plane swing angle"),
        _state_output("delta", "m", "cable stretch"),
        _state_output("theta_d", "rad/s", "rate of theta"),
        _state_output("phi_d", "rad/s", "rate of phi"),
        _state_output("delta_d", "m/s", "rate of delta"),
        _state_output("tension", "N", "cable tension k delta"),
        Var("f_drive", "N", description="drive force applied over the last step", depends=("f_x",)),
        _state_output("buffer_force", "N", "end-buffer force on the trolley"),
        Var("p_x", "m", description="payload position (x)", depends=("s_u",)),
        Var("p_y", "m", description="payload position (y)", depends=("s_v",)),
        Var("p_z", "m", description="payload position (z)", depends=("s_w",)),
        Var("energy", "J", description="trolley + payload + cable energy, heights from the initial configuration",
            depends=_GIRDER[3:6]),
        _state_output("drive_work", "J", "work of the drive force"),
        _state_output("buffer_work", "J", "work of the end-buffer forces"),
        _state_output("values_time", "s", "the time the outputs hold for (the end of the latest step)"),
        _state_output("next_time", "s", "the time the next_ outputs are predicted for (the end of a next step as long "
                      "as the latest; values_time before the first step or when the prediction is refused)"),
    ) + tuple(Var(f"next_{name}", unit, depends=depends,
                  description=f"{name} predicted for next_time (the next step taken from the predicted girder point "
                  "with the held girder acceleration and input force, the girder's acceleration and slope "
                  "extrapolated to its end): a frame stepped with this unit's values of its step's start takes "
                  "these") for name, unit, depends in _AHEAD) + tuple(
        Var(f"sd_ref_{c}", "m/s", depends=(f"sd_{c}",),
            description=f"velocity of the girder point the state and the load refer to ({c}): with s_ref, the start "
            "of the prediction") for c in "vw") + tuple(
        _state_output(f"next_{name}", unit, f"{'stiffness' if name[0] == 'K' else 'damping'} {name[3:]} of the "
                      "predicted load (next_load_y, next_load_z) against the girder's vertical and lateral "
                      f"{'displacement' if name[0] == 'K' else 'velocity'} at values_time, the end displacement "
                      "held: it changes by -Ks (s - s_ref) - Cs (sd - sd_ref); a frame that takes the prediction "
                      "takes it along the girder it starts from (0 before the first step)")
        for name, unit in _SENSITIVITY)

    def build(self) -> None:
        library = self.compiled_step("crane_payload", kernel, "Python")
        self.model = payload_from_parameters(self.values, library)      # raises ValueError naming bad values
        self.reported = 0
        first = self._references[_GIRDER[0]]
        self._girder_slice = slice(first, first + len(_GIRDER))

    def _girder(self):
        s_u, s_v, s_w, sd_u, sd_v, sd_w, a_u, a_v, a_w, sl_u, sl_v, sl_w = self.flat[self._girder_slice]
        return GirderPoint((s_u, s_v, s_w), (sd_u, sd_v, sd_w), (a_u, a_v, a_w), (sl_u, sl_v, sl_w))

    def initialize(self) -> None:
        m = self.model
        m.f_input = self.values["f_x"]
        m.f_drive = m.initial_force(0.0)
        m.start(self._girder())

    def advance(self, t: float, h: float) -> None:
        m = self.model
        m.f_input = self.values["f_x"]
        try:
            m.follow_girder(self._girder())
            m.step(t, h)
        except StepFailure as error:
            raise StepRejected(str(error)) from None
        self._report_contacts()

    def _report_contacts(self):
        for contact in self.model.contacts.events[self.reported:]:
            if not contact.released:
                return
            side = "right (x_max)" if contact.side > 0 else "left (x_min)"
            self.warn(f"trolley met the {side} end buffer at t = {contact.start:.6g} s, "
                     f"peak compression {contact.peak * 1e3:.3g} mm")
            self.reported += 1

    def outputs(self) -> Sequence[float]:
        m = self.model
        y, point = m.y, m.anchor[0]
        xdd, lx, ly, lz, kyy, kyz, kzz, fx, fy, fz, tension, buffer, px, py, pz, energy = m.observables()
        now = (y[0], y[4], xdd, lx, ly, lz, point[1], point[2])
        at = self._time if m.before is None else m.before[1] + m.before[2]
        ahead = (at + m.before[2], *m.ahead) if m.ahead is not None else (at, *now)
        sensitivity = m.sensitivity if m.ahead is not None and m.sensitivity is not None else ((0.0,) * 3,) * 2
        return (y[0], y[4], xdd, lx, ly, lz, kyy, kyz, kzz, point[1], point[2], fx, fy, fz, y[1], y[2], y[3], y[5],
                y[6], y[7], tension, m.f_drive, buffer, px, py, pz, energy, y[8], y[9], at, *ahead,
                *m.anchor[1][1:], *sensitivity[0], *sensitivity[1])

    def model_state(self) -> object:
        return self.model.state(), self.reported

    def restore_model_state(self, state: object) -> None:
        model, self.reported = state
        self.model.set_state(model)
