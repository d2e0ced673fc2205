"""The problems found while checking a scenario, collected in one list so that all are
reported together, each as "where = value: what is wrong", and the checks every table
shares: a table read against its dataclass, an "instance.variable" reference, a start value."""
import math
from pathlib import Path

from cosim_master.scenario.schema import read_table


class Problems(list):
    """Every problem found so far, in the order found."""

    def unknown(self, table: dict, allowed: set, where: str) -> None:
        for key in table:
            if key not in allowed:
                self.append(f"{where}{key}: unknown key (allowed: {', '.join(sorted(allowed))})")

    def array(self, raw: dict, key: str) -> list:
        """raw[key] as a list of tables ([[key]]), else a problem and []."""
        value = raw.get(key, [])
        if not isinstance(value, list):
            self.append(f"{key} = {value!r}: expected an array of tables [[{key}]]")
            return []
        return value

    def read(self, table: object, cls: type, where: str, **options) -> object:
        """``read_table`` of ``table``, or None when that added a problem (the caller skips
        the entry: its problems are named)."""
        count = len(self)
        item = read_table(self, table, cls, where, **options)
        return item if len(self) == count else None


def reference(problems: Problems, text: object, where: str, fmus: dict, causalities: tuple | None = None):
    """(instance, variable) of "instance.variable", checked to exist (with one of
    ``causalities``); None with a problem otherwise."""
    if not isinstance(text, str) or "." not in text:
        problems.append(f"{where} = {text!r}: expected \"instance.variable\"")
        return None
    inst, var = text.split(".", 1)
    if inst not in fmus:
        problems.append(f"{where} = {text!r}: no FMU instance '{inst}' (instances: {', '.join(fmus) or 'none'})")
        return None
    interface = fmus[inst].interface
    if interface is None:
        return inst, var
    if var not in interface:
        problems.append(f"{where} = {text!r}: {fmus[inst].path.name} has no variable '{var}'")
        return None
    if causalities and interface[var].causality not in causalities:
        problems.append(f"{where} = {text!r}: '{var}' is {interface[var].causality}, expected "
                        + " or ".join(causalities))
        return None
    return inst, var


_ACCEPTED = {"Real": (int, float), "Integer": (int,), "Boolean": (bool,), "String": (str,)}


def check_start_value(problems: Problems, where: str, interface: object, key: str, value: object) -> None:
    """A problem unless ``value`` can be set as ``key`` of the FMU (a settable parameter or
    input of a matching type, finite if Real)."""
    v = interface.get(key)
    if v is None:
        problems.append(f"{where} = {value!r}: the FMU has no variable '{key}'")
    elif v.causality not in ("parameter", "input") or v.variability == "constant":
        problems.append(f"{where} = {value!r}: '{key}' is {v.causality} ({v.variability}), not a settable "
                        "parameter or input")
    elif isinstance(value, bool) and v.kind != "Boolean" or not isinstance(value, _ACCEPTED[v.kind]):
        problems.append(f"{where} = {value!r}: '{key}' is of type {v.kind}")
    elif v.kind == "Real" and not math.isfinite(value):
        problems.append(f"{where} = {value!r}: must be finite")


def plain_name(text: str) -> bool:
    """Whether ``text`` is a file name that stays in the folder it is written to."""
    return bool(text) and text == Path(text).name and not text.startswith(".") and "\\" not in text \
        and text.isprintable() and len(text) <= 200
