"""Trolley, elastic cable and payload on a moving girder point (plain Python/numpy, no FMI)."""
from .dynamics import (Drive, GirderPoint, PayloadParameters, buffer_force, cable_force, cable_stiffness, derivatives,
                       energy, girder_load, positions, reanchor)
from .integrator import Contact, Contacts, advance, bang_bang, rk4
from .model import PayloadModel, PayloadState, StepFailure, payload_from_parameters, step_state

__all__ = ["Contact", "Contacts", "Drive", "GirderPoint", "PayloadModel", "PayloadParameters", "PayloadState",
           "StepFailure", "advance", "bang_bang", "buffer_force", "cable_force", "cable_stiffness", "derivatives",
           "energy", "girder_load", "payload_from_parameters", "positions", "reanchor", "rk4", "step_state"]
