"""Trolley, elastic cable and payload on a moving girder point (plain Python/numpy, no FMI)."""
from .dynamics import (Drive, GirderPoint, PayloadParameters, buffer_force, cable_force, cable_stiffness, derivatives,
                       energy, girder_load, positions, reanchor)
from .integrator import Contacts, advance, bang_bang, rk4
from .unit import StepFailure, TrolleyPayload, unit_from_parameters

__all__ = ["Contacts", "Drive", "GirderPoint", "PayloadParameters", "StepFailure", "TrolleyPayload", "advance",
           "bang_bang", "buffer_force", "cable_force", "cable_stiffness", "derivatives", "energy", "girder_load",
           "positions", "reanchor", "rk4", "unit_from_parameters"]
