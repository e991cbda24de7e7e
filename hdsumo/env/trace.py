"""One episode's record, :class:`Trace`: what a rollout in the environment (or a recorded driver, read
from the log) leaves behind for the metrics (:mod:`hdsumo.eval.metrics`) to measure."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hdsumo.env.observation import feature_names

_FEATURES = {name: i for i, name in enumerate(feature_names())}
V_LON, V_LAT = _FEATURES["v_lon"], _FEATURES["v_lat"]
"""Columns of the observation holding the ego's own longitudinal and lateral speed [m/s]."""


@dataclass(frozen=True)
class Trace:
    """One episode, driven by a policy or recorded, at decision-step resolution (T steps).

    Attributes:
        obs: (T, OBS_DIM) the observation each action was chosen on (raw units, see
            :mod:`hdsumo.env.observation`); row 0 is the ego's first recorded state.
        actions: (T, 2) (a_lon, a_lat) [m/s^2] held over each step.
        dt: [s] length of a decision step.
        log_error: (T,) [m] distance of the ego's front bumper from the recorded one after each step, NaN
            where the log has ended; zeros for the recorded driver.
        distance: [m] driven along the road.
        lane_changes: lane changes over the episode.
        collision_with: id of the vehicle hit (0: none).
        off_road: whether the episode ended with the ego off the carriageway.
    """

    obs: np.ndarray
    actions: np.ndarray
    dt: float
    log_error: np.ndarray
    distance: float
    lane_changes: int
    collision_with: int = 0
    off_road: bool = False

    def __post_init__(self) -> None:
        if (
            self.obs.ndim != 2
            or self.actions.shape != (len(self.obs), 2)
            or len(self.log_error) != len(self.obs)
        ):
            raise ValueError(
                f"trace arrays disagree: obs {self.obs.shape}, actions {self.actions.shape}, "
                f"log_error {self.log_error.shape}"
            )
