"""The scenario: what a run is (``model``), read from TOML (``reader``) and checked against
the FMUs (``checks``, ``columns``, ``limits``), with its expressions (``expressions``)."""
from cosim_master.scenario.checks import MAX_STEPS, parse_scenario
from cosim_master.scenario.model import (ALGORITHMS, BASE_RUN, EXTRAPOLATION_ORDERS, INPUTS_AT, REDUCTIONS, Adaptive,
                                         Connection, Derived, Figure, FmuSpec, Iteration, Metric, Output,
                                         RunParameters, Scenario, Series, SharedParameter, Simulation, Validation)
from cosim_master.scenario.reader import FMU_DIR_VARIABLE, TABLE_ARRAYS, load_scenario, with_overrides

__all__ = ["ALGORITHMS", "Adaptive", "BASE_RUN", "Connection", "Derived", "EXTRAPOLATION_ORDERS", "FMU_DIR_VARIABLE",
           "Figure", "FmuSpec", "INPUTS_AT", "Iteration", "MAX_STEPS", "Metric", "Output", "REDUCTIONS",
           "RunParameters", "Scenario", "Series", "SharedParameter", "Simulation", "TABLE_ARRAYS", "Validation",
           "load_scenario", "parse_scenario", "with_overrides"]
