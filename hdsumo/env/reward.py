"""What an ego's step earns and reports: the default reward's terms and the ``info`` dict (see the README).

Reward (imitation learners replace it): ``progress_weight`` x metres driven along the road, minus
``collision_penalty`` and ``off_road_penalty``; each term is reported in ``info["reward_terms"]``.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np

from hdsumo.env.config import EnvConfig
from hdsumo.env.ego import Ego


def reward_terms(config: EnvConfig, progress: float, collided: bool, off_road: bool) -> dict[str, float]:
    """The reward's terms for ``progress`` [m] along the road, a collision and leaving the road."""
    return {
        "progress": config.progress_weight * progress,
        "collision": -config.collision_penalty if collided else 0.0,
        "off_road": -config.off_road_penalty if off_road else 0.0,
    }


def ego_info(
    e: Ego,
    recording: str | None,
    frame: int,
    columns: dict[str, np.ndarray],
    xy: tuple[float, float],
    handed_over: Iterable[int],
    collision_with: int = 0,
    off_road: bool = False,
    sumo_collision: bool = False,
    a: tuple[float, float] = (0.0, 0.0),
    terms: dict[str, float] | None = None,
) -> dict[str, Any]:
    """An ego's ``info`` dict at ``frame`` of ``recording`` (its replay's trajectory ``columns``; ``xy`` its
    SUMO front bumper [m]); the defaults are a reset's."""
    row = e.recorded_row(frame)
    return {
        "recording": recording,
        "ego_id": e.id,
        "frame": frame,
        "collision": bool(collision_with),
        "collision_with": collision_with,
        "collision_at_fault": None,
        "sumo_collision": sumo_collision,
        "off_road": off_road,
        "speed": float(np.hypot(e.v_lon, e.v_lat)),
        "acc_lon": a[0],
        "acc_lat": a[1],
        "lane": e.lane,
        "lane_changes": e.lane_changes,
        "distance": e.distance,
        "s": e.s,
        "d": e.d,
        "xy": xy,
        "recorded_xy": None if row is None else (float(columns["x"][row]), float(columns["y"][row])),
        "reward_terms": {} if terms is None else terms,
        "handed_over": sorted(handed_over),
    }
