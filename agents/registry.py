"""The ``--algo`` names: one table of the built-in drivers, and the two registries that resolve a name.

A saved policy folder names its algorithm (``policy.json``'s ``algo``) and loads through :data:`POLICIES`;
``hdsumo train --algo`` finds its trainer in :data:`TRAINERS`. A built-in class is imported when its name
is first looked up (``gail`` pulls in Stable-Baselines3), so importing this module imports no driver.
Other drivers join with :meth:`Registry.register` (``register_policy``, ``register_trainer``).
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator, MutableMapping
from typing import Any

BUILTIN: dict[str, tuple[str, str, str | None]] = {
    # algo: (module, its Policy class, its Trainer class; None: nothing trains it)
    "bc": ("hdsumo.agents.bc", "BCPolicy", "BCTrainer"),
    "mdn-bc": ("hdsumo.agents.mdn", "MDNPolicy", "MDNTrainer"),
    "gan": ("hdsumo.agents.gan", "GANPolicy", "GANTrainer"),
    "gail": ("hdsumo.agents.gail", "GAILPolicy", "GAILTrainer"),
    "air-gail": ("hdsumo.agents.air_gail", "AIRGAILPolicy", "AIRGAILTrainer"),
    # the untrained reference of the realism score, evaluated like any policy
    "constant-velocity": ("hdsumo.agents.constant", "ConstantVelocityPolicy", None),
}


class Registry(MutableMapping[str, type]):
    """``algo`` name -> class. Built-in entries are ``(module, class name)`` until first looked up.

    Args:
        kind: what it holds, for messages ("policy", "trainer").
        builtin: algo name -> (module, class name).
    """

    def __init__(self, kind: str, builtin: dict[str, tuple[str, str]]) -> None:
        self.kind = kind
        self._entries: dict[str, Any] = dict(builtin)

    def __getitem__(self, algo: str) -> type:
        entry = self._entries[algo]
        if isinstance(entry, tuple):
            module, name = entry
            entry = self._entries[algo] = getattr(importlib.import_module(module), name)
        return entry

    def __setitem__(self, algo: str, cls: type) -> None:
        self._entries[algo] = cls

    def __delitem__(self, algo: str) -> None:
        del self._entries[algo]

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def resolve(self, algo: str) -> type:
        """The class of ``algo``; raises ValueError naming the known ones."""
        if algo not in self._entries:
            raise ValueError(f"unknown algo {algo!r} (known: {', '.join(sorted(self._entries))})")
        return self[algo]

    def register(self, cls: Any) -> Any:
        """Class decorator: add ``cls`` under its ``algo`` name, refusing an empty or taken one."""
        if not cls.algo or cls.algo in self._entries:
            raise ValueError(f"{self.kind} algo name {cls.algo!r} is empty or registered twice")
        self._entries[cls.algo] = cls
        return cls


POLICIES = Registry("policy", {algo: (module, p) for algo, (module, p, _) in BUILTIN.items()})
"""``algo`` name -> :class:`~hdsumo.agents.common.Policy` class."""

TRAINERS = Registry("trainer", {algo: (module, t) for algo, (module, _, t) in BUILTIN.items() if t})
"""``--algo`` name -> :class:`~hdsumo.agents.train.Trainer` class."""


def registered_here() -> tuple[str, ...]:
    """The modules of the drivers registered in this process beyond the built-in table (a script's, a
    test's), for worker processes to import so that they know those drivers too.

    Taken from the registered classes themselves, never from a file: a manifest, policy or run folder
    names an ``algo``, and nothing it holds decides which code is imported.
    """
    modules = {
        cls.__module__
        for registry in (POLICIES, TRAINERS)
        for cls in registry._entries.values()
        if not isinstance(cls, tuple)
    }
    builtin = {module for module, _, _ in BUILTIN.values()}
    return tuple(sorted(modules - builtin - {"__main__"}))  # a worker's __main__ is its own
