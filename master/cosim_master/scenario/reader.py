"""Scenario files read from TOML: ``extends`` chains merged, paths made absolute, and
command-line overrides applied; ``checks.parse_scenario`` then validates the result."""
import copy
import os
import tomllib
from pathlib import Path

from cosim_master.errors import ScenarioError
from cosim_master.scenario.checks import parse_scenario
from cosim_master.scenario.model import Scenario
from cosim_master.scenario.systems import is_system, read_system

# a folder to take every FMU from, by its folder and file name (fmi3/X.fmu) or file name alone,
# instead of the folder a scenario names (when the file is there): for test sessions and
# installations that build the FMUs elsewhere
FMU_DIR_VARIABLE = "COSIM_FMU_DIR"
TABLE_ARRAYS = ("connections", "derived", "figures", "metrics", "limits")
MAX_SCENARIO_BYTES = 2 ** 20
_FROM_SYSTEM = "system read"          # a key _read adds to a document that holds a system file's contents
_GAPS = {"step": ("communication step", "--step"), "stop": ("stop time", "--stop")}


def load_scenario(path: Path | str, check_limits: bool = True, **overrides) -> Scenario:
    """Read and validate a scenario file; raises ScenarioError listing every problem.

    A file may start from another with ``extends = "base.toml"``: tables are merged key by key,
    arrays of tables ([[connections]], [[derived]], [[figures]], [[metrics]], [[limits]]) are
    appended to, unless listed in ``replace = [...]``, and other values are replaced; FMU paths
    stay relative to the file naming them. ``overrides``: those of ``with_overrides``.
    ``check_limits``: refuse a run beyond the scenario's [[limits]] (off for the studies that
    measure them).
    """
    path = Path(path)
    raw = _read(path, ())
    if raw.pop(_FROM_SYSTEM, False):
        _require_experiment(raw, path, overrides)
    scenario = parse_scenario(raw, path, check_limits and not overrides)
    return with_overrides(scenario, check_limits=check_limits, **overrides) if overrides else scenario


def _require_experiment(raw, path, overrides):
    """A system (SSP, OSP) must get a step and a stop time from itself, the scenario or the caller."""
    settings = overrides.get("settings") or {}
    gaps = [k for k in _GAPS if k not in raw.get("simulation", {}) and overrides.get(k) is None
            and f"simulation.{k}" not in settings]
    if gaps:
        raise ScenarioError([f"the system gives no {' and no '.join(_GAPS[k][0] for k in gaps)}: give "
                             + " and ".join(_GAPS[k][1] for k in gaps) + " (or simulation."
                             + " and simulation.".join(gaps) + " in a scenario file that says system = ...)"], path)
    for key in gaps:                           # the override replaces it at once
        raw.setdefault("simulation", {})[key] = overrides.get(key) or settings.get(f"simulation.{key}")


def with_overrides(scenario: Scenario, step: float | None = None, algorithm: str | None = None,
                   settings: dict | None = None, stop: float | None = None, extrapolation: int | None = None,
                   outputs: list | None = None, check_limits: bool = True) -> Scenario:
    """A validated copy of ``scenario`` with CLI/API overrides; ``settings`` maps
    "instance.variable", "simulation.key" or a shared parameter's name to values; ``outputs``:
    the recorded variables ("instance.variable")."""
    raw = copy.deepcopy(scenario.raw)
    if outputs is not None:
        raw["output"] = {"variables": list(outputs)}
    sim = raw.setdefault("simulation", {})
    for key, value in (("step", step), ("algorithm", algorithm), ("stop", stop), ("extrapolation", extrapolation)):
        if value is not None:
            sim[key] = value
    for key, value in (settings or {}).items():
        head, _, tail = key.partition(".")
        if head == "simulation":
            sim[tail] = value
        elif head in raw.get("fmus", {}):
            raw["fmus"][head].setdefault("parameters", {})[tail] = value
        elif head in raw.get("parameters", {}):
            raw["parameters"][head]["value"] = value
        else:
            raise ScenarioError([f"--set {key}: '{head}' is neither an FMU instance, a shared "
                                 "parameter nor 'simulation'"], scenario.source)
    return parse_scenario(raw, scenario.source, check_limits)


def _read(path, chain):
    if is_system(path):
        return read_system(path) | {_FROM_SYSTEM: True}
    if path.resolve() in chain:
        raise ScenarioError([f"extends: circular chain {' -> '.join(str(p) for p in chain + (path,))}"], path)
    if not path.is_file():                 # a folder, a device (/dev/zero), a FIFO: not a scenario
        raise ScenarioError(["scenario file not found" if not path.exists() else
                             "not a regular file: a scenario is a TOML file"], path)
    if path.stat().st_size > MAX_SCENARIO_BYTES:
        raise ScenarioError([f"{path.stat().st_size} bytes: more than the {MAX_SCENARIO_BYTES} a scenario file "
                             "may have"], path)
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except (FileNotFoundError, IsADirectoryError):
        raise ScenarioError(["scenario file not found"], path) from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise ScenarioError([f"not valid TOML: {error}"], path) from None
    fmus = raw.get("fmus", {})
    elsewhere = os.environ.get(FMU_DIR_VARIABLE)
    for spec in (fmus.values() if isinstance(fmus, dict) else []):
        if isinstance(spec, dict) and isinstance(spec.get("path"), str):
            spec["path"] = str((path.parent / spec["path"]).resolve())
            if elsewhere:
                named = Path(spec["path"])
                for candidate in (Path(elsewhere) / named.parent.name / named.name, Path(elsewhere) / named.name):
                    if candidate.is_file():
                        spec["path"] = str(candidate.resolve())
                        break
    validation = raw.get("validation")
    if isinstance(validation, dict) and str(validation.get("reference", "")).endswith(".csv"):
        validation["reference"] = str((path.parent / validation["reference"]).resolve())
    system = raw.pop("system", None)
    if system is not None:
        if not isinstance(system, str) or not is_system(path.parent / system):
            raise ScenarioError([f"system = {system!r}: expected an SSP archive (.ssp), a folder with "
                                 "SystemStructure.ssd or an OspSystemStructure.xml"], path)
        if "extends" in raw:
            raise ScenarioError(["system and extends: a scenario takes its FMUs from one of them"], path)
        return _merge(read_system(path.parent / system), raw) | {_FROM_SYSTEM: True}
    base = raw.pop("extends", None)
    replace = raw.pop("replace", [])
    if base is None:
        if replace:
            raise ScenarioError([f"replace = {replace!r}: only a scenario that extends another replaces"], path)
        return raw
    if not isinstance(base, str):
        raise ScenarioError([f"extends = {base!r}: expected the path of a scenario file"], path)
    if not isinstance(replace, list) or not all(r in TABLE_ARRAYS for r in replace):
        raise ScenarioError([f"replace = {replace!r}: expected a list of {', '.join(TABLE_ARRAYS)}"], path)
    return _merge(_read(path.parent / base, chain + (path.resolve(),)), raw, set(replace))


def _merge(base, override, replace=frozenset()):
    """Tables merge key by key; the arrays of tables (TABLE_ARRAYS) append the override's
    entries to the base's, unless named in ``replace``; every other value is replaced."""
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(base.get(key), dict):
            out[key] = _merge(base[key], value)
        elif key in TABLE_ARRAYS and key not in replace and isinstance(value, list) \
                and isinstance(base.get(key), list):
            out[key] = base[key] + value
        else:
            out[key] = value
    return out
