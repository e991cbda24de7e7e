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
    rng = config.sensing_range
    # lane of each vehicle; one off the carriageway counts in the nearest lane
    lane = np.clip(np.searchsorted(road.lane_edges, snap.d, side="right") - 1, 0, road.num_lanes - 1)
    ds = snap.s[None, :] - snap.s[ego, None]  # (E, N)
    dist = np.abs(ds)
    half = (snap.length[ego, None] + snap.length[None, :]) / 2
    rel_lane = lane[None, :] - lane[ego, None]
    alongside = dist < half
    ahead = ds > 0
    # The slot of every other vehicle (E, N), in NEIGHBOURS order; -1 outside the three lanes or range:
    # own lane 0 ahead / 1 behind; left lane 2 ahead / 3 alongside / 4 behind; right lane 5 / 6 / 7.
    position = np.where(alongside, 1, np.where(ahead, 0, 2))
    slot = np.where(rel_lane == 0, np.where(ahead, 0, 1), np.where(rel_lane == 1, 2, 5) + position)
    other = np.arange(len(snap))[None, :] != ego[:, None]
    slot = np.where(other & (np.abs(rel_lane) <= 1) & (dist <= rng + half), slot, -1)
    # Bumper to bumper ahead and behind; the signed centre offset for a vehicle alongside in the next lane.
    gap_of = np.where((rel_lane != 0) & alongside, ds, np.where(ahead, ds - half, -ds - half))
    masks = slot[None] == np.arange(len(NEIGHBOURS))[:, None, None]  # (8, E, N)
    j = np.argmin(np.where(masks, dist[None], np.inf), axis=2)  # (8, E): the nearest of each slot
    # plain fancy indexing, not take_along_axis: that one's Python-level index building cost 25 µs a step
    each_ego = np.arange(len(ego))[None, :]
    present = masks[np.arange(len(NEIGHBOURS))[:, None], each_ego, j]
    gap = gap_of[each_ego, j]  # (8, E)
    features = np.stack(
        [
            present,
            np.where(present, np.clip(gap, -rng, rng), rng),
            np.where(present, snap.d[j] - snap.d[ego][None], 0.0),
            np.where(present, snap.v_lon[j] - snap.v_lon[ego][None], 0.0),
            np.where(present, snap.v_lat[j] - snap.v_lat[ego][None], 0.0),
        ],
        axis=-1,
    )  # (8, E, 5)
    out = np.empty((len(ego), OBS_DIM), dtype=np.float64)
    centre = road.lane_centre(lane[ego])
    out[:, 0] = snap.v_lon[ego]
    out[:, 1] = snap.v_lat[ego]
    out[:, 2] = snap.d[ego] - centre
    out[:, 3] = road.width - (snap.d[ego] + snap.width[ego] / 2)
    out[:, 4] = snap.d[ego] - snap.width[ego] / 2
    out[:, 5] = lane[ego]
    out[:, len(EGO_FEATURES) :] = features.transpose(1, 0, 2).reshape(len(ego), -1)
    low, high = _bounds(rng)
    return np.clip(out, low, high, out=out)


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
