"""The scenario: what a run is (``model``), read from TOML (``reader``) and checked against
the FMUs (``checks``, ``columns``, ``limits``), with its expressions (``expressions``)."""
from cosim_master.scenario.checks import parse_scenario
from cosim_master.scenario.model import ALGORITHMS, BASE_RUN, EXTRAPOLATION_ORDERS, INPUTS_AT, Scenario
from cosim_master.scenario.reader import FMU_DIR_VARIABLE, load_scenario, with_overrides

__all__ = ["ALGORITHMS", "BASE_RUN", "EXTRAPOLATION_ORDERS", "FMU_DIR_VARIABLE", "INPUTS_AT", "Scenario",
           "load_scenario", "parse_scenario", "with_overrides"]
