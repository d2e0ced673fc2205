"""A run's energy balance: the drift of the scenario's [validation] energy from its initial
value, against the energy the system holds and receives.

    [validation]
    energy = "unit.energy - unit.work_in"    # conserved but for the coupling's error
    energy_held = "unit.m * unit.g * unit.h0" # of the parameters: what the system holds at the start
    energy_scale = "unit.work_in"            # of the outputs: what it receives (its largest |value|)
"""
import numpy as np

from cosim_master.scenario.model import Scenario

TOLERANCE = 0.01        # a drift above this fraction of the energy held is reported as inaccurate


def energy_error(energy_tree: object, data: np.ndarray) -> np.ndarray:
    """E(t) − E(0) [J] of the parsed [validation] energy over the recorded ``data``."""
    energy = np.asarray(energy_tree.evaluate(lambda c: data[c]), float) * np.ones(len(data))
    return energy - energy[0] if len(energy) else energy


def energy_held(scenario: Scenario, data: np.ndarray) -> float | None:
    """The energy a run of ``scenario`` holds and receives [J]: [validation] energy_held of its
    parameters plus the largest |energy_scale| of its recorded ``data``; None if neither is declared."""
    v = scenario.validation
    if v.energy_held_tree is None and v.energy_scale_tree is None:
        return None
    held = 0.0
    if v.energy_held_tree is not None:
        values = {}
        for name in v.energy_held_tree.columns:
            instance, variable = name.split(".", 1)
            values[name] = scenario.instance_values(instance)[variable]
        held += float(v.energy_held_tree.evaluate(values.__getitem__))
    if v.energy_scale_tree is not None and len(data):
        held += float(np.max(np.abs(np.asarray(v.energy_scale_tree.evaluate(lambda c: data[c]), float))))
    return held


def balance(scenario: Scenario, data: np.ndarray) -> dict | None:
    """{"drift": largest |E − E0| [J], "lowest", "highest": the least and largest E − E0 [J] (a loss
    is negative), "held" [J] (``energy_held``; None: not declared), "fraction": drift / held (None
    without held), "within": fraction ≤ TOLERANCE (None without held)} of a run's recorded ``data``
    (a streamed run's thinned copy); None when the scenario declares no energy or nothing was
    recorded."""
    tree = scenario.validation.energy_tree
    if tree is None or not len(data):
        return None
    error = energy_error(tree, data)
    finite = error[np.isfinite(error)]
    lowest, highest = (float(np.min(finite)), float(np.max(finite))) if len(finite) else (float("nan"),) * 2
    drift = max(-lowest, highest)
    held = energy_held(scenario, data)
    fraction = drift / held if held else None
    return {"drift": drift, "lowest": lowest, "highest": highest, "held": held, "fraction": fraction,
            "within": None if fraction is None else bool(fraction <= TOLERANCE)}


def describe(found: dict) -> str:
    """One line for a run's printout: the drift, its range, and where known its share of the
    energy held; above TOLERANCE whether the run lost energy or created it."""
    text = (f"energy balance: |E − E0| up to {found['drift']:.3g} J (from {found['lowest']:+.3g} to "
            f"{found['highest']:+.3g} J)")
    if found["fraction"] is None:
        return text
    text += f", {100 * found['fraction']:.2g} % of the {found['held']:.3g} J the system holds and receives"
    if not found["within"]:
        kind = "a loss" if -found["lowest"] >= found["highest"] else "energy created"
        text += (f" ({kind} above {100 * TOLERANCE:g} %: this step does not keep the energy; "
                 "validate-steps says whether a smaller one does)")
    return text
