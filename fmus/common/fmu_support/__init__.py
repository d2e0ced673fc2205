"""The layer between the project's plain models and FMI, shared by every pythonfmu FMU of this
project: what a slave declares (``variables``), FMI's semantics (``semantics.ModelSlave``),
the hot path and FMU state (``access``), the compiled kernels (``kernels``), and one binding per
FMI version (``fmi2``, ``fmi3``), composed with a slave by ``semantics.compose``."""
from .kernels import COMPILED, compiled_library
from .semantics import ModelSlave, compose
from .variables import UNITS, DefaultExperiment, MissingDependency, StepRejected, Values, Var, missing

__all__ = ["COMPILED", "DefaultExperiment", "MissingDependency", "ModelSlave", "StepRejected", "UNITS", "Values",
           "Var", "compiled_library", "compose", "missing"]
