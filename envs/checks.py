"""Typed ranges of config values, one line naming the key, the value and what is allowed (`world_size must be an
int >= 1; got 0`). A bool is no int and no number here (`True` would pass `isinstance(v, int)`), and a number is
finite. envs/ checks its own configs with these; pipeline/ uses them for its settings. modules/ imports nothing
from envs/ and keeps its few checks in LearnerConfig.
"""

from __future__ import annotations

import math
from numbers import Integral, Real
from typing import Any


def is_int(value: Any) -> bool:
    """An int (numpy's included), not a bool."""
    return isinstance(value, Integral) and not isinstance(value, bool)


def is_number(value: Any) -> bool:
    """A finite int or float (numpy's included), not a bool."""
    return isinstance(value, Real) and not isinstance(value, bool) and math.isfinite(value)


def _allowed(kind: str, minimum: float | None, maximum: float | None) -> str:
    if minimum is not None and maximum is not None:
        return f"{kind} in [{minimum}, {maximum}]"
    if minimum is not None:
        return f"{kind} >= {minimum}"
    if maximum is not None:
        return f"{kind} <= {maximum}"
    return kind


def check_int(key: str, value: Any, minimum: int | None = None, maximum: int | None = None, *,
              nullable: bool = False) -> None:
    """`value` is an int within [minimum, maximum] (either bound optional), or None when `nullable`."""
    if nullable and value is None:
        return
    if not is_int(value) or (minimum is not None and value < minimum) or (maximum is not None and value > maximum):
        allowed = _allowed("an int", minimum, maximum)
        raise ValueError(f"{key} must be {'null or ' if nullable else ''}{allowed}; got {value!r}")


def check_number(key: str, value: Any, minimum: float | None = None, maximum: float | None = None, *,
                 positive: bool = False, nullable: bool = False) -> None:
    """`value` is a finite number within [minimum, maximum] (either bound optional), > 0 when `positive`, or None
    when `nullable`."""
    if nullable and value is None:
        return
    if (not is_number(value) or (positive and not value > 0) or (minimum is not None and value < minimum)
            or (maximum is not None and value > maximum)):
        allowed = "a positive number" if positive else _allowed("a number", minimum, maximum)
        raise ValueError(f"{key} must be {'null or ' if nullable else ''}{allowed}; got {value!r}")
