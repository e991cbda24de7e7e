"""The observation: one pure, vectorised function of the vehicles of a carriageway at one instant.

The environment reads them from SUMO each step (:meth:`hdsumo.datatypes.road_log.Others.from_sumo`); the
expert dataset takes them from the recording's road-frame log (``Scenario.road_log``). Both call
:func:`observe`, so a vehicle held on its log sees the same numbers in both.

Observation layout (``OBS_DIM`` = 6 + 8 x 5 = 46 floats, raw units; policies normalise with saved statistics)
and the bounds of :func:`observation_bounds` (W = :data:`MAX_ROAD_WIDTH`, R = ``sensing_range``):

==========  ==========================================================================  =================
index       feature                                                                     bounds
==========  ==========================================================================  =================
0           ego longitudinal speed v_lon [m/s]                                          [0, 80]
1           ego lateral speed v_lat [m/s], positive to the left                         [-10, 10]
2           ego lateral offset from its lane centre [m], positive to the left           [-W, W]
3           distance from the ego's left side to the carriageway's left edge [m]        [-W, W]
4           distance from the ego's right side to the carriageway's right edge [m]      [-W, W]
5           ego lane index (0 = rightmost)                                              [0, 7]
6 + 5k ...  neighbour k in :data:`NEIGHBOURS` order: presence (0/1), longitudinal gap    [0, 1], [-R, R],
            [m], lateral distance d_other - d_ego [m], relative v_lon [m/s], relative   [-W, W], [-80, 80],
            v_lat [m/s]                                                                 [-20, 20]
==========  ==========================================================================  =================

The bounds are physical limits, wide enough that recorded traffic stays inside them (288 km/h along the road,
36 km/h across it, a carriageway twice as wide as highD's widest);
:func:`observe` clips to them, so that an agent driving on (flooring it for minutes, or steering off the
road, where the episode ends a frame later) still sees a value inside the observation space. Edge distances
are negative where the ego's side is beyond the edge.

Neighbours follow highD's definitions in the direction of travel: preceding and following in the ego's own
lane; in the lanes to its left and right the nearest vehicle ahead, the one alongside (longitudinal
overlap), and the nearest behind. The gap is bumper to bumper (ahead: the other's rear minus the ego's front;
behind: the ego's rear minus the other's front); for an alongside vehicle it is the signed centre offset.
An absent neighbour (none within ``sensing_range``) reads presence 0, gap = ``sensing_range`` and zeros,
so that it never looks like a touching one.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from hdsumo.common.deprecation import moved, no_attribute
from hdsumo.datatypes.geometry import Road
from hdsumo.datatypes.road_log import Others

NEIGHBOURS = (
    "preceding",
    "following",
    "leftPreceding",
    "leftAlongside",
    "leftFollowing",
    "rightPreceding",
    "rightAlongside",
    "rightFollowing",
)
EGO_FEATURES = ("v_lon", "v_lat", "lane_offset", "left_edge_distance", "right_edge_distance", "lane_index")
NEIGHBOUR_FEATURES = ("present", "gap", "lateral_distance", "rel_v_lon", "rel_v_lat")
OBS_DIM = len(EGO_FEATURES) + len(NEIGHBOURS) * len(NEIGHBOUR_FEATURES)

MAX_SPEED = 80.0  # [m/s] 288 km/h: bounds speeds along the road and their differences
MAX_LATERAL_SPEED = 10.0  # [m/s] bounds speeds across the road (twice that for their differences)
MAX_ROAD_WIDTH = 30.0  # [m] bounds every lateral distance: wider than any highD carriageway
MAX_LANES = 8
_SLOTS = np.arange(len(NEIGHBOURS))


def feature_names() -> list[str]:
    """Names of the observation's entries, in order."""
    return list(EGO_FEATURES) + [f"{n}.{f}" for n in NEIGHBOURS for f in NEIGHBOUR_FEATURES]


@dataclass(frozen=True)
class ObservationConfig:
    sensing_range: float = 100.0  # [m] farther vehicles are absent

    def __post_init__(self) -> None:
        if not self.sensing_range > 0:
            raise ValueError(f"sensing_range must be positive, got {self.sensing_range}")


def observation_bounds(config: ObservationConfig) -> tuple[np.ndarray, np.ndarray]:
    """(low, high), each of shape (OBS_DIM,): the bounds every observation lies within (see the table)."""
    low, high = _bounds(config.sensing_range)
    return low.copy(), high.copy()


@lru_cache(maxsize=8)
def _bounds(sensing_range: float) -> tuple[np.ndarray, np.ndarray]:
    w, v, lat = MAX_ROAD_WIDTH, MAX_SPEED, MAX_LATERAL_SPEED
    ego = [(0.0, v), (-lat, lat), (-w, w), (-w, w), (-w, w), (0.0, MAX_LANES - 1.0)]
    neighbour = [(0.0, 1.0), (-sensing_range, sensing_range), (-w, w), (-v, v), (-2 * lat, 2 * lat)]
    pairs = np.array(ego + neighbour * len(NEIGHBOURS), dtype=np.float64)
    return pairs[:, 0], pairs[:, 1]


def observe(snap: Others, ego: np.ndarray, road: Road, config: ObservationConfig) -> np.ndarray:
    """Observations of the egos ``snap[ego]`` among all vehicles of ``snap``.

    Args:
        snap: the carriageway's vehicles, egos included.
        ego: indices into ``snap``, shape (E,).
        road: the carriageway.
        config: sensing range.

    Returns:
        Array of shape (E, OBS_DIM), float64, clipped to :func:`observation_bounds`.
    """
    ego = np.atleast_1d(np.asarray(ego, dtype=np.int64))
    return _observe(snap, ego, None, None, road, config)


def observe_frames(
    snap: Others, ego: np.ndarray, begin: np.ndarray, end: np.ndarray, road: Road, config: ObservationConfig
) -> np.ndarray:
    """:func:`observe` of many snapshots at once: ego ``snap[ego[i]]`` among the vehicles
    ``snap[begin[i]:end[i]]`` (its frame's), exactly as ``observe(snap.take(slice(begin[i], end[i])),
    [ego[i] - begin[i]], ...)`` gives it. One call instead of one per frame: a frame holds a dozen vehicles,
    and numpy's per-call cost, not the arithmetic, made the expert pairs' time.

    Args:
        snap: vehicles of one carriageway, each frame's a contiguous block.
        ego, begin, end: (E,) each: the egos' rows in ``snap`` and the bounds of their frames' blocks.
    """
    ego, begin, end = (np.asarray(v, dtype=np.int64).reshape(-1) for v in (ego, begin, end))
    out = np.empty((len(ego), OBS_DIM), dtype=np.float64)
    width = int((end - begin).max(initial=1))
    for a in range(0, len(ego), _FRAMES_CHUNK):  # (E, 8, width) temporaries, bounded
        b = a + _FRAMES_CHUNK
        cand = begin[a:b, None] + np.arange(width)[None, :]
        valid = cand < end[a:b, None]
        cand[~valid] = begin[a:b, None].repeat(width, axis=1)[~valid]  # padding: any row of the frame
        out[a:b] = _observe(snap, ego[a:b], cand, valid, road, config)
    return out


_FRAMES_CHUNK = 4096  # egos per batch of observe_frames


def _observe(
    snap: Others,
    ego: np.ndarray,
    cand: np.ndarray | None,
    valid: np.ndarray | None,
    road: Road,
    config: ObservationConfig,
) -> np.ndarray:
    """The observations of egos ``snap[ego]`` (E,) among candidates ``snap[cand]`` ((E, M), ascending rows,
    ``valid`` masking the padding); ``cand`` None: every vehicle of ``snap``, for every ego."""
    rng = config.sensing_range
    n_ego, table = len(ego), snap.table
    s, d, length = table[:, 0], table[:, 1], table[:, 5]
    # np.minimum/np.maximum, not np.clip: the same values, without np.clip's Python-level dispatch (about 4 µs
    # a call, and the environment observes at every decision)
    # lane of each vehicle; one off the carriageway counts in the nearest lane
    lane = road.lane_edges.searchsorted(d, side="right") - 1
    lane = np.minimum(np.maximum(lane, 0, out=lane), road.num_lanes - 1, out=lane)
    if cand is None:  # every vehicle: views, no gathering
        idx, s_c, length_c, lane_c = np.arange(len(snap))[None, :], s[None, :], length[None, :], lane[None, :]
    else:
        idx, s_c, length_c, lane_c = cand, s[cand], length[cand], lane[cand]
    me = table[ego]  # (E, 9): the egos' rows
    ds = s_c - me[:, :1]  # (E, M)
    dist = np.abs(ds)
    half = (me[:, 5:6] + length_c) / 2
    rel_lane = lane_c - lane[ego, None]
    alongside = dist < half
    ahead = ds > 0
    # The slot of every other vehicle (E, M), in NEIGHBOURS order; -1 outside the three lanes or range:
    # own lane 0 ahead / 1 behind; left lane 2 ahead / 3 alongside / 4 behind; right lane 5 / 6 / 7.
    position = np.where(alongside, 1, np.where(ahead, 0, 2))
    slot = np.where(rel_lane == 0, np.where(ahead, 0, 1), np.where(rel_lane == 1, 2, 5) + position)
    seen = (idx != ego[:, None]) & (np.abs(rel_lane) <= 1) & (dist <= rng + half)
    if valid is not None:
        seen &= valid
    slot[~seen] = -1
    # Bumper to bumper ahead and behind; the signed centre offset for a vehicle alongside in the next lane.
    gap_of = np.where((rel_lane != 0) & alongside, ds, np.where(ahead, ds - half, -ds - half))
    masks = slot[:, None, :] == _SLOTS[None, :, None]  # (E, 8, M)
    j = np.argmin(np.where(masks, dist[:, None, :], np.inf), axis=2)  # (E, 8): the nearest of each slot
    # plain fancy indexing, not take_along_axis: that one's Python-level index building cost 25 µs a step
    each_ego = np.arange(n_ego)[:, None]
    present = masks[each_ego, _SLOTS[None, :], j]  # (E, 8)
    out = np.empty((n_ego, OBS_DIM), dtype=np.float64)
    # the neighbours' features written straight into the observation, (E, 8, 5) in NEIGHBOUR_FEATURES order
    features = out[:, len(EGO_FEATURES) :].reshape(n_ego, len(NEIGHBOURS), len(NEIGHBOUR_FEATURES))
    features[:, :, 0] = present
    gap = gap_of[each_ego, j]  # (E, 8)
    features[:, :, 1] = np.where(present, np.minimum(np.maximum(gap, -rng, out=gap), rng, out=gap), rng)
    # d, psi, v_lon, v_lat of each neighbour less the ego's; psi (column 1 here) is not a feature
    rel = table[j if cand is None else cand[each_ego, j], 1:5] - me[:, None, 1:5]  # (E, 8, 4)
    rel[~present] = 0.0
    features[:, :, 2] = rel[:, :, 0]
    features[:, :, 3:] = rel[:, :, 2:]
    v = me[:, 1]
    out[:, 0] = me[:, 3]
    out[:, 1] = me[:, 4]
    out[:, 2] = v - road.lane_centre(lane[ego])
    out[:, 3] = road.width - (v + me[:, 6] / 2)
    out[:, 4] = v - me[:, 6] / 2
    out[:, 5] = lane[ego]
    low, high = _bounds(rng)
    return np.minimum(np.maximum(out, low, out=out), high, out=out)


def _snapshot(ids, s, d, v_lon, v_lat, length, width) -> Others:
    """0.2's ``Snapshot(ids, s, d, v_lon, v_lat, length, width)``: the vehicles as :class:`Others`, headed
    along their velocities."""
    psi = np.arctan2(np.asarray(v_lat, dtype=float), np.maximum(np.asarray(v_lon, dtype=float), 1e-6))
    return Others.of(ids, s, d, psi, v_lon, v_lat, length, width)


_snapshot.from_sumo = Others.from_sumo  # type: ignore[attr-defined]


def __getattr__(name: str) -> object:
    # the observation's own vehicle-state type went in 0.3: one type (Others) for the vehicles around an ego
    if name == "Snapshot":
        return moved(f"{__name__}.Snapshot", "hdsumo.datatypes.road_log.Others", _snapshot)
    raise no_attribute(__name__, name)
