"""Scenario tables read against their dataclasses: each field declares what it accepts
(``option``), and one function (``read_table``) checks a TOML table against them, naming the
key and the value of every problem, and builds the dataclass."""
import math
from dataclasses import MISSING, Field, field, fields
from typing import Callable


def option(default: object = MISSING, *, factory: Callable | None = None, kind: object = float, positive: bool = False,
           minimum: float | None = None, choices: tuple | None = None, check: Callable | None = None,
           optional: bool = False, internal: bool = False, key: str | None = None) -> Field:
    """A dataclass field with its specification: ``kind`` float, int, str, "names" (a list of
    "instance.variable"), dict or object (``check`` alone); ``positive`` (> 0), ``minimum``
    (≥), ``choices``, ``check`` (value → a message, or None), ``optional`` (None allowed, the
    default), ``internal`` (not a key of the table), ``key`` (its key in the table, when not
    the field's name, e.g. a Python keyword)."""
    metadata = {"kind": kind, "positive": positive, "minimum": minimum, "choices": choices, "check": check,
                "optional": optional, "internal": internal, "key": key}
    if factory is not None:
        return field(default_factory=factory, metadata=metadata)
    return field(default=default, metadata=metadata)


def _problem(spec, key, value):
    """What is wrong with ``value`` for a field of ``spec``, or None."""
    kind = spec["kind"]
    if value is None and spec["optional"]:
        return None
    if kind in (float, int):
        allowed = (int, float) if kind is float else (int,)
        if isinstance(value, bool) or not isinstance(value, allowed) or (kind is float and not math.isfinite(value)):
            return f"expected {'a number' if kind is float else 'an integer'}"
        if spec["positive"] and not value > 0:
            return "must be > 0"
        if spec["minimum"] is not None and value < spec["minimum"]:
            return f"must be ≥ {spec['minimum']}"
    elif kind is str and not isinstance(value, str):
        return "expected a string"
    elif kind == "names" and (not isinstance(value, list) or not all(isinstance(v, str) for v in value)):
        return "expected a list of \"instance.variable\" strings"
    elif kind is dict and not isinstance(value, dict):
        return "expected a table"
    if spec["choices"] is not None and value not in spec["choices"]:
        return f"expected one of {', '.join(map(repr, spec['choices']))}"
    return spec["check"](value) if spec["check"] is not None else None


def read_table(problems: list, table: object, cls: type, where: str, skip: tuple = (), **given) -> object:
    """``cls`` (a dataclass made of ``option`` fields) from the TOML ``table``: unknown keys and
    bad values are appended to ``problems`` as "where.key = value: what is wrong" (the field
    keeps its default); ``skip``: keys read elsewhere (nested tables); ``given``: the values of
    fields that are not keys of the table (e.g. a table's own name)."""
    if not isinstance(table, dict):
        problems.append(f"{where.rstrip('.')} = {table!r}: expected a table")
        return cls(**given)
    specs = [f for f in fields(cls) if not f.metadata.get("internal") and f.name not in given]
    keys = {f.metadata.get("key") or f.name: f for f in specs}
    for key in table:
        if key not in keys:
            problems.append(f"{where}{key}: unknown key (allowed: {', '.join(sorted(keys))})")
    values = {}
    for key, f in keys.items():
        if key in skip or key not in table:
            continue
        value = table[key]
        wrong = _problem(f.metadata, key, value)
        if wrong:
            problems.append(f"{where}{key} = {value!r}: {wrong}")
            continue
        kind = f.metadata["kind"]
        values[f.name] = kind(value) if kind in (float, int) and value is not None else value
    for f in specs:                      # a required key missing or refused: None (the problem is named)
        if f.name not in values and f.default is MISSING and f.default_factory is MISSING:
            if (f.metadata.get("key") or f.name) not in table:
                problems.append(f"{where}{f.metadata.get('key') or f.name}: required")
            values[f.name] = None
    return cls(**given, **values)
