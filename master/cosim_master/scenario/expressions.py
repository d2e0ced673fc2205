"""Arithmetic on recorded columns for derived results, e.g. "unit.x - rigid:unit.x".

A column is "instance.variable" (base run) or "run:instance.variable"; a derived column by its
name. Allowed: numbers, + - * / **, unary minus, and the functions below, each with its number
of arguments (``initial(x)`` is x at the run's first row, however the rows are read, e.g. for an
energy drift ``E - initial(E)``; ``sign(x)`` is −1, 0 or 1: ``1 - sign(T)`` is 1 where a tension
T ≥ 0 is zero, its mean the fraction of the samples). Nothing else is evaluated (no attribute
access, no calls outside the list), and every number is a float64, so no expression runs long
(9**9**9 is inf).
"""
import ast
import re
from typing import Callable

import numpy as np

FUNCTIONS = {"abs": np.abs, "sqrt": np.sqrt, "sin": np.sin, "cos": np.cos, "tan": np.tan,
             "arctan": np.arctan, "degrees": np.degrees, "hypot": np.hypot, "exp": np.exp, "sign": np.sign,
             "initial": None}
ARGUMENTS = {name: 2 if name == "hypot" else 1 for name in FUNCTIONS}
_COLUMN = re.compile(r"(?:[A-Za-z_]\w*:)?[A-Za-z_]\w*(?:\.[A-Za-z_]\w*)+")
_ALLOWED = (ast.Expression, ast.BinOp, ast.UnaryOp, ast.Constant, ast.Name, ast.Load, ast.Call,
            ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow, ast.USub, ast.UAdd)
# conditions (parse_expression(..., condition=True)) may also compare and combine
_COMPARISONS = {ast.Lt: lambda a, b: a < b, ast.LtE: lambda a, b: a <= b, ast.Gt: lambda a, b: a > b,
                ast.GtE: lambda a, b: a >= b, ast.Eq: lambda a, b: a == b, ast.NotEq: lambda a, b: a != b}
_CONDITIONS = (ast.Compare, ast.BoolOp, ast.And, ast.Or, ast.Not) + tuple(_COMPARISONS)


class Expression:
    """A parsed expression: ``columns`` it reads, ``evaluate(lookup)`` with lookup(column) → array."""

    def __init__(self, text, tree, columns):
        self.text, self._tree, self.columns = text, tree, columns

    def evaluate(self, lookup: Callable, first: Callable | None = None) -> np.ndarray:
        """The value over the rows ``lookup`` gives; ``first``: lookup of the run's first row
        (for ``initial``; default: the first of these rows)."""
        names = {f"_c{i}": lookup(c) for i, c in enumerate(self.columns)}
        start = names if first is None else {f"_c{i}": first(c) for i, c in enumerate(self.columns)}
        with np.errstate(all="ignore"):               # overflow and 0/0 give inf and NaN, as in a column
            return _eval(self._tree.body, names, start)


def parse_expression(text: str, known: set, condition: bool = False) -> "Expression":
    """Parse ``text``; every column it names must be in ``known`` (raises ValueError). A
    ``condition`` may also use comparisons and and/or/not, e.g. "unit.k > 5e5"."""
    if not isinstance(text, str):
        raise ValueError("expected a string")
    columns = []

    def placeholder(match):
        name = match.group(0)
        if name not in columns:
            columns.append(name)
        return f"_c{columns.index(name)}"

    try:
        tree = ast.parse(_COLUMN.sub(placeholder, " ".join(text.split())), mode="eval")
    except SyntaxError as error:
        raise ValueError(f"not an arithmetic expression ({error.msg})") from None
    allowed = _ALLOWED + _CONDITIONS if condition else _ALLOWED
    for node in ast.walk(tree):
        if not isinstance(node, allowed):
            raise ValueError(f"'{type(node).__name__}' is not allowed")
        if isinstance(node, ast.Name) and not (node.id.startswith("_c") or node.id in FUNCTIONS):
            raise ValueError(f"unknown name '{node.id}'")
        if isinstance(node, ast.Call):
            if not (isinstance(node.func, ast.Name) and node.func.id in FUNCTIONS):
                raise ValueError("only the functions " + ", ".join(FUNCTIONS) + " may be called")
            wanted = ARGUMENTS[node.func.id]
            if len(node.args) != wanted or node.keywords:
                raise ValueError(f"{node.func.id}() takes {wanted} argument{'s' if wanted > 1 else ''}, "
                                 f"got {len(node.args) + len(node.keywords)}")
        if isinstance(node, ast.Constant) and not isinstance(node.value, (int, float)):
            raise ValueError(f"constant {node.value!r} is not a number")
    unknown = [c for c in columns if c not in known]
    if unknown:
        raise ValueError(f"unknown column(s) {', '.join(unknown)}")
    return Expression(text, tree, columns)


def _first(value):
    return np.asarray(value, float).ravel()[0] if np.ndim(value) else float(value)


def _eval(node, names, start):
    """The value of ``node`` over the rows of ``names``; ``start``: the same at the run's first row."""
    if isinstance(node, ast.Constant):
        return np.float64(node.value)
    if isinstance(node, ast.Name):
        return names[node.id]
    if isinstance(node, ast.UnaryOp):
        value = _eval(node.operand, names, start)
        if isinstance(node.op, ast.Not):
            return not value
        return -value if isinstance(node.op, ast.USub) else value
    if isinstance(node, ast.Call):
        if node.func.id == "initial":
            return np.float64(_first(_eval(node.args[0], start, start)))
        return FUNCTIONS[node.func.id](*(_eval(a, names, start) for a in node.args))
    if isinstance(node, ast.Compare):
        left, result = _eval(node.left, names, start), True
        for op, right in zip(node.ops, node.comparators):
            right = _eval(right, names, start)
            result = result & _COMPARISONS[type(op)](left, right)
            left = right
        return result
    if isinstance(node, ast.BoolOp):
        values = [_eval(v, names, start) for v in node.values]
        return all(values) if isinstance(node.op, ast.And) else any(values)
    left, right = _eval(node.left, names, start), _eval(node.right, names, start)
    op = type(node.op)
    if op is ast.Add:
        return left + right
    if op is ast.Sub:
        return left - right
    if op is ast.Mult:
        return left * right
    if op is ast.Div:
        return left / right
    return left ** right
