"""Trolley positioning with anti-sway, tuned on the rigid pendulum (no FMI here).

Model the controller is tuned on: a trolley (m_T) on a rigid girder carrying a payload (m_p)
on a rigid cable of length l, in-plane swing θ (payload ahead of the trolley for θ > 0), drive
force f, linearised about θ = 0:

    (m_T + m_p) ẍ + m_p l θ̈ = f,      l θ̈ + ẍ + g θ = 0
    ⇒  ẍ = (f + m_p g θ) / m_T,        θ̈ = −(f + (m_T + m_p) g θ) / (m_T l).

The reference is a point-to-point move from x_start to x_target of duration T starting at
t_start, with the bang-bang acceleration of the paper's open-loop drive (+a for T/2, −a for
T/2, a = 4 Δx / T²), optionally input-shaped (ZV or ZVD, Singer & Seering 1990) for the
undamped pendulum period 2π √(l/g). The force is

    f = (m_T + m_p) r̈ − K [x − r, ẋ − ṙ, θ, θ̇]ᵀ,   saturated at ±f_max,

the feedforward of the rigid model plus state feedback, sampled and held over each step h
(r̈ as its mean over the step, (ṙ(t + h) − ṙ(t)) / h: exact for the held force, and without
a jump when a switch of the reference falls on a communication point give or take round-off).
K is the discrete LQR gain of the model above sampled with a zero-order hold at the design
step (5 ms by default; the controller runs at it or at a smaller step), with Bryson's rule: weights 1/max² of
the allowed excursions and 1/f_max² on the force, both per unit time. Without sway feedback
the position loop alone is tuned (a PD controller; the θ gains are zero), on the trolley
alone: its light mass sets the loop's fastest dynamics. Tuned with the payload as a rigid
mass instead, the gains make the trolley's own mode ring at the Nyquist frequency of the
sampling, and the force chattered between its limits on the crane.
"""
from .parameters import ControllerParameters

__all__ = ["ControllerParameters"]
