"""One episode's record, :class:`Trace`: what a rollout in the environment (or a recorded driver, read
from the log) leaves behind for the metrics (:mod:`hdsumo.eval.metrics`) to measure; the one definition of
its lane changes (:func:`lane_changes`) and distance (:func:`distance`), which the environment's step loop,
the Human baseline and the paper table's every-vehicle pass all count with; and its events
(:func:`episode_events`, columns :data:`EVENT_COLUMNS`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from hdsumo.env.observation import feature_names

FEATURE_INDEX = {name: i for i, name in enumerate(feature_names())}
"""Observation feature name -> its column in an observation (:func:`hdsumo.env.observation.feature_names`)."""
V_LON, V_LAT = FEATURE_INDEX["v_lon"], FEATURE_INDEX["v_lat"]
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


def lane_changes(lanes: Sequence[int] | np.ndarray) -> int:
    """Lane changes along a series of road-frame lane indices (n,) (:meth:`hdsumo.datatypes.geometry.Road.
    lane_of` of the centre's d; -1 off the carriageway): how often an index differs from the last one on the
    carriageway before it. Off-carriageway entries count nothing and keep the lane, so there and back is two
    changes and a one-frame flicker into the next lane two. The environment calls it on (its lane, its lane
    now) every frame, the recorded drivers' logs on their whole series."""
    lanes = np.asarray(lanes)
    on_road = lanes[lanes >= 0]
    return int(np.count_nonzero(on_road[1:] != on_road[:-1]))


def distance(s: Sequence[float] | np.ndarray) -> float:
    """[m] driven along the road over a series of road positions s (n,) [m] at the ends of its steps: the
    steps' progress summed in order, as the environment accrues it step by step (the same floats, which
    s[-1] - s[0] is not to the last bit); 0 for fewer than two."""
    # plain floats: the same subtractions and the same left-to-right sum as np.diff and sum, without numpy's
    # per-call cost, which the environment pays on (s before, s after) at every decision
    s = s.astype(np.float64).tolist() if isinstance(s, np.ndarray) else [float(x) for x in s]
    return float(sum((b - a for a, b in zip(s, s[1:], strict=False)), 0.0))


EVENT_COLUMNS: tuple[tuple[str, str], ...] = (
    ("collision_time", "float64"),  # [s] from the episode's start; NaN without a collision
    ("collision_x", "float64"),  # [m] SUMO x, y and road s of the ego there
    ("collision_y", "float64"),
    ("collision_s", "float64"),
    ("collision_at_fault", "float64"),  # 1: the ego caused it, 0: it was hit; NaN without one
    ("handed_over", "int64"),  # vehicles handed over to SUMO's car following (reactive traffic)
    ("end", "str"),  # "collision", "off_road" or "end"
    ("steps", "int64"),  # decision steps
    ("collision_with", "int64"),  # id of the vehicle hit (0: none)
    ("sumo_collision", "bool"),  # SUMO reported one as well
)
"""An episode's events (:func:`episode_events`), in the episode row's order (name, dtype)."""


def episode_events(steps: int, end: str = "end", **events: Any) -> dict[str, Any]:
    """An episode's events, keyed and ordered by :data:`EVENT_COLUMNS`; those not given are an episode's
    without a collision (NaN, 0, False). Raises ValueError for a name not among them."""
    names = [name for name, _ in EVENT_COLUMNS]
    if unknown := sorted(set(events) - set(names)):
        raise ValueError(f"unknown episode events {unknown} (known: {', '.join(names)})")
    quiet = {"collision_with": 0, "sumo_collision": False, "handed_over": 0}
    given = {**events, "end": end, "steps": int(steps)}
    return {name: given.get(name, quiet.get(name, np.nan)) for name in names}


def recorded_counts(frame: np.ndarray, s: np.ndarray, lane: np.ndarray, k: int) -> tuple[float, int]:
    """(:func:`distance` [m], :func:`lane_changes`) of one recorded vehicle's log, counted over what an
    episode of a policy replaying it exactly (the environment's ego held on its log) drives: from its first
    frame until a whole interval of ``k`` frames no longer remains (the environment's truncation,
    :func:`hdsumo.env.control.interval_remains`), its distance at the ends of the decision steps.

    Args:
        frame: (n,) its frames, every one, ascending.
        s: (n,) its centre's road s [m] there.
        lane: (n,) its road-frame lane index there (:meth:`hdsumo.datatypes.geometry.Road.lane_of`).
        k: frames per decision step.
    """
    from hdsumo.env.control import interval_remains

    first = frame[0]
    # the first frame after the start without a whole interval left (the last always lacks one)
    end = 1 + int(np.argmax(~interval_remains(frame[1:], frame[-1], k))) if len(frame) > 1 else 0
    steps = np.flatnonzero((frame[:end] - first) % k == 0)
    return distance(s[np.append(steps, end)]), lane_changes(lane[: end + 1])
