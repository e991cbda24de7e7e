"""hdsumo: highD recordings in SUMO for human-like highway driving research.

Importing it registers ``hdsumo/HighD-v0`` and ``hdsumo/HighDMulti-v0`` with Gymnasium (as
``import highway_env`` does); the entry points are strings, so nothing else is imported or started.
"""

from importlib.metadata import PackageNotFoundError, version

import gymnasium

from hdsumo.common.deprecation import alias_moved_modules

try:
    __version__ = version("hdsumo")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0"


def register_envs() -> None:
    """Register ``hdsumo/HighD-v0`` and ``hdsumo/HighDMulti-v0`` with Gymnasium (idempotent)."""
    if "hdsumo/HighD-v0" not in gymnasium.registry:
        gymnasium.register(id="hdsumo/HighD-v0", entry_point="hdsumo.env.envs:HighDEnv")
    if "hdsumo/HighDMulti-v0" not in gymnasium.registry:
        # Its dict-per-agent API is PettingZoo's, not Gymnasium's, so Gymnasium's checker must stay off.
        gymnasium.register(
            id="hdsumo/HighDMulti-v0", entry_point="hdsumo.env.envs:HighDMultiEnv", disable_env_checker=True
        )


register_envs()
alias_moved_modules()  # 0.2's flat module names (hdsumo.replay, ...) for one more release
