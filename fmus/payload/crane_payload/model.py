"""The trolley–payload unit: state, one communication step, checks and outputs."""
import ctypes
from dataclasses import dataclass, replace
from math import isfinite, sin

from .dynamics import (Drive, GirderPoint, PayloadParameters, buffer_force, cable_force, cable_stiffness,
                       derivatives, energy, girder_load, positions, reanchor, tension)
from .integrator import Contacts, advance, bang_bang
from .kernel import CompiledPayload


@dataclass
class PayloadState:
    """The unit's complete state: y = (x_T, θ, φ, δ, their rates, drive work, buffer work), the
    girder point held over the step, the anchor (s, ṡ) the state refers to, the input and
    applied drive forces [N], the buffer contacts, the height datum of the energy and whether
    the first step was taken; ``before`` = (state, t, h) of the latest step's start,
    ``stiffness`` its dynamic stiffness (K_yy, K_yz, K_zz) [N/m] (``dynamic_stiffness``),
    ``ahead`` the values predicted for the next step's end (``look_ahead``), ``sensitivity``
    how their load follows the girder point at their step's start (``start_sensitivity``) and
    ``ending`` the girder's a⁰ and s' at the step's end (``extrapolated``; None: the held ones)."""
    y: list
    girder: GirderPoint
    anchor: tuple
    f_input: float
    f_drive: float
    contacts: Contacts
    datum: tuple
    started: bool
    before: tuple | None = None
    stiffness: tuple | None = None
    ahead: tuple | None = None
    ending: tuple | None = None
    sensitivity: tuple | None = None


class StepFailure(Exception):
    """A step produced a state the model must not continue from (message names the value)."""


class PayloadModel:
    """Trolley on the girder, elastic cable, payload swinging in θ and φ (docs/model.md).

    ``height`` is the girder height H_F [m] (used for absolute positions only).
    The girder motion (a ``GirderPoint``, the frame's values at the start of a step) and the
    input drive force are held over a step: the trolley point moves with the held a⁰ and s'.
    ``anchor`` = (s, ṡ) is the girder point the state refers to: after a step, the one the
    held motion predicts; ``take_girder`` moves the state onto the frame's reported point.
    ``library``: the compiled step (kernel.c loaded, ``kernel.declare``d), None for Python (the reference).
    """

    def __init__(self, params=None, height=10.6, library=None):
        self.p = params or PayloadParameters()
        problems = self.p.problems()
        if problems:
            raise ValueError("; ".join(problems))
        self.height = height
        self.kernel = None if library is None else CompiledPayload(library, self.p)
        p = self.p
        delta0 = p.static_stretch if p.delta0 < 0 else p.delta0
        self.y = [p.x_T0, p.theta0, p.phi0, delta0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        self.girder = GirderPoint()
        self.anchor = (self.girder.s, self.girder.sd)
        self.f_input = 0.0
        self.f_drive = self.initial_force(0.0)
        self.contacts = Contacts()
        self.datum = (0.0, 0.0)
        self.before = self.dynamic = self.ahead = self.ending = self.sensitivity = None
        self.start(self.girder)

    def initial_force(self, t: float) -> float:
        p = self.p
        if p.profile == Drive.BANG_BANG:
            return bang_bang(p, t)
        if p.profile == Drive.HARMONIC:
            return p.hm_amplitude * sin(p.hm_ratio * p.omega_n * t)
        return self.f_input

    def start(self, girder: GirderPoint) -> None:
        """Take the initial girder point as it is: θ0, φ0, δ0 are measured from it; heights
        are measured from this configuration. Until the first step, a newer girder point
        replaces it the same way (a host may set the inputs only after initialisation)."""
        self.girder = girder
        self.anchor = (girder.s, girder.sd)
        r_t, _, r_p, _ = positions(self.p, self.y, self.girder, self.height)
        self.datum = (r_t[1], r_p[1])
        self.started = False

    def take_girder(self, girder: GirderPoint) -> None:
        """Hold ``girder`` over the next step, the state moved onto its point (payload unmoved)."""
        if not self.started:
            self.start(girder)
            self.started = True
            return
        anchor = (girder.s, girder.sd)
        if anchor != self.anchor:
            self.y = _reanchored(self.p, self.y, self.anchor, anchor, self.kernel)
            self.anchor = anchor
        self.girder = girder

    def follow_girder(self, girder: GirderPoint) -> None:
        """The coupled unit's take_girder: first the latest step is taken again along the girder
        path the frame reported (``corrected``), then ``take_girder``. Raises StepFailure."""
        if self.before is not None and self.started:
            new = corrected(self.p, self.before, self.y, girder, self.kernel)
            self.y, self.anchor, self.f_drive, self.contacts = new.y, new.anchor, new.f_drive, new.contacts
        self.take_girder(girder)

    def step(self, t: float, h: float, coupled: bool = True) -> None:
        """Advance from t by h [s] (``step_state``); raise StepFailure (state unchanged). With
        ``coupled`` (the FMU's step) also what the unit gives a frame stepped beside it: the
        step's start for ``follow_girder``, its dynamic stiffness, the girder's a⁰ and s' at the
        step's end, the prediction of the next and how it follows the girder point at its start
        (nine more passes); without (the monolithic reference, which sets the girder's end
        values itself), none of them."""
        start, prior = self.state(copy=False), self.before
        new = step_state(self.p, start, t, h, self.kernel)
        self.y, self.anchor, self.f_drive, self.contacts = new.y, new.anchor, new.f_drive, new.contacts
        self.before = self.dynamic = self.ahead = self.ending = self.sensitivity = None
        if coupled:
            self.before = (replace(start, before=None), t, h)
            self.dynamic = dynamic_stiffness(self.p, start, new, t, h, self.kernel)
            self.ending = extrapolated(start.girder, prior, h)
            later = extrapolated(start.girder, prior, 2.0 * h)
            self.ahead = look_ahead(self.p, new, t + h, h, self.kernel, later)
            if self.ahead is not None:
                self.sensitivity = start_sensitivity(self.p, self.before, new, self.ahead, later, self.kernel)

    def state(self, copy: bool = True) -> "PayloadState":
        """Everything a step changes: an independent copy (for rollback), or with
        ``copy=False`` a view for ``step_state``, which changes nothing it is given."""
        y, contacts = (list(self.y), self.contacts.copy()) if copy else (self.y, self.contacts)
        return PayloadState(y, self.girder, self.anchor, self.f_input, self.f_drive, contacts, self.datum, self.started,
                            self.before, self.dynamic, self.ahead, self.ending, self.sensitivity)

    def set_state(self, state: "PayloadState") -> None:
        """Continue from ``state`` (which stays unchanged)."""
        self.y, self.contacts = list(state.y), state.contacts.copy()
        self.girder, self.anchor, self.datum, self.started = state.girder, state.anchor, state.datum, state.started
        self.f_input, self.f_drive = state.f_input, state.f_drive
        self.before, self.dynamic, self.ahead, self.ending = state.before, state.stiffness, state.ahead, state.ending
        self.sensitivity = state.sensitivity

    # --- outputs -------------------------------------------------------------------------
    @property
    def acceleration(self) -> float:
        """ẍ_T [m/s²] at the current state on the girder ``point`` with the applied force."""
        return derivatives(self.p, self.y, self.f_drive, self.point)[4]

    @property
    def cable_force(self) -> tuple:
        return cable_force(self.p, self.y)

    @property
    def stiffness(self) -> tuple:
        """(K_yy, K_yz, K_zz) [N/m] of the load against the girder's v, w displacement at the
        step's end: the latest step's dynamic stiffness, before the first step the cable's."""
        return cable_stiffness(self.p, self.y) if self.dynamic is None else self.dynamic

    @property
    def point(self) -> GirderPoint:
        """The girder point the state refers to: the anchor with a⁰ and s' at the step's end
        (``ending``; the held ones until two steps give a line to extrapolate on)."""
        a0, slope = self.ending or (self.girder.a0, self.girder.slope)
        return GirderPoint(self.anchor[0], self.anchor[1], a0, slope)

    @property
    def tension(self) -> float:
        return tension(self.p, self.y[3])

    @property
    def buffer_force(self) -> float:
        return buffer_force(self.p, self.y[0], self.y[4])

    @property
    def energy(self) -> float:
        return energy(self.p, self.y, self.point, self.height, self.datum)

    def observables(self) -> list:
        """[ẍ_T, the load on the girder point (3), its stiffness K_yy, K_yz, K_zz, the cable force
        on the trolley (3), the tension, the buffer force, the payload position (3), the energy]
        at the current state (SI; see the properties of the same names)."""
        if self.kernel is not None:
            values = self.kernel.observables(self.y, self.f_drive, self.point, self.anchor, self.height, self.datum)
            values[4:7] = self.stiffness
            return values
        p, y, point = self.p, self.y, self.point
        kinematics = positions(p, y, point, self.height)
        xdd = self.acceleration
        return [xdd, *girder_load(p, y, xdd, point), *self.stiffness, *cable_force(p, y), self.tension,
                self.buffer_force, *kinematics[2], energy(p, y, point, self.height, self.datum, kinematics)]

    @property
    def momentum_x(self) -> float:
        """Trolley-plus-payload momentum along x [kg m/s]."""
        _, v_t, _, v_p = positions(self.p, self.y, self.point, self.height)
        return self.p.m_T * v_t[0] + self.p.m_p * v_p[0]


def step_state(p: PayloadParameters, state: PayloadState, t: float, h: float,
               kernel: CompiledPayload | None = None) -> PayloadState:
    """The state one communication step after ``state`` at t [s], h [s], with the girder point
    and the input force it holds (``state`` is not changed); raises StepFailure on a state the
    model must not continue from. ``kernel``: the compiled step (None: Python)."""
    g, y0 = state.girder, state.y
    contacts = state.contacts.copy()
    y, force = advance(p, y0, t, h, state.f_input, g, contacts, kernel)
    check(p, y, t + h)
    return PayloadState(y, g, _predicted_anchor(g, y0, y, h), state.f_input, force, contacts, state.datum,
                        state.started)


def _predicted_anchor(g: GirderPoint, y0: list, y: list, h: float) -> tuple:
    """The trolley point (s, ṡ) after h [s] that the held motion predicts: s̈ = a⁰ + ẍ_T s'."""
    travel, gain, half = y[0] - y0[0] - y0[4] * h, y[4] - y0[4], 0.5 * h * h
    s, sd, a0, slope = g.s, g.sd, g.a0, g.slope
    return ((s[0] + h * sd[0] + half * a0[0] + travel * slope[0], s[1] + h * sd[1] + half * a0[1] + travel * slope[1],
             s[2] + h * sd[2] + half * a0[2] + travel * slope[2]),
            (sd[0] + h * a0[0] + gain * slope[0], sd[1] + h * a0[1] + gain * slope[1],
             sd[2] + h * a0[2] + gain * slope[2]))


def corrected(p: PayloadParameters, before: tuple, y: list, girder: GirderPoint,
              kernel: CompiledPayload | None = None) -> PayloadState:
    """The latest step taken again along the girder path the frame reported (``girder``: the
    point at the step's end) instead of the held one: the slope s̄' the mean of the reported
    slopes at the step's start and end, and the mean acceleration ā = 2 (s − s₀ − h ṡ₀ − Δx s̄')/h²
    (v, w) that puts the trolley point where the frame has it; ``before`` = (state, t, h) of the
    step's start, ``y`` its end. This is Newmark's average-acceleration path, the frame's own: the
    payload moved with the girder it really had, and the wheels' normal force works on the
    trolley's travel with the step's mean slope (held at the start's, that work is first order:
    docs/model.md §3). Along u, a⁰ stays held: taken from the frame it would move the trolley's
    inertia load with it, an explicit loop that grows with 1e8 N/m ropes."""
    start, t, h = before
    g = start.girder
    slope = tuple(0.5 * (a + b) for a, b in zip(g.slope, girder.slope))
    travel = y[0] - start.y[0] - start.y[4] * h
    a0 = [g.a0[0]] + [2.0 * (girder.s[j] - g.s[j] - h * g.sd[j] - travel * slope[j]) / (h * h) for j in (1, 2)]
    return _taken_with(p, start, a0, slope, t, h, kernel)


def _taken_with(p: PayloadParameters, start: PayloadState, a0: list, slope: tuple, t: float, h: float,
                kernel: CompiledPayload | None) -> PayloadState:
    """``step_state`` from ``start`` holding the girder acceleration a⁰ and slope s' given."""
    g = start.girder
    return step_state(p, replace(start, girder=GirderPoint(g.s, g.sd, tuple(a0), tuple(slope))), t, h, kernel)


STIFFNESS_PROBE = 1e-3      # m/s²: the change of the girder's mean acceleration the stiffness is taken from
# m/s²: the same for start_sensitivity, whose loads differ by a smaller part of their value (ds = 1.25e-6 m
# at 5 ms; against 1e-2 the result moves by 3e-7 of itself, against 1e-3 by the states' round-off, 1e-5)
SENSITIVITY_PROBE = 0.1


def dynamic_stiffness(p: PayloadParameters, start: PayloadState, end: PayloadState, t: float, h: float,
                      kernel: CompiledPayload | None = None) -> tuple:
    """(K_yy, K_yz, K_zz) [N/m]: how the load (y, z) at the end of the step from ``start`` to
    ``end`` changes with the girder's end displacement (v, w) when the payload follows it over
    the step (``corrected``): −(2/h²) ∂F_c/∂ā by a difference of STIFFNESS_PROBE, symmetrised.
    The cable's kδ on an unmoved payload for a soft cable; less where the payload moves with
    the girder within a step (a stiff rope). The frame solves its step with it, so both units
    take the cable's stretch over the step the same way."""
    f0, columns = cable_force(p, end.y), []
    for j in (1, 2):
        a0 = list(start.girder.a0)
        a0[j] += STIFFNESS_PROBE
        try:
            f = cable_force(p, _taken_with(p, start, a0, start.girder.slope, t, h, kernel).y)
        except StepFailure:                       # a refused probe: the cable's own stiffness
            return cable_stiffness(p, end.y)
        columns.append(((f[1] - f0[1]) / STIFFNESS_PROBE, (f[2] - f0[2]) / STIFFNESS_PROBE))
    c = 2.0 / (h * h)
    return (-c * columns[0][0], -0.5 * c * (columns[0][1] + columns[1][0]), -c * columns[1][1])


def extrapolated(girder: GirderPoint, prior: tuple | None, ahead: float) -> tuple | None:
    """(a⁰, s') of the girder ``ahead`` [s] after the start of the step that holds ``girder``
    (the frame's values there), on the line through the previous step's held ones (``prior`` =
    (state, t, h) of that step's start); None without a previous step. Held over the step, a⁰
    and s' are the start's: the load and ẍ_T at the step's end taken with them were a step
    behind the frame, a first-order energy error where the trolley runs fast under a heavy
    payload (5000 kg on 10 m of the paper's cable, parked: 26.3 J over 200 s; 0.81 J with these)."""
    if prior is None:
        return None
    previous, r = prior[0].girder, ahead / prior[2]
    return (tuple(a + r * (a - b) for a, b in zip(girder.a0, previous.a0)),
            tuple(a + r * (a - b) for a, b in zip(girder.slope, previous.slope)))


def look_ahead(p: PayloadParameters, end: PayloadState, t: float, h: float,
               kernel: CompiledPayload | None = None, ending: tuple | None = None) -> tuple | None:
    """(x_T, ẋ_T, ẍ_T, load (3), s_ref (v, w)) the unit predicts for t + h [s] from the state
    ``end`` at t: the next step of h taken from the predicted girder point (the anchor) with the
    held a⁰, s' and input force, its ẍ_T and load with the girder's a⁰ and s' at t + h
    (``ending``, from ``extrapolated``; None: the held ones); None if the physics refuses it. A
    host that steps the frame with the values of the step's start (Jacobi) gives the frame these
    instead (docs/model.md §4)."""
    g = end.girder
    start = replace(end, girder=GirderPoint(end.anchor[0], end.anchor[1], g.a0, g.slope))
    try:
        new = step_state(p, start, t, h, kernel)
    except StepFailure:
        return None
    a0, slope = ending or (g.a0, g.slope)
    point = GirderPoint(new.anchor[0], new.anchor[1], a0, slope)
    xdd = derivatives(p, new.y, new.f_drive, point)[4]
    return (new.y[0], new.y[4], xdd, *girder_load(p, new.y, xdd, point), new.anchor[0][1], new.anchor[0][2])


def start_sensitivity(p: PayloadParameters, before: tuple, end: PayloadState, ahead: tuple,
                      ending: tuple | None = None, kernel: CompiledPayload | None = None) -> tuple | None:
    """(Ks_yy, Ks_yz, Ks_zz) [N/m] and (Cs_yy, Cs_yz, Cs_zz) [N s/m]: how the load ``ahead``
    predicts (``look_ahead`` from ``end``, the state after the step from ``before`` = (state, t, h))
    changes with the girder's displacement and velocity (v, w) at the predicted step's start,
    its end held: the load changes by −Ks (s − s_ref) − Cs (ṡ − ṡ_ref), (s_ref, ṡ_ref) =
    ``end.anchor``. A displacement there is the latest step taken again towards it (``corrected``'s
    path); a velocity moves only the next step's start; in both the predicted step's acceleration
    brings its end back. Differences of SENSITIVITY_PROBE in the mean accelerations, symmetrised. A
    host that steps the frame with this unit's values of the frame step's start (Jacobi) gives it
    the prediction: with these the frame takes it along the girder's own start, which the payload
    will follow, instead of the one predicted a step earlier (docs/model.md §4). Parked, 5 ms:
    Ks_yy −1.2e3 N/m on the paper's cable (K_yy 2.5e5), −1.8e6 N/m on 1e7 N/m (K_yy 9.7e6).
    None if a probe is refused."""
    start, t, h = before
    (s, sd), base = end.anchor, ahead[4:6]
    ds, dv = 0.5 * SENSITIVITY_PROBE * h * h, 0.5 * SENSITIVITY_PROBE * h
    columns = []
    for j in (1, 2):
        a0 = list(start.girder.a0)
        a0[j] += SENSITIVITY_PROBE
        taken = _taken_with(p, start, a0, start.girder.slope, t, h, kernel)
        a0[j] -= 2.0 * SENSITIVITY_PROBE                        # the predicted step back to the same end
        back = GirderPoint(start.girder.s, start.girder.sd, tuple(a0), start.girder.slope)
        moved = tuple(v + (ds if i == j else 0.0) for i, v in enumerate(s))
        faster = tuple(v + (dv if i == j else 0.0) for i, v in enumerate(sd))
        probes = ((replace(taken, girder=back, anchor=(moved, sd),
                           y=_reanchored(p, taken.y, taken.anchor, (moved, sd), kernel)), ds),
                  (replace(end, girder=back, anchor=(s, faster),
                           y=_reanchored(p, end.y, end.anchor, (s, faster), kernel)), dv))
        for probe, size in probes:
            predicted = look_ahead(p, probe, t + h, h, kernel, ending)
            if predicted is None:
                return None
            columns.append([(base[i] - predicted[4 + i]) / size for i in (0, 1)])
    (ks_v, cs_v, ks_w, cs_w) = columns
    return ((ks_v[0], 0.5 * (ks_v[1] + ks_w[0]), ks_w[1]), (cs_v[0], 0.5 * (cs_v[1] + cs_w[0]), cs_w[1]))


def _reanchored(p: PayloadParameters, y: list, old: tuple, new: tuple, kernel: CompiledPayload | None) -> list:
    return reanchor(p, y, old, new) if kernel is None else kernel.reanchor(p, y, old, new)


def check(p: PayloadParameters, y: list, t: float) -> None:
    """Raise StepFailure if the state ``y`` at t is not finite, the payload nearer the trolley
    than half the rope's length (a slack cable is modelled: no pull, free flight) or the trolley
    more than 0.1 m off the girder (the message names the value)."""
    if not isfinite(sum(y[0:8])):                          # one test on the hot path
        names = ("x_T", "theta", "phi", "delta", "xd_T", "theta_d", "phi_d", "delta_d")
        for name, value in zip(names, y):
            if not isfinite(value):
                raise StepFailure(f"{name} = {value!r} at t = {t:.6g} s: the state is not finite")
    if y[3] <= -0.5 * p.l_p:
        raise StepFailure(f"payload within half the rope's length of the trolley at t = {t:.6g} s (delta = "
                          f"{y[3]:.6g} m, l_p = {p.l_p:g} m): a slack cable this far is outside the model")
    if not p.x_min - 0.1 <= y[0] <= p.x_max + 0.1:
        raise StepFailure(f"x_T = {y[0]:.6g} m at t = {t:.6g} s: the trolley left the girder "
                          f"[{p.x_min}, {p.x_max}] by more than 0.1 m")


def payload_from_parameters(values: dict, library: ctypes.PyDLL | None = None) -> "PayloadModel":
    """PayloadModel from the TrolleyPayload FMU's parameter values (a dict keyed by FMU names);
    ``library``: the compiled RK4 step (None: Python)."""
    from dataclasses import fields
    params = PayloadParameters(**{f.name: values[f.name] for f in fields(PayloadParameters)})
    return PayloadModel(params, height=values["H_F"], library=library)
