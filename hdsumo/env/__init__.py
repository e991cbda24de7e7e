"""The environments (Gymnasium ``HighDEnv``, PettingZoo ``HighDMultiEnv`` in ``envs``, their vector forms)
and their pure kernels: ``config`` (``EnvConfig``), ``control``, ``observation``, the ego (``ego``,
``ego_scenario``), ``collision``, ``handover``; ``core`` is the step loop over ``lifecycle`` (scenarios and
their replay), ``reward`` (reward and info) and ``pictures``; ``rollout`` runs a policy through them and
records its ``trace`` (where lane changes and distance are defined, once).

May import: :mod:`hdsumo.common`, :mod:`hdsumo.datatypes`, :mod:`hdsumo.sim`, :mod:`hdsumo.converters`.

``import hdsumo.env`` loads nothing heavy: ``HighDEnv`` and ``HighDMultiEnv`` (and the rest of
:mod:`hdsumo.env.envs`) are loaded when first named; ``EnvConfig`` (:mod:`hdsumo.env.config`) is light.
"""

import importlib
from typing import Any


def __getattr__(name: str) -> Any:
    # PEP 562: the kernels (observation, control) are imported by light layers without gymnasium or SUMO
    if name.startswith("__"):
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    if name == "register_envs":  # moved to the package in 0.2 (importing hdsumo registers the envs)
        from hdsumo import register_envs
        from hdsumo.common.deprecation import moved

        return moved(f"{__name__}.{name}", "hdsumo.register_envs", register_envs)
    if name == "EnvConfig":  # light: configuring an environment starts none
        return importlib.import_module("hdsumo.env.config").EnvConfig
    # import_module, not "from hdsumo.env import envs": that would ask this very __getattr__ for "envs"
    return getattr(importlib.import_module("hdsumo.env.envs"), name)
