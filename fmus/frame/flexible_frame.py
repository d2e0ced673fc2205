"""FlexibleFrame: the gantry framework (3D beam FE, Newmark-β) as a co-simulation
slave (FMI 2.0 and 3.0: fmu_support.fmi2, fmu_support.fmi3).

Equations, conventions and the interface: fmus/frame/README.md and docs/model.md.
"""
import math
from typing import Sequence

from fmu_support import DefaultExperiment, ModelSlave, StepRejected, Var, missing

try:
    import numpy as np
    from crane_frame import (F_HIGH, RHO_INF, RHO_INF_HIGH, end_values, frame_from_parameters, kernel,
                             prediction_weight, riding_load, start_followed)
except ImportError as error:            # reported with the fix when initialisation ends
    np, kernel, frame_from_parameters = None, None, missing("FlexibleFrame", error)
    end_values = prediction_weight = start_followed = None
    RHO_INF = RHO_INF_HIGH = F_HIGH = math.nan     # never used: the unit cannot run without its model

_STIFFNESS = ("K_yy", "K_yz", "K_zz")
_REFERENCE = ("s_ref_v", "s_ref_w")
# the trolley unit's values it also predicts for a later time, in the order of its next_ outputs
_AHEAD = (("x_T", "m"), ("xd_T", "m/s"), ("xdd_T", "m/s2"), ("load_x", "N"), ("load_y", "N"), ("load_z", "N"),
          ("s_ref_v", "m"), ("s_ref_w", "m"))
# how the predicted load follows the girder point at the prediction's start (crane_frame.start_followed)
_SENSITIVITY = (("Ks_yy", "N/m"), ("Ks_yz", "N/m"), ("Ks_zz", "N/m"), ("Cs_yy", "N.s/m"), ("Cs_yz", "N.s/m"),
                ("Cs_zz", "N.s/m"))
# what the initial (static) state follows in initialisation mode: positions the trolley's
# place and load; velocities also its speed; accelerations and support forces its acceleration
_AT_REST = ("x_T", "load_x", "load_y", "load_z")
_MOVING = _AT_REST + ("xd_T",)
_ACCELERATING = _MOVING + ("xdd_T",)
_FOOT_OUTPUTS = [f"R{k}_{c}" for k in range(1, 5) for c in "xyz"]
# the girder's displacement at crane_frame.model.STATIONS = 5 stations, x = (k - 1) L_b / 4
_STATION_OUTPUTS = [f"girder_{c}_{k}" for k in range(1, 6) for c in "uvw"]


def _vector(prefix, unit, description, depends=_AT_REST):
    return tuple(Var(f"{prefix}_{c}", unit, description=f"{description} ({c})", depends=depends) for c in "uvw")



# parameter values → FrameModel. A FrameModel holds no state of a run (the state is passed
# explicitly), so instances with equal parameters share one: a second instance starts in
# about a millisecond instead of a modal analysis's tens. The last four are kept.
_BUILT = {}

class FlexibleFrame(ModelSlave):
    """Flexible gantry crane framework carrying a trolley on its girder."""

    description = "Gantry crane framework: 3D Euler-Bernoulli space frame, Newmark-beta, moving trolley mass"
    author = "gantry-cosim"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=20.0, step_size=0.005)

    PARAMETERS = (
        Var("L_b", "m", 12.0, "girder span"),
        Var("H_F", "m", 10.6, "girder height"),
        Var("base", "m", 6.0, "distance between the two feet of an A-frame"),
        Var("n_girder", start=24, description="girder elements", kind=int),
        Var("n_leg", start=8, description="elements per leg", kind=int),
        Var("E", "Pa", 2.1e11, "Young's modulus"),
        Var("G", "Pa", 2.1e11 / 2.6, "shear modulus"),
        Var("rho", "kg/m3", 7860.0, "density"),
        Var("girder_A", "m2", 1.51e-2, "girder area"),
        Var("girder_Iy", "m4", 8.563e-5, "girder second moment, lateral bending (weak axis)"),
        Var("girder_Iz", "m4", 2.517e-4, "girder second moment, vertical bending (strong axis)"),
        Var("girder_J", "m4", 1.85e-6, "girder torsion constant"),
        Var("leg_A", "m2", 3.45e-2, "leg area"),
        Var("leg_Iy", "m4", 1.915e-4, "leg second moment, weak axis"),
        Var("leg_Iz", "m4", 1.619e-3, "leg second moment, strong axis (sway along x)"),
        Var("leg_J", "m4", 1.539e-5, "leg torsion constant"),
        Var("clamped_feet", start=False, description="feet clamped (else pinned)", kind=bool),
        Var("zeta", "1", 0.0, "Rayleigh damping ratio at the first two natural frequencies"),
        Var("rho_inf", "1", RHO_INF, "integrator's spectral radius at infinite frequency (generalized-alpha) for the "
            "modes up to f_high: 1 is the paper's Newmark-beta (beta = 1/4, gamma = 1/2); below 1 damps modes the step "
            "does not resolve"),
        Var("rho_inf_high", "1", RHO_INF_HIGH, "the same for the modes above f_high, which a stiff rope couples to a "
            "heavy payload at frequencies a 5 ms step does not resolve; rho_inf_high = rho_inf: one scheme for all"),
        Var("f_high", "Hz", F_HIGH, "natural frequency above which a mode takes rho_inf_high"),
        Var("m_T", "kg", 50.0, "trolley mass riding on the girder"),
        Var("rigid", start=False, description="rigid frame: q = 0", kind=bool),
        Var("undeformed_start", start=False,
            description="start undeformed (else in static equilibrium under the initial inputs)", kind=bool),
        Var("n_modes", start=0, kind=int, description="reduced frame: keep the lowest n_modes modes and correct "
            "the trolley point and c_p statically for the others; 0 keeps every mode"),
        Var("compiled", start=True, kind=bool, description="pythonfmu build: step with the compiled kernel shipped "
            "in the FMU when it loads (else, and when false, with numpy: the same results to round-off); the native "
            "build always steps with the compiled C and ignores it"),
    )
    INPUTS = (
        Var("x_T", "m", 6.0, "trolley position along the girder"),
        Var("xd_T", "m/s", 0.0, "trolley speed"),
        Var("xdd_T", "m/s2", 0.0, "trolley acceleration"),
    ) + tuple(Var(f"load_{c}", "N", 0.0, f"load of the trolley unit on the girder point ({c}), apart from the "
                  "trolley's weight and vertical and lateral inertia (the frame adds them)") for c in "xyz") + tuple(
        Var(name, "N/m", 0.0, f"stiffness {name[2:]} of the load against the girder's vertical and lateral "
            "displacement: (load_y, load_z) changes by -K (s - s_ref)") for name in _STIFFNESS) + tuple(
        Var(name, "m", 0.0, f"girder displacement at which the load holds ({name[-1]})") for name in _REFERENCE) + (
        Var("values_time", "s", 0.0, "the time the trolley unit's values above hold for"),
        Var("next_time", "s", 0.0, "the time the next_ values hold for; when the values above are those of the "
            "step's start and next_time is later, the step takes the values at its end from the two (linear in "
            "time): a Jacobi host gives the frame the trolley unit's prediction, not its values a step old")) + tuple(
        Var(f"next_{name}", unit, 0.0, f"the trolley unit's {name} predicted for next_time") for name, unit in _AHEAD
    ) + tuple(Var(f"sd_ref_{c}", "m/s", 0.0, f"velocity of the girder point the trolley unit's values refer to ({c}): "
                  "with s_ref, the start of its prediction") for c in "vw") + tuple(
        Var(f"next_{name}", unit, 0.0, f"{'stiffness' if name[0] == 'K' else 'damping'} {name[3:]} of the "
            "predicted load against the girder's vertical and lateral "
            f"{'displacement' if name[0] == 'K' else 'velocity'} at the step's start: taking the prediction, "
            "(load_y, load_z) changes by -Ks (s - s_ref) - Cs (sd - sd_ref)") for name, unit in _SENSITIVITY)
    OUTPUTS = (_vector("s", "m", "girder displacement under the trolley")
               + _vector("sd", "m/s", "velocity of the girder point under the trolley", _MOVING)
               + _vector("a0", "m/s2", "girder acceleration under the trolley without the x_T-acceleration term",
                         _ACCELERATING)
               + _vector("slope", "1", "derivative of the girder displacement along x_T")
               + _vector("cp", "m", "displacement of the girder midpoint c_p")
               + (Var("energy", "J", description="frame strain + kinetic energy", depends=_AT_REST),
                  Var("dissipated", "J", description="energy dissipated by damping", depends=()),
                  Var("M_cp", "N.m", description="girder bending moment at the midpoint c_p (sagging > 0)",
                      depends=_AT_REST),
                  Var("M_trolley", "N.m", description="girder bending moment under the trolley (sagging > 0)",
                      depends=_AT_REST))
               + tuple(Var(name, "N", description=f"force of support {name[1]} on its foot ({name[-1]}); feet 1, 2 "
                           f"at x = 0, z = -base/2, +base/2; 3, 4 at x = L_b", depends=_ACCELERATING)
                       for name in _FOOT_OUTPUTS)
               + tuple(Var(name, "m", description=f"girder displacement {name[7]} at station {name[-1]}, x = "
                           f"{int(name[-1]) - 1}/4 L_b (modal part: the reduced frame's static correction, which s "
                           "and cp carry, is left out)", depends=_AT_REST) for name in _STATION_OUTPUTS))

    ON_DEMAND = ("M_cp", "M_trolley") + tuple(_FOOT_OUTPUTS) + tuple(_STATION_OUTPUTS)

    def build(self) -> None:
        key = self._snapshot(self.PARAMETERS)
        library = self.compiled_step("crane_frame", kernel, "numpy")
        model = _BUILT.pop(key, None) or frame_from_parameters(self.values, library)
        _BUILT[key] = model                           # newest last
        while len(_BUILT) > 4:
            del _BUILT[next(iter(_BUILT))]
        self.model = model
        self.state = None
        self._riding = riding_load(0.0, 0.0, 0.0, 0.0, 0.0)       # filled from the inputs each step

    def _read_inputs(self, t, h=0.0):
        """(x_T, ẋ_T, ẍ_T, load, stiffness, reference) for the end of the step from t by h, from the
        inputs (``end_values``; the prediction's part of the load on the girder's start,
        ``start_followed``)."""
        x, xd, xdd, lx, ly, lz, kyy, kyz, kzz, sv, sw, *timed = self.flat[self._input_slice]
        timed, (sdv, sdw, *sensitivity) = timed[:2 + len(_AHEAD)], timed[2 + len(_AHEAD):]
        weight, reference = prediction_weight(timed[0], timed[1], t + h), (sv, sw, sdv, sdw)
        x, xd, xdd, lx, ly, lz, sv, sw = end_values((x, xd, xdd, lx, ly, lz, sv, sw), timed, t + h)
        if weight:
            s, sd = self.point.s, self.point.sd
            lx, ly, lz = start_followed((lx, ly, lz), weight, sensitivity, (s[1], s[2], sd[1], sd[2]), reference)
        if not -0.1 <= x <= self.model.span + 0.1:
            raise StepRejected(f"x_T = {x:.6g} m at t = {t:.9g} s: the trolley left the girder "
                               f"[0, {self.model.span:g}] by more than 0.1 m")
        stiffness, reference = self._riding
        stiffness[1, 1], stiffness[1, 2], stiffness[2, 1], stiffness[2, 2] = kyy, kyz, kyz, kzz
        reference[1], reference[2] = sv, sw
        return x, xd, xdd, (lx, ly, lz), stiffness, reference

    def initialize(self) -> None:
        try:
            x, xd, xdd, load, _, _ = self._read_inputs(0.0)
        except StepRejected as error:
            raise ValueError(str(error)) from None
        self.state = self.model.initial_state(x, xd, xdd, load, undeformed=self.values["undeformed_start"])
        self.x = x
        self.point = self.model.girder_point(self.state, x, xd)
        self.energy = self.model.energy(self.state)

    def advance(self, t: float, h: float) -> None:
        x, xd, xdd, load, stiffness, reference = self._read_inputs(t, h)
        state, point = self.model.step(self.state, h, x, xd, xdd, load, stiffness, reference)
        energy = self.model.energy(state)
        if not math.isfinite(energy):                 # any non-finite η or η̇ makes it so
            raise StepRejected(f"frame state not finite at t = {t + h:.9g} s (energy = {energy!r})")
        self.state, self.point, self.energy, self.x = state, point, energy, x

    def outputs(self) -> Sequence[float]:
        p = self.point
        return np.concatenate([p.s, p.sd, p.a0, p.slope, self.model.midpoint(self.state),
                               (self.energy, self.state.dissipated)]).tolist()

    def outputs_on_demand(self) -> Sequence[float]:
        return [*self.model.bending_moments(self.state, self.point, self.x),
                *self.model.foot_forces(self.state).ravel().tolist(),
                *self.model.stations(self.state).ravel().tolist()]

    def model_state(self) -> object:
        return self.state.copy(), self.point, self.energy, self.x

    def restore_model_state(self, state: object) -> None:
        self.state, self.point, self.energy, self.x = state
        self.state = self.state.copy()

