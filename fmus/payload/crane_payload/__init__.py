"""Trolley, elastic cable and payload on a moving girder point (plain Python/numpy, no FMI)."""
from .dynamics import (Drive, GirderPoint, PayloadParameters, buffer_force, cable_force, cable_stiffness, derivatives,
                       energy, girder_load, positions, reanchor)
from .integrator import Contact, Contacts, advance, bang_bang, rk4
from .unit import PayloadState, StepFailure, TrolleyPayload, step_state, unit_from_parameters

__all__ = ["Contact", "Contacts", "Drive", "PayloadState", "GirderPoint", "PayloadParameters", "StepFailure", "TrolleyPayload", "advance",
           "bang_bang", "buffer_force", "cable_force", "cable_stiffness", "derivatives", "energy", "girder_load",
           "positions", "reanchor", "rk4", "step_state", "unit_from_parameters"]
