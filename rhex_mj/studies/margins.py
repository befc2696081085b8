"""Margin expressions of a sweep's ``[report] margins``: ``"name = expression"`` over row fields.

A margin is "larger is safer"; a figure where smaller is safer becomes one by subtraction
(``"battery_left = 1 - battery_used_fraction"``). Expressions hold numbers, row field names and
``+ - * /`` only: they are parsed with ``ast`` and walked, never ``eval``'d. Both the sweep file's
reader and the figures use them, so they live below both.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from rhex_mj.errors import RhexError

_EXPR_NODES = (ast.Expression, ast.BinOp, ast.UnaryOp, ast.Add, ast.Sub, ast.Mult, ast.Div,
               ast.USub, ast.UAdd, ast.Constant, ast.Name, ast.Load)


def parse_margin(path: Path | str, text: str) -> tuple[str, str | None]:
    """``"field"`` or ``"name = expression"``: (name, expression or None); a mistake names
    ``path`` and ``report.margins``."""
    def refuse(what: str) -> RhexError:
        return RhexError(f"{path}: report.margins entry {text!r}: {what}")

    name, sep, expr = text.partition("=")
    name, expr = name.strip(), expr.strip()
    if not name.isidentifier():
        raise refuse(f"{name!r} is not a field name")
    if not sep:
        return name, None
    try:
        tree = ast.parse(expr, mode="eval")
    except SyntaxError:
        raise refuse(f"{expr!r} is not an expression") from None
    for node in ast.walk(tree):
        if not isinstance(node, _EXPR_NODES) or (isinstance(node, ast.Constant)
                                                 and not isinstance(node.value, (int, float))):
            raise refuse("only numbers, field names and + - * /")
    return name, expr


def eval_margin(expr: str, row: Mapping[str, Any]) -> float | None:
    """The value of a margin expression on a row; None where a field is missing or not a number."""
    def ev(node):
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant):
            return float(node.value)
        if isinstance(node, ast.Name):
            v = row.get(node.id)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise LookupError(node.id)
            return float(v)
        if isinstance(node, ast.UnaryOp):
            return -ev(node.operand) if isinstance(node.op, ast.USub) else ev(node.operand)
        a, b = ev(node.left), ev(node.right)
        op = type(node.op)
        if op is ast.Div:
            return a / b if b != 0 else math.nan
        return a + b if op is ast.Add else a - b if op is ast.Sub else a * b

    try:
        value = ev(ast.parse(expr, mode="eval"))
    except LookupError:
        return None
    return value if math.isfinite(value) else None


def with_derived(rows, derived: Mapping[str, str]) -> list[dict]:
    """Copies of ``rows`` with each derived margin (name -> expression) added as a field."""
    return [{**r, **{n: eval_margin(e, r) for n, e in derived.items()}} for r in rows]
