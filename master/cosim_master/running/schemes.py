"""The one registry of coupling schemes: the names a scenario, the CLI and the studies accept,
the input extrapolation orders, and the algorithm object of a [simulation] table."""
from typing import TYPE_CHECKING, Callable

from cosim_master.running.adaptive import AdaptiveStepping
from cosim_master.running.algorithms import GaussSeidel, Iterative, Jacobi
from cosim_master.errors import CosimError
from cosim_master.protocols import Algorithm

if TYPE_CHECKING:                 # scenario.py imports this module
    from cosim_master.scenario.model import Simulation

ALGORITHMS = ("jacobi", "gauss-seidel", "iterative", "adaptive")
EXTRAPOLATION_ORDERS = (0, 1, 2)


def make_algorithm(simulation: "Simulation", warn: Callable | None = None) -> Algorithm:
    """The algorithm named in a scenario's [simulation] table."""
    if simulation.algorithm == "jacobi":
        return Jacobi()
    if simulation.algorithm == "gauss-seidel":
        return GaussSeidel()
    if simulation.algorithm == "iterative":
        return Iterative(simulation.iteration, warn)
    if simulation.algorithm == "adaptive":
        return AdaptiveStepping(simulation.adaptive, warn)
    raise CosimError(f"unknown algorithm {simulation.algorithm!r}")
