"""Typing metadata values read as text, and writing them back so they read the same.

A value is read as, in this order: empty -> None; a JSON string in double quotes ->
str; ``true``/``false`` -> bool; an integer without leading zeros -> int; a decimal or
exponent number (``nan``, ``inf`` allowed) -> float; a JSON list or object -> list/dict;
anything else -> str, stripped. Leading zeros keep a value a string (``run: 07``).
`format_value` quotes a string that would otherwise read as something else, so every
value round-trips.
"""
from __future__ import annotations

import json
import math
import re

import numpy as np

__all__ = ["parse_value", "format_value", "as_number"]

_INT = re.compile(r"[+-]?(?:0|[1-9][0-9]*)\Z")
_FLOAT = re.compile(r"[+-]?(?:(?:0|[1-9][0-9]*)(?:\.[0-9]*)?(?:[eE][+-]?[0-9]+)?"
                    r"|\.[0-9]+(?:[eE][+-]?[0-9]+)?|nan|inf|infinity)\Z", re.IGNORECASE)


def parse_value(text: str):
    """Typed value of a metadata field given as text."""
    s = text.strip()
    if s == "":
        return None
    if len(s) >= 2 and s[0] == '"' and s[-1] == '"':
        try:
            v = json.loads(s)
            if isinstance(v, str):
                return v
        except ValueError:
            pass
        return s
    low = s.lower()
    if low in ("true", "false"):
        return low == "true"
    if _INT.match(s):
        return int(s)
    if _FLOAT.match(s):
        return float(s)
    if s[0] in "[{":
        try:
            return json.loads(s)
        except ValueError:
            return s
    return s


def format_value(value) -> str:
    """Text that `parse_value` reads back as ``value``."""
    if value is None:
        return ""
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return "nan" if math.isnan(v) else repr(v)
    if isinstance(value, (list, tuple, dict)):
        from ..jsonio import to_jsonable
        return json.dumps(to_jsonable(value), sort_keys=True)
    s = str(value)
    if parse_value(s) == s and s == s.strip() and "\n" not in s and "\r" not in s \
            and not (s.startswith('"') and s.endswith('"')):
        return s
    return json.dumps(s)


def as_number(value):
    """``value`` as float when it is a real number (not bool), else None."""
    if isinstance(value, (bool, np.bool_)) or value is None:
        return None
    if isinstance(value, (int, float, np.integer, np.floating)):
        return float(value)
    return None
