"""The one parser of the numbers a request carries: options, points, cells, edits, YAML
fields, form fields. It refuses what is not a number (a bool, a string), what is not
finite (NaN, Infinity, a JSON ``1e400``), integers past 64 bits (hundreds of digits), and
what is out of the field's range, with an error naming the field, before any arithmetic
could overflow.

Every number is also bounded by :data:`MAX_MAGNITUDE`, so nothing derived from one (a
product, a square, a conversion to cells) can reach infinity.
"""
from __future__ import annotations

import math
import numbers as abc
import re
from typing import Any, Callable

import numpy as np

from .errors import InvalidRequest, PlanningError

#: the largest magnitude of any number of a request (ms, cells, metres, multipliers)
MAX_MAGNITUDE = 1e15
#: a number written as text (forms, query strings): ASCII digits only, at most 40 long
TEXT = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d{1,3})?", re.ASCII)

#: ``(field, value, reason) -> the error to raise``
Refusal = Callable[[str, Any, str], PlanningError]


def shown(v: Any) -> Any:
    """A value as an error's details may carry it (JSON-safe, short)."""
    if isinstance(v, bool) or v is None:
        return v
    if isinstance(v, int):
        return v if abs(v) < 2 ** 53 else f"an integer of {len(str(abs(v)))} digits"
    if isinstance(v, float):
        return v if math.isfinite(v) else str(v)
    if isinstance(v, str):
        return v[:80]
    return f"a {type(v).__name__}"


def refused(field: str, value: Any, reason: str) -> InvalidRequest:
    return InvalidRequest(f"{field} {reason}", {"field": field, "value": shown(value),
                                                "reason": reason})


def number(v: Any, field: str, *, minimum: float = -MAX_MAGNITUDE,
           maximum: float = MAX_MAGNITUDE, integer: bool = False, strict: bool = False,
           refuse: Refusal = refused) -> float | int:
    """``v`` (a Python or numpy number) as a float (an int with ``integer``) in
    ``[minimum, maximum]`` (``strict``: above ``minimum``), or ``refuse(field, v, reason)``
    raised."""
    if isinstance(v, bool) or not isinstance(v, abc.Real):
        raise refuse(field, v, "must be a number")
    v = int(v) if isinstance(v, abc.Integral) else float(v)
    if isinstance(v, int):
        if not -MAX_MAGNITUDE <= v <= MAX_MAGNITUDE:      # exact: no float conversion
            raise refuse(field, v, f"must be within ±{MAX_MAGNITUDE:g}")
    elif not math.isfinite(v):
        raise refuse(field, v, "must be finite")
    if integer and not float(v).is_integer():
        raise refuse(field, v, "must be a whole number")
    lo, hi = max(minimum, -MAX_MAGNITUDE), min(maximum, MAX_MAGNITUDE)
    if v < lo or (strict and v == lo):
        raise refuse(field, v, f"must be {'>' if strict else '>='} {lo:g}")
    if v > hi:
        raise refuse(field, v, f"must be at most {hi:g}")
    return int(v) if integer else float(v)


def all_whole(values: Any, limit: float = MAX_MAGNITUDE) -> bool:
    """True when every one of ``values`` (an array of floats, as a parsed body holds them)
    is a number that :func:`number` takes as a whole number within ``±limit``: the fast
    path of many cells at once. When it is False, parse each with :func:`number` for the
    error that names the field."""
    a = np.asarray(values, np.float64)
    lim = min(limit, MAX_MAGNITUDE)
    return bool(np.isfinite(a).all() and (a == np.round(a)).all() and (np.abs(a) <= lim).all())


def number_text(text: str, field: str, **bounds: Any) -> float | int:
    """A number written as text (a form field, a query parameter) through :func:`number`."""
    refuse = bounds.get("refuse", refused)
    s = text.strip() if isinstance(text, str) else text
    if not isinstance(s, str) or not TEXT.fullmatch(s):
        raise refuse(field, text, "must be a number written in ASCII digits")
    return number(float(s), field, **bounds)
