"""The coupling scheme of a scenario's [simulation] table: one factory per name of
``scenario.ALGORITHMS`` (the names a scenario, the CLI and the studies accept)."""
from typing import Callable

from cosim_master.protocols import Algorithm
from cosim_master.running.adaptive import AdaptiveStepping
from cosim_master.running.algorithms import GaussSeidel, Iterative, Jacobi
from cosim_master.scenario.model import Simulation

SCHEMES = {
    "jacobi": lambda simulation, warn: Jacobi(),
    "gauss-seidel": lambda simulation, warn: GaussSeidel(),
    "iterative": lambda simulation, warn: Iterative(simulation.iteration, warn),
    "adaptive": lambda simulation, warn: AdaptiveStepping(simulation.adaptive, warn),
}


def make_algorithm(simulation: Simulation, warn: Callable | None = None) -> Algorithm:
    """The algorithm named in a scenario's [simulation] table (checked when it was read)."""
    return SCHEMES[simulation.algorithm](simulation, warn)
