"""The ``--algo`` names: one table of the built-in drivers, and the two registries that resolve a name.

A saved policy folder names its algorithm (``policy.json``'s ``algo``) and loads through :data:`POLICIES`;
``hdsumo train --algo`` finds its trainer in :data:`TRAINERS`. A built-in class is imported when its name
is first looked up (``gail`` pulls in Stable-Baselines3), so importing this module imports no driver.

Other drivers join in two ways:

* a script registers its classes with :meth:`Registry.register` (``register_policy``, ``register_trainer``);
* an installed distribution declares them in the entry-point group :data:`GROUP` (``docs/drivers.md``)::

      [project.entry-points."hdsumo.drivers"]
      linear = "linear_driver:LinearTrainer"   # a Trainer subclass: its policy_class is the policy
      still = "still_driver:StillPolicy"       # or a Policy subclass, for a driver nothing trains

  The entry point's name is the ``algo`` (and must equal the class's ``algo``). The group is read only when a
  name is neither built in nor registered, and a plugin is imported only when its own name is looked up.
  A plugin may not take a built-in name: while one that does is installed, every look-up among the
  plugins fails naming it (the built-ins keep working), rather than one name meaning two drivers.

A ``policy.json`` names an ``algo`` only: it is resolved among these names, never as a module or a path.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator, MutableMapping
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from importlib.metadata import EntryPoint

GROUP = "hdsumo.drivers"
"""The entry-point group installed distributions declare their drivers in."""

BUILTIN: dict[str, tuple[str, str, str | None]] = {
    # algo: (module, its Policy class, its Trainer class; None: nothing trains it)
    "bc": ("hdsumo.agents.bc", "BCPolicy", "BCTrainer"),
    "mdn-bc": ("hdsumo.agents.mdn", "MDNPolicy", "MDNTrainer"),
    "gan": ("hdsumo.agents.gan", "GANPolicy", "GANTrainer"),
    "gail": ("hdsumo.agents.gail", "GAILPolicy", "GAILTrainer"),
    "air-gail": ("hdsumo.agents.air_gail", "AIRGAILPolicy", "AIRGAILTrainer"),
    "catk-bc": ("hdsumo.agents.catk", "CATKPolicy", "CATKTrainer"),
    # the untrained reference of the realism score, evaluated like any policy
    "constant-velocity": ("hdsumo.agents.constant", "ConstantVelocityPolicy", None),
}


class PluginError(ValueError):
    """An installed plugin driver is refused (a built-in's name, two of one name, not a driver) or does
    not import; the message names its distribution and entry point."""


class Registry(MutableMapping[str, type]):
    """``algo`` name -> class. Built-in entries are ``(module, class name)`` until first looked up.

    Args:
        kind: what it holds, for messages ("policy", "trainer").
        builtin: algo name -> (module, class name).
    """

    def __init__(self, kind: str, builtin: dict[str, tuple[str, str]]) -> None:
        self.kind = kind
        self._entries: dict[str, Any] = dict(builtin)
        self._absent: set[str] = set()  # plugin names loaded that have no class here (a policy-only driver)

    def __getitem__(self, algo: str) -> type:
        if algo not in self._entries and isinstance(algo, str) and algo:
            _load_plugin(algo)  # an installed distribution's, if one declares it (KeyError otherwise)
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
        """The class of ``algo``, built in, registered or an installed plugin's.

        Raises:
            PluginError: the plugin named ``algo`` is refused or does not import.
            ValueError: ``algo`` is unknown (the message names the known ones) or, for trainers, names a
                plugin driver nothing trains.
        """
        if not isinstance(algo, str):  # policy.json is data: its algo may be anything
            raise ValueError(f"algo must be a string, got {algo!r}")
        try:
            return self[algo]
        except KeyError:
            pass
        if algo in self._absent:
            raise ValueError(f"{algo!r} is a driver nothing trains (its plugin names a policy only)")
        raise ValueError(f"unknown algo {algo!r} (known: {', '.join(self.names())})")

    def names(self) -> list[str]:
        """Every known name, installed plugins' included (read from their metadata, not imported); a
        refused plugin is left out here (its look-up says why)."""
        try:
            plugins = set(_plugin_entry_points())
        except PluginError:
            plugins = set()
        return sorted((set(self._entries) | plugins) - self._absent)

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


BUDGETS = ("epochs", "timesteps")
"""A trainer's possible ``budget_field``: what ``hdsumo train --epochs/--timesteps`` and a protocol's
``[quick]`` table set (``hdsumo.study.protocol_checks.QUICK_BUDGETS``)."""

_PLUGINS: dict[str, str] = {}
"""algo -> the plugin it was loaded from ("DIST VERSION: NAME = VALUE"), for messages and registered_here."""


def _describe(ep: EntryPoint) -> str:
    dist = getattr(ep, "dist", None)
    where = f"distribution {dist.name} {dist.version}" if dist is not None else "an unnamed distribution"
    return f"{where}, entry point {ep.name} = {ep.value!r} in group {GROUP}"


def _plugin_entry_points() -> dict[str, EntryPoint]:
    """The group's entry points by name, read from the installed distributions' metadata (nothing is
    imported). Raises PluginError on one that takes a built-in name, or two that claim one name."""
    from importlib.metadata import entry_points

    found: dict[str, EntryPoint] = {}
    for ep in entry_points(group=GROUP):
        if ep.name in BUILTIN:
            raise PluginError(f"{_describe(ep)}: {ep.name!r} is a built-in driver's name; a plugin cannot "
                              "take it (rename the entry point, or uninstall the distribution)")  # fmt: skip
        if ep.name in found and found[ep.name].value != ep.value:  # the same one twice on sys.path is one
            raise PluginError(f"{_describe(ep)}: {ep.name!r} is also declared by {_describe(found[ep.name])}")
        found[ep.name] = ep
    return found


def _load_plugin(algo: str) -> None:
    """Import the plugin named ``algo`` and register its classes in both registries; nothing when no
    installed distribution declares it."""
    ep = _plugin_entry_points().get(algo)
    if ep is None:
        return
    where = _describe(ep)
    try:
        obj = ep.load()
    except Exception as err:  # noqa: BLE001 - any error of someone else's import is theirs, named as such
        raise PluginError(f"{where}: does not import ({type(err).__name__}: {err})") from None
    # the base classes, imported as the built-in drivers are (their modules import this one)
    policy_base = getattr(importlib.import_module("hdsumo.agents.common"), "Policy")  # noqa: B009
    trainer_base = getattr(importlib.import_module("hdsumo.agents.train"), "Trainer")  # noqa: B009
    trainer: Any = None
    if isinstance(obj, type) and issubclass(obj, trainer_base):
        trainer, policy = obj, getattr(obj, "policy_class", None)
        if not (isinstance(policy, type) and issubclass(policy, policy_base)):
            raise PluginError(f"{where}: its policy_class is not a hdsumo Policy subclass ({policy!r})")
        _check_trainer(where, trainer)
    elif isinstance(obj, type) and issubclass(obj, policy_base):
        policy = obj
    else:
        raise PluginError(f"{where}: names {obj!r}, not a hdsumo Trainer or Policy subclass")
    for cls in (c for c in (trainer, policy) if c is not None):
        if cls.algo != algo:
            raise PluginError(f"{where}: {cls.__name__}.algo is {cls.algo!r}, not the entry point's name")
    POLICIES._entries[algo] = policy
    if trainer is None:
        TRAINERS._absent.add(algo)
    else:
        TRAINERS._entries[algo] = trainer
    _PLUGINS[algo] = where


def _check_trainer(where: str, trainer: Any) -> None:
    """What ``hdsumo train`` and protocols rely on, checked at load rather than mid-run."""
    import dataclasses

    config_class = getattr(trainer, "config_class", None)
    if not (isinstance(config_class, type) and dataclasses.is_dataclass(config_class)):
        raise PluginError(f"{where}: {trainer.__name__}.config_class is not a dataclass ({config_class!r})")
    names = {f.name for f in dataclasses.fields(config_class)}
    if trainer.budget_field not in BUDGETS or trainer.budget_field not in names:
        raise PluginError(
            f"{where}: {trainer.__name__}.budget_field must be one of {', '.join(BUDGETS)} and a field of "
            f"{config_class.__name__}, got {trainer.budget_field!r}"
        )


def trainable() -> str:
    """The ``--algo`` names for help texts: the built-in trainers, then the installed plugins' (read from
    metadata, not imported; a refused one is left out, its look-up says why)."""
    names = ", ".join(algo for algo, (_, _, trainer) in BUILTIN.items() if trainer)
    try:
        plugins = sorted(_plugin_entry_points())
    except PluginError:
        plugins = []
    return names + (f"; installed plugins: {', '.join(plugins)}" if plugins else "")


def registered_here() -> tuple[str, ...]:
    """The modules of the drivers registered in this process beyond the built-in table (a script's, a
    test's), for worker processes to import so that they know those drivers too.

    Taken from the registered classes themselves, never from a file: a manifest, policy or run folder
    names an ``algo``, and nothing it holds decides which code is imported.
    """
    modules = {
        cls.__module__
        for registry in (POLICIES, TRAINERS)
        for algo, cls in registry._entries.items()
        if not isinstance(cls, tuple) and algo not in _PLUGINS  # a worker loads a plugin's itself
    }
    builtin = {module for module, _, _ in BUILTIN.values()}
    return tuple(sorted(modules - builtin - {"__main__"}))  # a worker's __main__ is its own
