"""What defines a built-in recording: its location, free or dense traffic, and everything drawn from its seed.

Image axes as in highD: x to the right, y downwards (see ``docs/highd_format.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hdsumo.env.control import HIGHD_FRAME_RATE

FRAME_RATE = HIGHD_FRAME_RATE  # [Hz]
STEP_LENGTH = 1.0 / FRAME_RATE  # [s], one SUMO step per frame
DEFAULT_DURATION = 1020.0  # [s], 17 min: a typical highD recording
WARM_UP = 120.0  # [s] simulated before frame 1: the slowest trucks cross the run-up, the window is full
MAX_DURATION = 3600.0  # [s] one hour: highD's recordings run 17 to 20 minutes; SUMO's and numpy's work grows
# with it (a frame of every vehicle, 25 a second)


def check_duration(duration: float) -> float:
    """A recording's length [s] as a float; raises ValueError unless it is a number in (0,
    :data:`MAX_DURATION`]."""
    try:
        value = float(duration)
    except (TypeError, ValueError):
        raise ValueError(f"duration must be a number of seconds, got {duration!r}") from None
    if not 0 < value <= MAX_DURATION:  # also NaN
        raise ValueError(f"duration must be more than 0 and at most {MAX_DURATION:g} s, got {duration!r}")
    return value


@dataclass(frozen=True)
class Location:
    """One of highD's six motorway locations.

    Attributes:
        id: highD locationId (1..6).
        upper_lane_widths: widths of the upper carriageway's lanes, image top to bottom [m].
        lower_lane_widths: widths of the lower carriageway's lanes, image top to bottom [m].
        speed_limit: speed limit of all lanes [m/s]; -1 = no limit.
        median: gap between the two carriageways' inner markings [m].
        top: image y of the uppermost marking before the per-recording offset [m].
        window_length: length of the recorded section along x [m].
        car_speed: mean desired speed of cars in free flow [m/s].
        car_speed_sd: standard deviation of the cars' desired speeds [m/s].
    """

    id: int
    upper_lane_widths: tuple[float, ...]
    lower_lane_widths: tuple[float, ...]
    speed_limit: float
    median: float
    top: float
    window_length: float
    car_speed: float
    car_speed_sd: float

    @property
    def lanes(self) -> tuple[int, int]:
        """Number of lanes of (direction 1, direction 2)."""
        return len(self.upper_lane_widths), len(self.lower_lane_widths)

    @property
    def has_speed_limit(self) -> bool:
        return self.speed_limit > 0

    def markings(self, offset: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Image y of the (upper, lower) lane markings, ascending, rounded as highD writes them [m]."""
        upper = self.top + offset + np.concatenate([[0.0], np.cumsum(self.upper_lane_widths)])
        lower = upper[-1] + self.median + np.concatenate([[0.0], np.cumsum(self.lower_lane_widths)])
        return np.round(upper, 2), np.round(lower, 2)


_KMH = 1 / 3.6
LOCATIONS: dict[int, Location] = {
    loc.id: loc
    for loc in (
        # 3+3, 120 km/h
        Location(1, (3.75, 3.70, 3.55), (3.55, 3.70, 3.75), 120 * _KMH, 2.10, 8.40, 420.0, 33.0, 3.6),
        # 2+2, no limit: the fastest and widest-spread car speeds
        Location(2, (3.90, 3.80), (3.80, 3.90), -1.0, 2.40, 8.50, 415.0, 36.0, 5.0),
        # 3+3, 130 km/h
        Location(3, (3.80, 3.75, 3.60), (3.60, 3.75, 3.80), 130 * _KMH, 1.80, 8.20, 410.0, 34.5, 4.0),
        # 3+3, no limit
        Location(4, (3.85, 3.75, 3.65), (3.65, 3.75, 3.85), -1.0, 2.30, 8.60, 420.0, 35.5, 5.0),
        # 2+2, 100 km/h
        Location(5, (3.75, 3.50), (3.50, 3.75), 100 * _KMH, 1.60, 8.80, 412.0, 31.5, 2.8),
        # 3+3, 120 km/h
        Location(6, (3.70, 3.65, 3.55), (3.55, 3.65, 3.70), 120 * _KMH, 2.00, 8.30, 418.0, 32.5, 3.4),
    )
}

# Recording id -> location, in blocks as a campaign would visit sites; ids beyond 60 cycle.
_LOCATION_BLOCKS = ((1, 3, 2), (4, 6, 3), (7, 12, 1), (13, 18, 4), (19, 24, 5), (25, 32, 1),
                    (33, 38, 6), (39, 44, 3), (45, 50, 4), (51, 55, 2), (56, 60, 6))  # fmt: skip
_WEEK_DAYS = ("Mon", "Tue", "Wed", "Thu", "Fri")
_MONTHS = ("09.2017", "10.2017", "11.2017", "04.2018", "05.2018", "06.2018", "08.2018", "09.2018")


def location_of(recording_id: int) -> Location:
    """The location a recording id is filmed at."""
    for first, last, loc in _LOCATION_BLOCKS:
        if first <= recording_id <= last:
            return LOCATIONS[loc]
    return LOCATIONS[(recording_id - 1) % len(LOCATIONS) + 1]


def is_dense(recording_id: int) -> bool:
    """Every third recording is dense/congested (3, 6, 9, ...), the rest free-flowing."""
    return recording_id % 3 == 0


@dataclass(frozen=True)
class CongestionEvent:
    """A slow zone just past the window that sends a shock wave upstream into it.

    Attributes:
        direction: highD drivingDirection it affects.
        start: simulation time it starts [s] (frame 1 is at :data:`WARM_UP`).
        duration: how long vehicles leaving the window are slowed [s].
        speed: the slow zone's speed [m/s].
    """

    direction: int
    start: float
    duration: float
    speed: float


@dataclass(frozen=True)
class RecordingPlan:
    """Everything that defines a synthetic recording; see :func:`recording_plan`.

    Attributes:
        recording_id: highD id (1..60; larger ids work too).
        location: where it is filmed.
        dense: dense/congested traffic instead of free flow.
        duration: recorded length [s].
        seed: seed of everything random (numpy and SUMO).
        upper_markings, lower_markings: image y of the lane markings, ascending, 2 decimals [m].
        flows: demand of (direction 1, direction 2) [veh/s].
        truck_share: expected share of trucks in the demand.
        events: congestion waves (dense plans only), ordered by start.
        month, week_day, start_time: plausible recordingMeta values, e.g. ``09.2017``, ``Tue``, ``08:38``.
    """

    recording_id: int
    location: Location
    dense: bool
    duration: float
    seed: int
    upper_markings: tuple[float, ...]
    lower_markings: tuple[float, ...]
    flows: tuple[float, float]
    truck_share: float
    events: tuple[CongestionEvent, ...]
    month: str
    week_day: str
    start_time: str

    def __post_init__(self) -> None:
        check_duration(self.duration)

    @property
    def window_length(self) -> float:
        """Length of the recorded section [m]; image x runs from 0 to it."""
        return self.location.window_length

    @property
    def num_frames(self) -> int:
        return int(round(self.duration * FRAME_RATE))

    def markings(self, direction: int) -> np.ndarray:
        """Lane markings of a driving direction (1: upper, 2: lower), image y ascending [m]."""
        return np.asarray(self.upper_markings if direction == 1 else self.lower_markings)


def default_seed(recording_id: int) -> int:
    """The seed used when none is given: fixed per recording id."""
    return 20_170_000 + recording_id


def recording_plan(
    recording_id: int, duration: float | None = None, seed: int | None = None
) -> RecordingPlan:
    """The plan of a recording: location and free/dense from the id, the rest drawn from the seed.

    Args:
        recording_id: highD recording id (1..60 map like the real campaign's 60 recordings).
        duration: recorded length [s]; None: :data:`DEFAULT_DURATION`.
        seed: None: :func:`default_seed` of the id.
    """
    if recording_id < 1:
        raise ValueError(f"recording id must be positive, got {recording_id}")
    duration = DEFAULT_DURATION if duration is None else check_duration(duration)  # before its events
    seed = default_seed(recording_id) if seed is None else int(seed)
    rng = np.random.default_rng([seed, recording_id, 0])
    loc = location_of(recording_id)
    dense = is_dense(recording_id)
    upper, lower = loc.markings(offset=float(rng.uniform(-0.3, 0.3)))
    lanes = sum(loc.lanes)
    # Vehicles per hour over all lanes of both directions: free 1,000-1,500 per 17 min on 3+3.
    per_lane_hour = rng.uniform(1300, 1800) if dense else rng.uniform(600, 880)
    total = per_lane_hour * lanes / 3600.0
    split = rng.uniform(0.42, 0.58)
    events: list[CongestionEvent] = []
    if dense:
        for direction in (1, 2):
            t = WARM_UP - 40.0 + rng.exponential(60.0)
            while t < WARM_UP + duration:
                length, speed = float(rng.uniform(30.0, 90.0)), float(rng.uniform(3.0, 8.0))
                events.append(CongestionEvent(direction, float(t), length, speed))
                t += length + rng.uniform(60.0, 240.0)
    hour, minute = int(rng.integers(7, 18)), int(rng.integers(0, 60))
    return RecordingPlan(
        recording_id=recording_id, location=loc, dense=dense, duration=duration, seed=seed,
        upper_markings=tuple(float(v) for v in upper), lower_markings=tuple(float(v) for v in lower),
        flows=(float(total * split), float(total * (1 - split))),
        truck_share=float(rng.uniform(0.14, 0.27) if dense else rng.uniform(0.13, 0.26)),
        events=tuple(sorted(events, key=lambda e: e.start)),
        month=str(rng.choice(_MONTHS)), week_day=str(rng.choice(_WEEK_DAYS)),
        start_time=f"{hour:02d}:{minute:02d}",
    )  # fmt: skip
