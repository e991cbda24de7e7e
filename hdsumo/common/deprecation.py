"""Names that moved or went in 0.2, kept working for one release with a ``DeprecationWarning``.

A module that moved into a layer folder in 0.3 (``hdsumo.replay`` is :mod:`hdsumo.sim.replay`) is still
imported by its old name, with a warning: :func:`alias_moved_modules`, called when ``hdsumo`` is imported,
hands out the module itself under the old name (one module object, so its state is shared).

A module whose public name moved defines a module-level ``__getattr__`` that imports the name from its new
home and passes it through :func:`moved` (a removed function becomes a thin wrapper that calls it); code
written against 0.1 keeps running and is told where to look.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import warnings
from collections.abc import Callable
from types import ModuleType
from typing import TypeVar

REMOVED_IN = "0.3"
REMOVED_IN_NEXT = "0.4"  # what moved in 0.3 (the layer folders) stays one more release

T = TypeVar("T")


def moved(old: str, new: str, value: T, removed_in: str = REMOVED_IN) -> T:
    """Warn that ``old`` (a dotted name) is now ``new`` and goes in ``removed_in`` (0.2's moves:
    :data:`REMOVED_IN`; 0.3's: :data:`REMOVED_IN_NEXT`); return ``value``."""
    warnings.warn(
        f"{old} is deprecated, use {new}; {old} will be removed in {removed_in}",
        DeprecationWarning,
        stacklevel=3,  # the caller of the module's __getattr__: the line that names the old attribute
    )
    return value


def no_attribute(module: str, name: str) -> AttributeError:
    """The error a module's ``__getattr__`` raises for a name it does not know (as Python's own)."""
    return AttributeError(f"module {module!r} has no attribute {name!r}")


SHIMS: dict[str, dict[str, str]] = {}
"""Every :func:`moved_attributes` table made so far, by module: what tests/test_imports.py checks against
the layers (a shim's import is a string, so the import graph does not see it)."""


def moved_attributes(module: str, homes: dict[str, str]) -> Callable[[str], object]:
    """A module-level ``__getattr__`` for names that moved to another module in 0.3: name -> its new
    module's dotted name. The new home is imported by name when an old name is used, and only then."""
    SHIMS[module] = dict(homes)

    def __getattr__(name: str) -> object:
        if name in homes:
            value = getattr(importlib.import_module(homes[name]), name)
            return moved(f"{module}.{name}", f"{homes[name]}.{name}", value, REMOVED_IN_NEXT)
        raise no_attribute(module, name)

    return __getattr__


MOVED_MODULES: dict[str, str] = {
    "hdsumo.atomic": "hdsumo.common.atomic",
    "hdsumo.checks": "hdsumo.common.checks",
    "hdsumo.paths": "hdsumo.common.paths",
    "hdsumo.deprecation": "hdsumo.common.deprecation",
    "hdsumo.stats": "hdsumo.common.stats",
    "hdsumo.geometry": "hdsumo.datatypes.geometry",
    "hdsumo.dynamics": "hdsumo.datatypes.dynamics",
    "hdsumo.simulation": "hdsumo.sim.simulation",
    "hdsumo.sumo_setup": "hdsumo.sim.sumo_setup",
    "hdsumo.replay": "hdsumo.sim.replay",
    "hdsumo.render": "hdsumo.sim.render",
    "hdsumo.env_core": "hdsumo.env.core",
    "hdsumo.env_worker": "hdsumo.env.worker",
    "hdsumo.vec_env": "hdsumo.env.vec_env",
    "hdsumo.ego_scenario": "hdsumo.env.ego_scenario",
    "hdsumo.ego": "hdsumo.env.ego",
    "hdsumo.observation": "hdsumo.env.observation",
    "hdsumo.control": "hdsumo.env.control",
    "hdsumo.collision": "hdsumo.env.collision",
    "hdsumo.handover": "hdsumo.env.handover",
    "hdsumo.rollout": "hdsumo.env.rollout",
    "hdsumo.dataset": "hdsumo.data.dataset",
    "hdsumo.builtin": "hdsumo.data.builtin",
    "hdsumo.backends": "hdsumo.data.backends",
    "hdsumo.synth": "hdsumo.data.synth",
    "hdsumo.tasks": "hdsumo.eval.tasks",
    "hdsumo.human": "hdsumo.eval.human",
    "hdsumo.evaluate": "hdsumo.eval.evaluate",
    "hdsumo.metrics": "hdsumo.eval.metrics",
    "hdsumo.realism": "hdsumo.eval.realism",
    "hdsumo.results": "hdsumo.eval.results",
    "hdsumo.experiment": "hdsumo.study.experiment",
    "hdsumo.paper_table": "hdsumo.study.paper_table",
    "hdsumo.report": "hdsumo.study.report",
    "hdsumo.videos": "hdsumo.study.videos",
    "hdsumo.ray_training": "hdsumo.study.ray_training",
}
"""Old dotted module name (0.2) -> its home in a layer folder (0.3); a package's submodules follow it."""


def _new_home(name: str) -> str | None:
    for old, new in MOVED_MODULES.items():
        if name == old or name.startswith(old + "."):
            return new + name[len(old) :]
    return None


class _MovedModules(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds a moved module by its old name; loading it puts the module of the new name in its place."""

    def find_spec(self, fullname: str, path: object = None, target: object = None) -> object:
        if _new_home(fullname) is None:
            return None
        return importlib.machinery.ModuleSpec(fullname, self)

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> None:
        return None  # a placeholder; exec_module swaps the real module in

    def exec_module(self, module: ModuleType) -> None:
        new = _new_home(module.__name__)
        assert new is not None
        warnings.warn(
            f"module {module.__name__} is deprecated, use {new}; "
            f"the old name will be removed in {REMOVED_IN_NEXT}",
            DeprecationWarning,
            stacklevel=2,
        )
        # the import system returns what sys.modules holds under the name once the loader is done
        sys.modules[module.__name__] = importlib.import_module(new)


def alias_moved_modules() -> None:
    """Let ``import hdsumo.<old name>`` find the module in its layer folder (idempotent)."""
    if not any(isinstance(f, _MovedModules) for f in sys.meta_path):
        sys.meta_path.append(_MovedModules())
