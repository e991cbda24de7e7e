"""Names that moved or went in 0.2, kept working for one release with a ``DeprecationWarning``.

A module whose public name moved defines a module-level ``__getattr__`` that imports the name from its new
home and passes it through :func:`moved` (a removed function becomes a thin wrapper that calls it); code
written against 0.1 keeps running and is told where to look.
"""

from __future__ import annotations

import warnings
from typing import TypeVar

REMOVED_IN = "0.3"

T = TypeVar("T")


def moved(old: str, new: str, value: T) -> T:
    """Warn that ``old`` (a dotted name) is now ``new`` and goes in :data:`REMOVED_IN`; return ``value``."""
    warnings.warn(
        f"{old} is deprecated, use {new}; {old} will be removed in {REMOVED_IN}",
        DeprecationWarning,
        stacklevel=3,  # the caller of the module's __getattr__: the line that names the old attribute
    )
    return value


def no_attribute(module: str, name: str) -> AttributeError:
    """The error a module's ``__getattr__`` raises for a name it does not know (as Python's own)."""
    return AttributeError(f"module {module!r} has no attribute {name!r}")
