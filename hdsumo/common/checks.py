"""Checks of the sizes, counts and durations that a user or a file sets: each names what it checks and the
bound, so that a refused value reads as one line ("rollouts must be ..."), never as a traceback or as
gigabytes asked of numpy. The bounds themselves live beside what they bound (``MAX_*`` constants)."""

from __future__ import annotations

import math
import numbers
from typing import Any


def is_whole(value: Any) -> bool:
    """Whether ``value`` is a whole number: an integer type, but not a bool (``True`` is an int in Python,
    and a JSON or TOML ``true`` must not count as 1)."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def check_count(name: str, value: Any, low: int, high: int) -> int:
    """``value`` as an int; raises ValueError naming ``name`` unless it is a whole number (:func:`is_whole`)
    from ``low`` to ``high``."""
    if not is_whole(value) or not low <= value <= high:
        raise ValueError(f"{name} must be a whole number from {low:,} to {high:,}, got {value!r}")
    return int(value)


def check_number(name: str, value: Any, low: float = -math.inf, high: float = math.inf) -> float:
    """``value`` as a float; raises ValueError naming ``name`` unless it is a finite number (not a bool)
    from ``low`` to ``high``."""
    if not isinstance(value, numbers.Real) or isinstance(value, bool) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    if not low <= value <= high:
        raise ValueError(f"{name} must be from {low:g} to {high:g}, got {value!r}")
    return float(value)
