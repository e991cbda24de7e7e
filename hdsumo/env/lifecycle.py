"""The scenarios an environment's episodes run in, and the replay (SUMO) of the current one.

:class:`ScenarioReplays` loads each scenario of the config at its first use and keeps it (with its
:class:`hdsumo.sim.replay.Replay`, so that switching back to a scenario only restarts SUMO); it starts,
moves to a frame and closes the current scenario's replay for :class:`hdsumo.env.core.EnvCore`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hdsumo.env.config import EnvConfig
from hdsumo.env.ego_scenario import EgoScenario, load_ego_scenario
from hdsumo.sim.replay import Replay


class ScenarioReplays:
    """The config's scenarios, loaded when first used, and the replay of the current one.

    Args:
        config: the environment's :class:`hdsumo.env.EnvConfig` (scenarios, ego classes and coverage).
        gui: run the replays in sumo-gui.
    """

    def __init__(self, config: EnvConfig, gui: bool = False) -> None:
        self.config = config
        self._gui = gui
        self._loaded: dict[str, EgoScenario] = {}
        self.replay: Replay | None = None  # of the current scenario, once an episode has started
        self.current: str | None = None  # name of the current scenario

    def scenario(self, name: str) -> EgoScenario:
        """A scenario of the config's ``scenario_root``, loaded at its first use."""
        if name not in self._loaded:
            c = self.config
            self._loaded[name] = load_ego_scenario(name, c.scenario_root, c.ego_classes, c.min_ego_coverage)
        return self._loaded[name]

    @property
    def loaded(self) -> EgoScenario:
        """The current scenario (an episode has started)."""
        return self._loaded[self.current]

    def pick_scenario(self, options: dict[str, Any], rng: np.random.Generator) -> tuple[str, EgoScenario]:
        """``options["recording"]``, else one of the config's scenarios drawn with ``rng``."""
        c = self.config
        name = options.get("recording")
        if name is None:
            name = c.scenarios[int(rng.integers(len(c.scenarios)))]
        return str(name), self.scenario(str(name))

    def eligible(self, name: str, loaded: EgoScenario) -> np.ndarray:
        """The ids an ego may be sampled from; raises ValueError without any."""
        if len(loaded.eligible) == 0:
            raise ValueError(f"{name}: no vehicle eligible as ego (classes {self.config.ego_classes})")
        return loaded.eligible

    def start(self, name: str, frame: int, direction: int, ego_ids: list[int]) -> Replay:
        """Scenario ``name``'s replay at ``frame`` with carriageway ``direction`` shown, less the egos'
        logs: the running one if it is that scenario's and alive, else (re)started."""
        loaded = self.scenario(name)
        if self.replay is None or self.current != name or not self.replay.alive():
            if self.replay is not None:
                self.replay.close()
            if loaded.replay is None:  # kept per scenario: switching back only restarts SUMO
                # The episode records collisions itself; SUMO's warnings (emergency braking of handed-over
                # vehicles, its own collision notes) would only flood the console of a batch evaluation.
                loaded.replay = Replay(loaded.scenario, sumo_args=["--no-warnings", "true"], gui=self._gui)
            self.replay = loaded.replay
            self.replay.start(frame)
            self.current = name
        self.replay.jump(frame, directions=(direction,), exclude=ego_ids)
        return self.replay

    def close(self) -> None:
        if self.replay is not None:
            self.replay.close()
            self.replay = None
        self.current = None
