"""FlexibleFrame: the gantry framework (3D beam FE, Newmark-β) as an FMI 2.0 CS slave.

Equations and conventions: fmus/frame/README.md and ../shared/docs/MODEL.md §2, §4.
"""
import math

import numpy as np
from crane_frame import frame_from_parameters
from fmu_support import ModelSlave, StepRejected, Var
from pythonfmu import DefaultExperiment

_INPUT_NAMES = ("x_T", "xd_T", "xdd_T", "F_c_x", "F_c_y", "F_c_z")
_VECTOR_OUTPUTS = [f"{prefix}_{c}" for prefix in ("s", "sd", "a0", "slope", "cp") for c in "uvw"]
_FOOT_OUTPUTS = [f"R{k}_{c}" for k in range(1, 5) for c in "xyz"]


def _vector(prefix, unit, description):
    return tuple(Var(f"{prefix}_{c}", unit, description=f"{description} ({c})", depends=_INPUT_NAMES)
                 for c in "uvw")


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
        Var("m_T", "kg", 50.0, "trolley mass riding on the girder"),
        Var("rigid", start=False, description="rigid frame: q = 0", kind=bool),
        Var("undeformed_start", start=False,
            description="start undeformed (else in static equilibrium under the initial inputs)", kind=bool),
        Var("trolley_x_lag", start=1, kind=int,
            description="trolley inertia along the girder: 0 all in the t+dt matrices (iterated coupling); "
                        "1 with the girder motion reported at the start of the step (trolley unit steps first: "
                        "Gauss-Seidel); 2 with the one reported a step earlier (Jacobi)"),
    )
    INPUTS = (
        Var("x_T", "m", 6.0, "trolley position along the girder"),
        Var("xd_T", "m/s", 0.0, "trolley speed"),
        Var("xdd_T", "m/s2", 0.0, "trolley acceleration"),
        Var("F_c_x", "N", 0.0, "force of the cable on the trolley (x)"),
        Var("F_c_y", "N", 0.0, "force of the cable on the trolley (y)"),
        Var("F_c_z", "N", 0.0, "force of the cable on the trolley (z)"),
    )
    OUTPUTS = (_vector("s", "m", "girder displacement under the trolley")
               + _vector("sd", "m/s", "velocity of the girder point under the trolley")
               + _vector("a0", "m/s2", "girder acceleration under the trolley without the x_T-acceleration term")
               + _vector("slope", "1", "derivative of the girder displacement along x_T")
               + _vector("cp", "m", "displacement of the girder midpoint c_p")
               + (Var("energy", "J", description="frame strain + kinetic energy", depends=_INPUT_NAMES),
                  Var("dissipated", "J", description="energy dissipated by damping", depends=_INPUT_NAMES),
                  Var("M_cp", "N.m", description="girder bending moment at the midpoint c_p (sagging > 0)",
                      depends=_INPUT_NAMES),
                  Var("M_trolley", "N.m", description="girder bending moment under the trolley (sagging > 0)",
                      depends=_INPUT_NAMES))
               + tuple(Var(name, "N", description=f"force of support {name[1]} on its foot ({name[-1]}); feet 1, 2 "
                           f"at x = 0, z = -base/2, +base/2; 3, 4 at x = L_b", depends=_INPUT_NAMES)
                       for name in _FOOT_OUTPUTS))

    ON_DEMAND = ("M_cp", "M_trolley") + tuple(_FOOT_OUTPUTS)

    def build(self):
        self.model = frame_from_parameters(self.values)
        self.state = None

    def _inputs(self, t):
        v = self.values
        x = v["x_T"]
        if not -0.1 <= x <= self.model.span + 0.1:
            raise StepRejected(f"x_T = {x:.6g} m at t = {t:.9g} s: the trolley left the girder "
                               f"[0, {self.model.span:g}] by more than 0.1 m")
        return x, v["xd_T"], v["xdd_T"], (v["F_c_x"], v["F_c_y"], v["F_c_z"])

    def initialize(self):
        if self.values["trolley_x_lag"] not in (0, 1, 2):
            raise ValueError(f"trolley_x_lag = {self.values['trolley_x_lag']!r} must be 0, 1 or 2")
        try:
            x, xd, xdd, f_c = self._inputs(0.0)
        except StepRejected as error:
            raise ValueError(str(error)) from None
        self.state = self.model.initial_state(x, xd, xdd, f_c, static=not self.values["undeformed_start"])
        self.point = self.model.trolley_point(self.state, x, xd)
        self.points = [self.point, self.point]        # reported at the last two communication points
        self.energy = self.model.energy(self.state)

    def advance(self, t, h):
        x, xd, xdd, f_c = self._inputs(t)
        lag = self.values["trolley_x_lag"]
        previous = None if lag == 0 else self.points[-lag]
        state, point = self.model.step(self.state, h, x, xd, xdd, f_c, previous)
        energy = self.model.energy(state)
        if not math.isfinite(energy):                 # any non-finite η or η̇ makes it so
            raise StepRejected(f"frame state not finite at t = {t + h:.9g} s (energy = {energy!r})")
        self.state, self.point, self.energy = state, point, energy
        self.points = [self.points[-1], point]

    def outputs(self):
        p = self.point
        values = np.concatenate([p.s, p.sd, p.a0, p.slope, self.model.midpoint(self.state)]).tolist()
        out = dict(zip(_VECTOR_OUTPUTS, values))
        out["energy"] = self.energy
        out["dissipated"] = self.state.dissipated
        return out

    def outputs_on_demand(self):
        out = dict(zip(("M_cp", "M_trolley"), self.model.bending_moments(self.state, self.point, self.values["x_T"])))
        out.update(zip(_FOOT_OUTPUTS, self.model.foot_forces(self.state).ravel().tolist()))
        return out

    def model_state(self):
        return self.state.copy(), self.point, list(self.points), self.energy

    def restore_model_state(self, state):
        self.state, self.point, points, self.energy = state
        self.state = self.state.copy()
        self.points = list(points)
