"""Reactive traffic's hand-over rule: which replayed followers an ego's driving forces off their logs.

A follower is in the ego's way when its centre is behind the ego's in a lane that the ego's box touches.
It is handed over to SUMO's car-following model when it is nearer than ``max_gap`` behind the ego (bumper
to bumper) or closes in on it with a time to collision under ``max_ttc``.
"""

from __future__ import annotations

import numpy as np

from hdsumo.datatypes.geometry import Road
from hdsumo.datatypes.road_log import Others


def lanes_touched(road: Road, d: float, width: float) -> list[int]:
    """Lanes (0 = rightmost) under the left and right sides of a box centred at ``d`` [m], ``width`` wide."""
    return [lane for lane in {road.lane_index(d - width / 2), road.lane_index(d + width / 2)} if lane >= 0]


def followers_to_hand_over(
    road: Road,
    s: float,
    d: float,
    v_lon: float,
    length: float,
    width: float,
    others: Others,
    replayed: np.ndarray,
    max_ttc: float,
    max_gap: float,
) -> list[int]:
    """Ids of the vehicles in ``others`` to hand over behind an ego (centre s, d [m], speed along the road
    v_lon [m/s], size [m]); only ids in ``replayed`` (those still following their logs) qualify.

    Args:
        max_ttc: [s] hand over a follower closing in faster than this.
        max_gap: [m] ... or nearer than this.
    """
    gap = (s - length / 2) - (others.s + others.length / 2)
    closing = others.v_lon - v_lon
    with np.errstate(divide="ignore", invalid="ignore"):
        ttc = np.where(closing > 0, gap / closing, np.inf)
    in_way = np.isin(road.lane_of(others.d), lanes_touched(road, d, width)) & (others.s < s)
    near = (gap < max_gap) | (ttc < max_ttc)
    return others.ids[in_way & np.isin(others.ids, replayed) & near].tolist()
