"""Collisions of an ego with the vehicles around it, and who is at fault: pure functions of road-frame boxes.

Boxes are in the road frame of :mod:`hdsumo.datatypes.geometry` (centre s, d [m], heading psi [rad], length
and width [m]); the vehicles around the ego are :class:`hdsumo.datatypes.road_log.Others`. An ego collides
with the first box that overlaps its own (separating-axis test, touching is no overlap). It is at fault when
it ran into a vehicle ahead; when it hit one beside it while moving towards it faster than that one moved
towards it; or when it entered the lane shortly before, leaving too small a gap to the follower there (a
cut-in). Otherwise the other vehicle drove into the ego.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from hdsumo.common.deprecation import moved_attributes
from hdsumo.datatypes.geometry import Road, obb_overlap

if TYPE_CHECKING:
    from hdsumo.datatypes.road_log import Others


def first_overlap(s: float, d: float, psi: float, length: float, width: float, others: Others) -> int | None:
    """Row in ``others`` of the first box overlapping the ego's box, or None."""
    # Cheap bound first: only boxes whose axis-aligned hulls in the road frame overlap need the exact test
    # (the circumscribed circles would also pass every car alongside in the next lane). The ego's hull as
    # half_extents computes it, in scalar math: this runs every frame.
    c_e, s_e = abs(math.cos(psi)), abs(math.sin(psi))
    reach_s, reach_d = (length * c_e + width * s_e) / 2, (length * s_e + width * c_e) / 2
    # s and d at once (columns 0, 1 of the table, their hull's reach 7, 8): the same comparisons in half the
    # numpy calls, which cost more than their arithmetic on a frame's dozen vehicles
    t = others.table
    inside = np.abs(t[:, :2] - (s, d)) < t[:, 7:] + (reach_s, reach_d)
    near = (inside[:, 0] & inside[:, 1]).nonzero()[0]
    if len(near) == 0:
        return None
    hit = obb_overlap(
        (s, d, psi, length, width),
        (others.s[near], others.d[near], others.psi[near], others.length[near], others.width[near]),
    )
    return int(near[hit][0]) if hit.any() else None


def at_fault(
    s: float, d: float, v_lat: float, length: float, width: float, others: Others, k: int, cut_in: bool
) -> bool:
    """Whether an ego (centre s, d [m], lateral speed v_lat [m/s], size [m]) is at fault for its collision
    with row ``k`` of ``others``; ``cut_in``: it had just cut in (:func:`is_cut_in`)."""
    ds, dd = others.s[k] - s, others.d[k] - d
    # Boxes that overlap less along the road than across it met end to end; otherwise side by side.
    end_to_end = (length + others.length[k]) / 2 - abs(ds) < (width + others.width[k]) / 2 - abs(dd)
    beside = not end_to_end
    towards_other, towards_ego = np.sign(dd) * v_lat, -np.sign(dd) * others.v_lat[k]
    side_swipe = beside and towards_other > max(towards_ego, 0.0)
    return bool((ds > 0 and not beside) or side_swipe or cut_in)


def is_cut_in(since_entry: float, gap: float, window: float, min_gap: float) -> bool:
    """Whether a lane entry ``since_entry`` [s] ago that left ``gap`` [m] to the follower is a cut-in: it was
    at most ``window`` [s] ago and left less than ``min_gap`` [m]."""
    return since_entry <= window and gap < min_gap


def follower_gap(road: Road, s: float, length: float, others: Others, lane: int) -> float:
    """Bumper-to-bumper gap [m] from an ego (centre s, length [m]) to the nearest vehicle behind it in
    ``lane``; infinite without one."""
    behind = (road.lane_of(others.d) == lane) & (others.s < s)
    gaps = (s - length / 2) - (others.s[behind] + others.length[behind] / 2)
    return float(gaps.min()) if len(gaps) else float("inf")


# the vehicle-state type and its hull moved to the data model in 0.3: the road-frame log is made of them
__getattr__ = moved_attributes(
    __name__,
    {
        "Others": "hdsumo.datatypes.road_log",
        "OTHERS_COLUMNS": "hdsumo.datatypes.road_log",
        "half_extents": "hdsumo.datatypes.geometry",
    },
)
