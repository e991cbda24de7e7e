"""The environments' configuration, :class:`EnvConfig`, and the traffic modes they replay.

Light (no gymnasium environment, no SUMO): the simulation (:mod:`hdsumo.env.core`) and the environments
(:mod:`hdsumo.env.envs`) both import it, and neither imports the other.
"""

from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass, field, fields, replace
from typing import Any

from hdsumo.common.paths import SCENARIO_ROOT
from hdsumo.env.control import ControlConfig
from hdsumo.env.observation import ObservationConfig

TRAFFIC_MODES = ("replay", "reactive")
"""``"replay"``: everyone follows its log; ``"reactive"``: followers in the ego's way are handed over to
SUMO's IDM (see :data:`hdsumo.sim.replay.IDM_TYPES`)."""

CONTROL_FIELDS = tuple(f.name for f in fields(ControlConfig))
"""The :class:`ControlConfig` fields that 0.2's :class:`EnvConfig` had flat (deprecated there in 0.3)."""


def check_traffic(value: Any) -> str:
    """``value`` if it is one of :data:`TRAFFIC_MODES`; raises ValueError naming them otherwise."""
    if value not in TRAFFIC_MODES:
        raise ValueError(f"traffic must be {' or '.join(map(repr, TRAFFIC_MODES))}, got {value!r}")
    return value


@dataclass(frozen=True)
class EnvConfig:
    """Configuration of :class:`hdsumo.env.HighDEnv` and :class:`hdsumo.env.HighDMultiEnv` (units in
    comments).

    ``control`` (a :class:`hdsumo.env.control.ControlConfig`) owns the action variant, its ranges and grid
    and the decision interval. 0.2's flat control keywords (``EnvConfig(action_type="discrete")``) and
    attributes (``config.frames_per_action``) still work, with a DeprecationWarning, until 0.4; an
    environment's keyword arguments (``gym.make("hdsumo/HighD-v0", action_type="discrete")``) name them
    without one (:meth:`override`).
    """

    scenarios: tuple[str, ...] = ("track_07",)  # scenario names under scenario_root, or folders
    scenario_root: str = SCENARIO_ROOT
    control: ControlConfig = field(default_factory=ControlConfig)
    ego_classes: tuple[str, ...] = ("Car",)  # classes an ego is sampled from
    min_ego_coverage: float = 0.8  # an eligible ego is recorded over this fraction of the stretch
    observation: ObservationConfig = field(default_factory=ObservationConfig)
    traffic: str = TRAFFIC_MODES[0]  # one of TRAFFIC_MODES
    handover_ttc: float = 3.0  # [s] hand over a follower closing in on the ego faster than this
    handover_gap: float = 5.0  # [m] ... or nearer than this behind it
    cut_in_window: float = 3.0  # [s] a collision this soon after the ego entered a lane may be its cut-in
    cut_in_gap: float = 10.0  # [m] ... if it left less than this to the follower there
    progress_weight: float = 0.01  # reward per metre along the road
    collision_penalty: float = 1.0
    off_road_penalty: float = 1.0

    def __post_init__(self) -> None:
        if isinstance(self.scenarios, str):
            object.__setattr__(self, "scenarios", (self.scenarios,))
        object.__setattr__(self, "scenarios", tuple(str(s) for s in self.scenarios))
        if not self.scenarios:
            raise ValueError("scenarios must name at least one scenario")
        if isinstance(self.control, dict):
            object.__setattr__(self, "control", ControlConfig(**self.control))
        if not isinstance(self.control, ControlConfig):  # 0.2's third positional field was action_type
            raise TypeError(f"control must be a ControlConfig, got {self.control!r}")
        check_traffic(self.traffic)
        if self.handover_ttc <= 0 or self.handover_gap < 0:
            raise ValueError("handover_ttc must be positive and handover_gap non-negative")
        if not 0 < self.min_ego_coverage <= 1:
            raise ValueError(f"min_ego_coverage must be in (0, 1], got {self.min_ego_coverage}")
        if isinstance(self.observation, dict):
            object.__setattr__(self, "observation", ObservationConfig(**self.observation))

    def override(self, **settings: Any) -> EnvConfig:
        """A copy with these settings: fields of this class, or of :class:`ControlConfig` by their names
        (they change :attr:`control`'s); the environments' keyword arguments. Unknown names raise
        TypeError."""
        flat = {name: settings.pop(name) for name in CONTROL_FIELDS if name in settings}
        if flat:
            settings["control"] = replace(settings.get("control", self.control), **flat)
        return replace(self, **settings) if settings else self

    def __getattr__(self, name: str) -> Any:
        # only names that are not attributes get here: 0.2's flat control fields, read through the control
        if name in CONTROL_FIELDS:
            _warn_flat(f"EnvConfig.{name}", f"EnvConfig.control.{name}")
            return getattr(self.control, name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")


def _warn_flat(old: str, new: str) -> None:
    warnings.warn(
        f"{old} is deprecated, use {new}; the flat control fields of EnvConfig will be removed in 0.4",
        DeprecationWarning,
        stacklevel=3,
    )


def _accept_flat_control(init: Any) -> Any:
    """The dataclass's ``__init__``, also taking 0.2's flat control fields (with a DeprecationWarning):
    they set those of ``control`` (given, else the default)."""

    @functools.wraps(init)
    def __init__(self: EnvConfig, *args: Any, **kwargs: Any) -> None:
        flat = {name: kwargs.pop(name) for name in CONTROL_FIELDS if name in kwargs}
        if flat:
            _warn_flat(f"EnvConfig({', '.join(flat)}=...)", "EnvConfig(control=ControlConfig(...))")
            control = kwargs.get("control") or ControlConfig()
            if isinstance(control, dict):
                control = ControlConfig(**control)
            kwargs["control"] = replace(control, **flat)
        init(self, *args, **kwargs)

    return __init__


EnvConfig.__init__ = _accept_flat_control(EnvConfig.__init__)  # type: ignore[method-assign]
