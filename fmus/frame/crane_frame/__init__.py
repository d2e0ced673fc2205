"""Finite-element model of the gantry crane framework (plain numpy/scipy, no FMI)."""
from .assembly import assemble, modes, rayleigh
from .mesh import GantryGeometry, Mesh, Section, beam_mesh
from .model import (FrameModel, GirderPoint, end_values, frame_from_parameters, prediction_weight, riding_load,
                    start_followed)
from .newmark import F_HIGH, RHO_INF, RHO_INF_HIGH, ModalState, MovingMassIntegrator, generalized_alpha

__all__ = ["FrameModel", "frame_from_parameters", "assemble", "beam_mesh", "modes", "rayleigh", "GantryGeometry", "Mesh", "ModalState", "MovingMassIntegrator", "Section",
           "GirderPoint", "end_values", "prediction_weight", "start_followed", "generalized_alpha", "riding_load"]
