"""Built-in highD recordings: SUMO drives the traffic, this module writes it in the exact highD format.

A recording is defined by a :class:`RecordingPlan`, derived deterministically from its id (which fixes the
location and whether traffic is free-flowing or dense) and a seed (which fixes everything random: the
origin offset, the demand, the vehicles). :func:`synthesize_recording` then

1. builds a highD-shaped network (one straight edge per direction, lanes on the plan's markings) with
   run-up and run-out beyond the recorded window, so that insertion and lane choice settle unseen;
2. adds the demand through libsumo (one vType per vehicle for its size, desired speed and headway) and lets
   IDM + LC2013 with gradual lane changes drive it, sampling front bumpers at 25 Hz;
3. turns the samples into highD columns with numpy (upper-left boxes in image axes, kinematics by finite
   differences, laneIds, neighbours, headways) and writes the three CSVs plus ``NN_highway.png``.

Image axes as in highD: x to the right, y downwards; SUMO y = -image y (see ``converters/network.py``).
"""

from __future__ import annotations

import struct
import tempfile
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from hdsumo.converters.highd import (
    TRACKS_COLUMNS,
    TRACKS_META_COLUMNS,
    RecordingMeta,
    lane_ids_from_y,
    write_recording,
)
from hdsumo.converters.network import Carriageway, edge_id, write_network
from hdsumo.simulation import SumoSimulation

FRAME_RATE = 25  # [Hz], highD's video rate
STEP_LENGTH = 1.0 / FRAME_RATE  # [s], one SUMO step per frame
DEFAULT_DURATION = 1020.0  # [s], 17 min: a typical highD recording
RUN_UP = 200.0  # [m] of road before the window: insertion and first lane changes happen out of sight
RUN_OUT = 250.0  # [m] after the window: room for the slow zone that makes congestion waves
WARM_UP = 60.0  # [s] simulated before frame 1, so the window is populated from the first frame
LANE_SPEED = 70.0  # [m/s] network speed; never binding, desired speeds are per vehicle
LANE_CHANGE_DURATION = 4.5  # [s] for SUMO's --lanechange.duration: gradual lateral motion
_SAMPLE_MARGIN = 30.0  # [m] sampled beyond the window so smoothing/differences are centred at its edges
# [s] window of the moving average applied twice to lateral positions: turns SUMO's constant-rate lateral
# shift into a bell-shaped lateral speed, as in highD's lane changes.
_LATERAL_SMOOTHING = 1.0
_MIN_HEADWAY = 1.0  # [s] between insertions on one lane; SUMO delays closer ones anyway
_TRUCK_LANE0_SHARE = 0.92  # share of trucks inserted on the rightmost lane (the rest overtake)
_LANE_LOAD = 0.75  # most of its time a lane may be occupied by insertion headways (capacity margin)
_SLOW_ZONE_DECEL = 2.0  # [m/s^2] with which vehicles entering a slow zone brake to its speed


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
        if not self.duration > 0:
            raise ValueError(f"duration must be positive, got {self.duration}")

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
    duration = DEFAULT_DURATION if duration is None else float(duration)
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


# --------------------------------------------------------------------------- demand


@dataclass(frozen=True)
class Demand:
    """The vehicles to insert, ordered by departure; arrays of shape (num_vehicles,).

    Attributes:
        depart: insertion time [s].
        direction: highD drivingDirection (1 or 2).
        lane: SUMO lane index of insertion (0 = rightmost).
        truck: True for trucks.
        length, width: vehicle size, 2 decimals [m].
        speed: desired speed [m/s].
        tau: desired time headway of IDM [s].
        accel: maximum acceleration [m/s^2].
        lateral_offset: constant offset of the driver from the lane centre, image y [m].
        wander, wander_period, wander_phase: slow sinusoidal lateral wander: amplitude [m], period [s],
            phase [rad].
    """

    depart: np.ndarray
    direction: np.ndarray
    lane: np.ndarray
    truck: np.ndarray
    length: np.ndarray
    width: np.ndarray
    speed: np.ndarray
    tau: np.ndarray
    accel: np.ndarray
    lateral_offset: np.ndarray
    wander: np.ndarray
    wander_period: np.ndarray
    wander_phase: np.ndarray

    def __len__(self) -> int:
        return len(self.depart)


def _car_lane_shares(num_lanes: int, dense: bool) -> np.ndarray:
    """Share of cars inserted on each SUMO lane (0 = rightmost); the right lane is the trucks'."""
    if num_lanes == 2:
        return np.array([0.42, 0.58] if dense else [0.38, 0.62])
    return np.array([0.26, 0.38, 0.36] if dense else [0.22, 0.42, 0.36])


def generate_demand(plan: RecordingPlan) -> Demand:
    """Draw the vehicles of a plan: Poisson arrivals per direction, class, size, desired speed, lane.

    Cars are put on lanes by rank of a noisy desired speed (fast ones on the left), trucks mostly on the
    rightmost lane, and each lane's insertions are spaced by at least :data:`_MIN_HEADWAY`.
    """
    rng = np.random.default_rng([plan.seed, plan.recording_id, 1])
    loc = plan.location
    horizon = WARM_UP + plan.duration
    parts = []
    for direction, flow, num_lanes in zip((1, 2), plan.flows, loc.lanes, strict=True):
        n = int(rng.poisson(flow * horizon))
        depart = np.sort(rng.uniform(0.0, horizon, n))
        truck = rng.random(n) < plan.truck_share
        num_trucks = int(truck.sum())
        # Cars: desired speed per driver; dense traffic is slower and more uniform.
        mean, sd = loc.car_speed, loc.car_speed_sd
        if plan.dense:
            mean, sd = mean - 3.0, sd * 0.8
        speed = np.clip(rng.normal(mean, sd, n), 24.0, 50.0)
        # Trucks: limited to 80 km/h, driven at 80-90 km/h; overtaking trucks are the faster ones.
        truck_lane = np.where(rng.random(num_trucks) < _TRUCK_LANE0_SHARE, 0, 1)
        truck_speed = np.clip(rng.normal(23.9, 0.8, num_trucks), 22.0, 25.5) + 0.8 * truck_lane
        speed[truck] = truck_speed
        length = np.round(np.clip(rng.normal(4.55, 0.35, n), 3.8, 5.2), 2)
        width = np.round(np.clip(rng.normal(1.86, 0.07, n), 1.7, 2.0), 2)
        # Trucks: 65 % semi-trailers (~16.5 m), the rest rigid trucks and buses (10-13 m).
        semi = rng.random(num_trucks) < 0.65
        length[truck] = np.round(np.where(semi, np.clip(rng.normal(16.6, 0.7, num_trucks), 15.0, 18.5),
                                          rng.uniform(10.0, 13.0, num_trucks)), 2)  # fmt: skip
        width[truck] = np.round(rng.uniform(2.45, 2.6, num_trucks), 2)
        # IDM time headways; drivers in dense traffic accept shorter ones (highD: median THW ~1.5 s).
        tau_car, tau_truck = ((0.7, 1.3), (1.0, 1.6)) if plan.dense else ((0.9, 1.6), (1.2, 1.8))
        tau = np.where(truck, rng.uniform(*tau_truck, n), rng.uniform(*tau_car, n))
        accel = np.where(truck, rng.uniform(0.5, 0.9, n), rng.uniform(1.2, 2.2, n))
        # Cars by rank of a noisy desired speed: the slowest on the right, the fastest on the left.
        shares = _car_lane_shares(num_lanes, plan.dense)
        # Time each vehicle occupies its lane at insertion (IDM equilibrium headway) [s]. Where trucks
        # already fill the right lane, fewer cars go there; else its queue of insertions would grow all
        # recording long.
        occupancy = tau + (length + 2.0) / speed
        num_cars = n - num_trucks
        if num_cars:
            room = max(0.1, _LANE_LOAD - occupancy[truck][truck_lane == 0].sum() / horizon)
            shares[0] = min(shares[0], room * horizon / occupancy[~truck].mean() / num_cars)
            shares[1:] *= (1 - shares[0]) / shares[1:].sum()
        score = (speed - mean) / sd + rng.normal(0.0, 0.7, n)
        cuts = np.quantile(score[~truck], np.cumsum(shares)[:-1]) if num_cars else np.zeros(0)
        lane = np.searchsorted(cuts, score).astype(np.int64)
        lane[truck] = truck_lane
        # Space insertions on each lane: t_i >= t_{i-1} + h, via a running max of t_i - i*h.
        for k in range(num_lanes):
            on = np.flatnonzero(lane == k)
            steps = np.arange(len(on)) * _MIN_HEADWAY
            depart[on] = np.maximum.accumulate(depart[on] - steps) + steps
        lateral = (np.clip(rng.normal(0.0, 0.12, n), -0.3, 0.3), rng.uniform(0.02, 0.1, n),
                   rng.uniform(8.0, 25.0, n), rng.uniform(0.0, 2 * np.pi, n))  # fmt: skip
        parts.append((depart, np.full(n, direction), lane, truck, length, width, speed, tau, accel, *lateral))
    arrays = [np.concatenate(column) for column in zip(*parts, strict=True)]
    order = np.argsort(arrays[0], kind="stable")
    return Demand(*(a[order] for a in arrays))


# --------------------------------------------------------------------------- simulation

_VTYPES = """<additional>
    <vType id="car" vClass="passenger" carFollowModel="IDM" accel="1.6" decel="3.0" emergencyDecel="8.0"
           tau="1.2" minGap="2.0" delta="4" speedDev="0" laneChangeModel="LC2013"
           lcSpeedGain="{gain}" lcKeepRight="{keep}" lcAssertive="1.0" lcCooperative="1.0"/>
    <vType id="truck" vClass="truck" carFollowModel="IDM" accel="0.7" decel="2.5" emergencyDecel="7.0"
           tau="1.6" minGap="2.5" delta="4" speedDev="0" laneChangeModel="LC2013"
           lcSpeedGain="{truck_gain}" lcKeepRight="{keep}" lcAssertive="1.0" lcCooperative="1.0"/>
    <route id="{r1}" edges="{r1}"/>
    <route id="{r2}" edges="{r2}"/>
</additional>
"""


@dataclass(frozen=True)
class Samples:
    """Front-bumper samples of the vehicles near the window; arrays of shape (num_samples,).

    Attributes:
        frame: highD frame (1 = first recorded frame; smaller ones are sampled for centred differences).
        vehicle: index into the :class:`Demand`.
        x, y: SUMO position of the front bumper's centre [m].
        angle: heading, navigational degrees (0 = north, 90 = east).
    """

    frame: np.ndarray
    vehicle: np.ndarray
    x: np.ndarray
    y: np.ndarray
    angle: np.ndarray


def _carriageways(plan: RecordingPlan) -> list[Carriageway]:
    """Both directions over the window plus run-up before and run-out after it, in travel direction."""
    length = plan.window_length
    return [
        # Direction 1 enters at large x: its run-up lies beyond the window's right edge.
        Carriageway(1, plan.markings(1), -RUN_OUT, length + RUN_UP),
        Carriageway(2, plan.markings(2), -RUN_UP, length + RUN_OUT),
    ]


class _SlowZones:
    """Applies a plan's congestion events: while one is active, vehicles leaving the window are braked
    smoothly to its speed and held there; when it ends they are released. The queue behind them grows
    backwards into the window and dissolves afterwards, as highD's congestion waves do.

    A sudden lower maxSpeed would make SUMO's IDM brake at several m/s^2 and their followers harder still;
    ``slowDown`` ramps the speed at :data:`_SLOW_ZONE_DECEL`, then ``setSpeed`` holds it.
    """

    def __init__(self, plan: RecordingPlan, vehicle_api: Any, direction: np.ndarray) -> None:
        self.api = vehicle_api
        self.direction = direction
        self.pending = list(plan.events)  # not started yet, by start
        self.active: list[tuple[CongestionEvent, set[str]]] = []  # with the vehicles each one slowed
        # Front-bumper x beyond which a vehicle is in the slow zone: its centre has left the window.
        self.exit_x = {1: -20.0, 2: plan.window_length + 20.0}
        self.done: set[str] = set()
        self.hold: dict[str, tuple[float, float]] = {}  # vehicle -> (time its ramp ends [s], speed [m/s])

    def update(self, t: float, results: dict[str, dict[int, Any]], pos_var: int, speed_var: int) -> None:
        """Act on the subscription results (vehicle -> {variable: value}) of the step ending at t [s]."""
        while self.pending and self.pending[0].start <= t:
            self.active.append((self.pending.pop(0), set()))
        for event, slowed in [a for a in self.active if t >= a[0].start + a[0].duration]:
            for vid in slowed & results.keys():
                self.api.setSpeed(vid, -1.0)  # back to car following (also ends a running slowDown)
                self.hold.pop(vid, None)
            self.active.remove((event, slowed))
        for vid, (t_hold, speed) in list(self.hold.items()):
            if t >= t_hold:
                if vid in results:
                    self.api.setSpeed(vid, speed)
                del self.hold[vid]
        for event, slowed in self.active:
            exit_x = self.exit_x[event.direction]
            for vid, r in results.items():
                if vid in self.done or self.direction[int(vid)] != event.direction:
                    continue
                x = r[pos_var][0]
                if (x > exit_x) if event.direction == 2 else (x < exit_x):
                    ramp = max(r[speed_var] - event.speed, 0.0) / _SLOW_ZONE_DECEL
                    self.api.slowDown(vid, event.speed, ramp)
                    self.hold[vid] = (t + ramp, event.speed)
                    self.done.add(vid)
                    slowed.add(vid)


def simulate(plan: RecordingPlan, demand: Demand, work_dir: Path) -> Samples:
    """Run SUMO over the plan's demand and sample every vehicle near the window at 25 Hz.

    Args:
        plan: the recording.
        demand: its vehicles.
        work_dir: folder for the network and additional files.
    """
    net = write_network(work_dir, f"synth_{plan.recording_id:02d}", _carriageways(plan), LANE_SPEED)
    routes = {d: edge_id(d) for d in (1, 2)}
    add = work_dir / "vtypes.add.xml"
    # Dense traffic leaves short gaps: only a strong speed incentive keeps lane changes at highD's rate
    # (~0.1 per vehicle), and keeping right matters less when the right lane is full of trucks.
    gain, keep = (8.0, 0.7) if plan.dense else (1.0, 1.0)
    add.write_text(_VTYPES.format(gain=gain, truck_gain=0.2, keep=keep, r1=routes[1], r2=routes[2]))
    warm_steps = int(round(WARM_UP / STEP_LENGTH))
    num_steps = warm_steps + plan.num_frames
    args = [
        "-n", str(net), "-a", str(add),
        "--step-length", f"{STEP_LENGTH}", "--begin", "0", "--end", f"{num_steps * STEP_LENGTH + 1:.2f}",
        "--seed", str(plan.seed % 2**31), "--lanechange.duration", f"{LANE_CHANGE_DURATION}",
        # A teleport or a removed collision would cut a track in two; with IDM none occur (tests: dhw > 0).
        "--time-to-teleport", "-1", "--collision.action", "warn",
        "--no-step-log", "true", "--no-warnings", "true", "--duration-log.disable", "true",
    ]  # fmt: skip
    lo, hi = -_SAMPLE_MARGIN - 10.0, plan.window_length + _SAMPLE_MARGIN + 10.0
    first_frame = -int(round(2 * _LATERAL_SMOOTHING * FRAME_RATE))  # frames before 1 feed the smoothing
    frames: list[int] = []
    vehicles: list[int] = []
    xs: list[float] = []
    ys: list[float] = []
    angles: list[float] = []
    with SumoSimulation(args) as sim:
        api = sim.api
        veh, vtype = api.vehicle, api.vehicletype
        pos_var, angle_var, speed_var = api.VAR_POSITION, api.VAR_ANGLE, api.VAR_SPEED
        # departSpeed "desired": SUMO retries each step until that speed is safe. "max" (the fastest safe
        # speed) inserts slow vehicles into short gaps, which then jam the entry and cap the flow.
        for i in range(len(demand)):
            tid = f"t{i}"
            vtype.copy("truck" if demand.truck[i] else "car", tid)
            vtype.setLength(tid, float(demand.length[i]))
            vtype.setWidth(tid, float(demand.width[i]))
            vtype.setMaxSpeed(tid, float(demand.speed[i]))
            vtype.setTau(tid, float(demand.tau[i]))
            vtype.setAccel(tid, float(demand.accel[i]))
            veh.add(str(i), routes[int(demand.direction[i])], typeID=tid, depart=f"{demand.depart[i]:.2f}",
                    departLane=str(int(demand.lane[i])), departSpeed="desired")  # fmt: skip
        zones = _SlowZones(plan, veh, demand.direction)
        for step in range(1, num_steps + 1):
            api.simulationStep()
            for vid in api.simulation.getDepartedIDList():
                veh.subscribe(vid, (pos_var, angle_var, speed_var))
            frame = step - warm_steps
            results = veh.getAllSubscriptionResults()
            zones.update(step * STEP_LENGTH, results, pos_var, speed_var)
            if frame < first_frame:
                continue
            for vid, r in results.items():
                x, y = r[pos_var]
                if lo <= x <= hi:
                    frames.append(frame)
                    vehicles.append(int(vid))
                    xs.append(x)
                    ys.append(y)
                    angles.append(r[angle_var])
    return Samples(
        frame=np.asarray(frames, dtype=np.int64), vehicle=np.asarray(vehicles, dtype=np.int64),
        x=np.asarray(xs), y=np.asarray(ys), angle=np.asarray(angles),
    )  # fmt: skip


# --------------------------------------------------------------------------- highD columns


def _runs(key: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and end (exclusive) indices of the runs of equal values in a sorted key, shape (num_runs,)."""
    new = np.concatenate([[True], key[1:] != key[:-1]])
    starts = np.flatnonzero(new)
    return starts, np.concatenate([starts[1:], [len(key)]])


def _grouped_gradient(values: np.ndarray, starts: np.ndarray, ends: np.ndarray, dt: float) -> np.ndarray:
    """d(values)/dt per track: central differences inside, one-sided at each track's ends.

    Args:
        values: concatenated tracks, shape (n,).
        starts, ends: track boundaries (end exclusive), shape (num_tracks,); tracks need two samples.
    """
    grad = np.empty_like(values)
    grad[1:-1] = (values[2:] - values[:-2]) / (2 * dt)
    first, last = starts, ends - 1
    grad[first] = (values[first + 1] - values[first]) / dt
    grad[last] = (values[last] - values[last - 1]) / dt
    return grad


def _grouped_moving_average(
    values: np.ndarray, starts: np.ndarray, ends: np.ndarray, half: int
) -> np.ndarray:
    """Centred moving average over ±half samples, the window shrinking symmetrically at track ends."""
    n = len(values)
    index = np.arange(n)
    track_start = np.repeat(starts, ends - starts)
    track_end = np.repeat(ends, ends - starts)
    reach = np.minimum(np.minimum(index - track_start, track_end - 1 - index), half)
    csum = np.concatenate([[0.0], np.cumsum(values)])
    return (csum[index + reach + 1] - csum[index - reach]) / (2 * reach + 1)


def _neighbour_table(
    frame: np.ndarray, lane: np.ndarray, s_centre: np.ndarray, s_front: np.ndarray, s_rear: np.ndarray
) -> dict[str, np.ndarray]:
    """Row indices of each row's neighbours (-1 = none), by frame and laneId.

    ``s`` is the position along the direction of travel (larger = further ahead). In the same lane the
    preceding/following vehicle is the next/previous one by centre. In another lane, "preceding" is the
    nearest vehicle whose rear is ahead of the ego's front, "following" the nearest whose front is behind
    the ego's rear, and "alongside" the overlapping one with the nearest centre.

    Args:
        frame, lane, s_centre, s_front, s_rear: shape (n,); s in metres.

    Returns:
        ``preceding``, ``following`` and, for lane offsets -1 and +1 (``prec-1``, ``along-1``, ``foll-1``,
        ``prec+1``, ...), row indices of shape (n,).
    """
    n = len(frame)
    group = frame.astype(np.int64) * 64 + lane.astype(np.int64)
    # One float key per sort order: group dominates, s (|s| < 5,000 m) orders within a group.
    scale, offset = 1.0e4, 5.0e3

    def sorted_key(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        order = np.lexsort((s, group))
        return order, group[order] * scale + (s[order] + offset)

    by_centre, key_centre = sorted_key(s_centre)
    by_front, key_front = sorted_key(s_front)
    by_rear, key_rear = sorted_key(s_rear)
    out: dict[str, np.ndarray] = {}
    sorted_group = group[by_centre]
    same_next = np.concatenate([sorted_group[1:] == sorted_group[:-1], [False]])
    preceding = np.full(n, -1, dtype=np.int64)
    following = np.full(n, -1, dtype=np.int64)
    preceding[by_centre[:-1][same_next[:-1]]] = by_centre[1:][same_next[:-1]]
    following[by_centre[1:][same_next[:-1]]] = by_centre[:-1][same_next[:-1]]
    out["preceding"], out["following"] = preceding, following
    for delta in (-1, 1):
        other = (group + delta) * scale
        lo = np.searchsorted(key_centre, other, side="left")  # the other lane's rows: [lo, hi)
        hi = np.searchsorted(key_centre, other + scale, side="left")
        # Ahead: first row by rear whose rear >= ego front.
        i = np.searchsorted(key_rear, other + s_front + offset, side="left")
        has = i < np.searchsorted(key_rear, other + scale, side="left")
        prec = np.where(has, by_rear[np.minimum(i, n - 1)], -1)
        # Behind: last row by front whose front <= ego rear.
        j = np.searchsorted(key_front, other + s_rear + offset, side="right") - 1
        has = j >= np.searchsorted(key_front, other, side="left")
        foll = np.where(has, by_front[np.maximum(j, 0)], -1)
        # Alongside: of the two rows nearest the ego's centre, the nearer one that overlaps.
        k = np.searchsorted(key_centre, other + s_centre + offset, side="left")
        along = np.full(n, -1, dtype=np.int64)
        best = np.full(n, np.inf)
        for cand in (k - 1, k):
            ok = (cand >= lo) & (cand < hi)
            row = by_centre[np.clip(cand, 0, n - 1)]
            overlap = ok & (s_rear[row] < s_front) & (s_front[row] > s_rear)
            dist = np.where(overlap, np.abs(s_centre[row] - s_centre), np.inf)
            better = dist < best
            along = np.where(better, row, along)
            best = np.where(better, dist, best)
        out[f"prec{delta:+d}"], out[f"along{delta:+d}"], out[f"foll{delta:+d}"] = prec, along, foll
    return out


def compute_tracks(
    plan: RecordingPlan, demand: Demand, samples: Samples
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """highD tracksMeta and tracks of the samples, cropped to the window and frames 1..num_frames.

    A vehicle is in a frame while its centre is inside the window. dhw is front bumper to the preceding
    vehicle's rear, thw = dhw / |xVelocity| (0 for a standing vehicle), ttc = dhw / closing speed along
    the direction of travel (negative while the gap opens); all 0 without a preceding vehicle.

    Returns:
        (tracks_meta, tracks): columns :data:`TRACKS_META_COLUMNS` sorted by id, and
        :data:`TRACKS_COLUMNS` sorted by (id, frame); vehicle ids 1.. in order of appearance.
    """
    order = np.lexsort((samples.frame, samples.vehicle))
    frame, vehicle = samples.frame[order], samples.vehicle[order]
    fx, fy, angle = samples.x[order], samples.y[order], np.radians(samples.angle[order])
    length, width = demand.length[vehicle], demand.width[vehicle]
    direction = demand.direction[vehicle]
    # Centre = front bumper minus half a length along the heading (navigational: x = sin, y = cos).
    cx = fx - np.sin(angle) * length / 2
    cy = -(fy - np.cos(angle) * length / 2)
    # Tracks must have consecutive frames; split defensively where they do not.
    run_key = np.cumsum(np.concatenate([[True], (vehicle[1:] != vehicle[:-1]) | (np.diff(frame) != 1)]))
    starts, ends = _runs(run_key)
    keep = np.repeat(ends - starts >= 3, ends - starts)
    frame, vehicle, cx, cy, length, width, direction, run_key = (
        a[keep] for a in (frame, vehicle, cx, cy, length, width, direction, run_key)
    )
    starts, ends = _runs(run_key)
    # Drivers are not centred on their lane: a constant offset plus a slow wander (image y).
    phase = 2 * np.pi * frame * STEP_LENGTH / demand.wander_period[vehicle] + demand.wander_phase[vehicle]
    cy = cy + demand.lateral_offset[vehicle] + demand.wander[vehicle] * np.sin(phase)
    half = int(round(_LATERAL_SMOOTHING * FRAME_RATE / 2))
    cy = _grouped_moving_average(_grouped_moving_average(cy, starts, ends, half), starts, ends, half)
    vx = _grouped_gradient(cx, starts, ends, STEP_LENGTH)
    vy = _grouped_gradient(cy, starts, ends, STEP_LENGTH)
    ax = _grouped_gradient(vx, starts, ends, STEP_LENGTH)
    ay = _grouped_gradient(vy, starts, ends, STEP_LENGTH)

    # Crop to the recorded window and frames; keep each vehicle's first contiguous stretch.
    inside = (frame >= 1) & (frame <= plan.num_frames) & (cx >= 0) & (cx <= plan.window_length)
    cols = [frame, vehicle, cx, cy, length, width, direction, vx, vy, ax, ay, run_key]
    frame, vehicle, cx, cy, length, width, direction, vx, vy, ax, ay, run_key = (a[inside] for a in cols)
    run_key = np.cumsum(np.concatenate([[True], (run_key[1:] != run_key[:-1]) | (np.diff(frame) != 1)]))
    starts, ends = _runs(run_key)
    first_run = np.concatenate([[True], vehicle[starts][1:] != vehicle[starts][:-1]])
    keep = np.repeat(first_run, ends - starts)
    cols = [frame, vehicle, cx, cy, length, width, direction, vx, vy, ax, ay]
    frame, vehicle, cx, cy, length, width, direction, vx, vy, ax, ay = (a[keep] for a in cols)

    # The written box, rounded as highD writes it; everything geometric below is computed from it so
    # that a reader recomputing gaps or laneIds from the file gets the same numbers.
    x = np.round(cx - length / 2, 2)
    y = np.round(cy - width / 2, 2)
    cx, cy = x + length / 2, y + width / 2
    upper, lower = plan.markings(1), plan.markings(2)
    lane = lane_ids_from_y(cy, upper, lower)

    # Along the direction of travel (direction 1 drives towards -x).
    sign = np.where(direction == 2, 1.0, -1.0)
    s_centre = sign * cx
    s_front, s_rear = s_centre + length / 2, s_centre - length / 2
    v_along = sign * vx
    nb = _neighbour_table(frame, lane, s_centre, s_front, s_rear)
    pre = nb["preceding"]
    has_pre = pre >= 0
    pre_c = np.maximum(pre, 0)
    dhw = np.where(has_pre, s_rear[pre_c] - s_front, 0.0)
    speed = np.abs(vx)
    thw = np.where(has_pre & (speed > 1e-3), dhw / np.maximum(speed, 1e-3), 0.0)
    closing = v_along - v_along[pre_c]
    closing = np.where(has_pre & (np.abs(closing) > 1e-6), closing, np.inf)  # inf: no ttc
    ttc = dhw / closing
    pre_vx = np.where(has_pre, vx[pre_c], 0.0)

    # New ids 1.. by first frame (then by SUMO order), as highD numbers vehicles on appearance.
    starts, ends = _runs(vehicle)
    appearance = np.lexsort((vehicle[starts], frame[starts]))
    new_id_of_track = np.empty(len(starts), dtype=np.int64)
    new_id_of_track[appearance] = np.arange(1, len(starts) + 1)
    ids = np.repeat(new_id_of_track, ends - starts)

    def id_of(rows: np.ndarray) -> np.ndarray:
        return np.where(rows >= 0, ids[np.maximum(rows, 0)], 0)

    # "Left" is towards the median: laneId + 1 for direction 1, laneId - 1 for direction 2.
    def side(kind: str, left: bool) -> np.ndarray:
        up, down = nb[f"{kind}+1"], nb[f"{kind}-1"]
        return id_of(np.where((direction == 1) == left, up, down))

    sight_front = np.where(direction == 2, plan.window_length - cx, cx)
    tracks = pd.DataFrame({
        "frame": frame, "id": ids, "x": x, "y": y, "width": length, "height": width,
        "xVelocity": vx, "yVelocity": vy, "xAcceleration": ax, "yAcceleration": ay,
        "frontSightDistance": sight_front, "backSightDistance": plan.window_length - sight_front,
        "dhw": dhw, "thw": thw, "ttc": ttc, "precedingXVelocity": pre_vx,
        "precedingId": id_of(pre), "followingId": id_of(nb["following"]),
        "leftPrecedingId": side("prec", True), "leftAlongsideId": side("along", True),
        "leftFollowingId": side("foll", True), "rightPrecedingId": side("prec", False),
        "rightAlongsideId": side("along", False), "rightFollowingId": side("foll", False),
        "laneId": lane,
    })  # fmt: skip
    tracks = tracks.iloc[np.lexsort((frame, ids))].reset_index(drop=True)
    vehicle_of_id = vehicle[starts][np.argsort(new_id_of_track)]
    return _tracks_meta(tracks, demand, vehicle_of_id), tracks[list(TRACKS_COLUMNS)]


def _tracks_meta(tracks: pd.DataFrame, demand: Demand, demand_index: np.ndarray) -> pd.DataFrame:
    """tracksMeta of tracks sorted by (id, frame); ``demand_index[k]`` is the vehicle of id k + 1."""
    ids = tracks["id"].to_numpy()
    starts, ends = _runs(ids)
    frame = tracks["frame"].to_numpy()
    x = tracks["x"].to_numpy()
    vx = tracks["xVelocity"].to_numpy()

    def positive_min(column: str) -> np.ndarray:
        v = tracks[column].to_numpy()
        m = np.minimum.reduceat(np.where(v > 0, v, np.inf), starts)
        return np.where(np.isfinite(m), m, -1.0)

    lane = tracks["laneId"].to_numpy()
    changes = np.concatenate([[0], (lane[1:] != lane[:-1]) & (ids[1:] == ids[:-1])])
    count = ends - starts
    return pd.DataFrame({
        "id": ids[starts], "width": tracks["width"].to_numpy()[starts],
        "height": tracks["height"].to_numpy()[starts], "initialFrame": frame[starts],
        "finalFrame": frame[ends - 1], "numFrames": count,
        "class": np.where(demand.truck[demand_index], "Truck", "Car"),
        "drivingDirection": demand.direction[demand_index],
        "traveledDistance": np.abs(x[ends - 1] - x[starts]),
        "minXVelocity": np.minimum.reduceat(vx, starts), "maxXVelocity": np.maximum.reduceat(vx, starts),
        "meanXVelocity": np.add.reduceat(vx, starts) / count,
        "minDHW": positive_min("dhw"), "minTHW": positive_min("thw"), "minTTC": positive_min("ttc"),
        "numLaneChanges": np.add.reduceat(changes, starts),
    })[list(TRACKS_META_COLUMNS)]  # fmt: skip


def recording_meta(plan: RecordingPlan, tracks_meta: pd.DataFrame) -> RecordingMeta:
    """The recordingMeta row of a synthesized recording."""
    trucks = int((tracks_meta["class"] == "Truck").sum())
    return RecordingMeta(
        id=plan.recording_id, frame_rate=FRAME_RATE, location_id=plan.location.id,
        speed_limit=round(plan.location.speed_limit, 2) if plan.location.has_speed_limit else -1.0,
        month=plan.month, week_day=plan.week_day, start_time=plan.start_time, duration=plan.duration,
        total_driven_distance=float(tracks_meta["traveledDistance"].sum()),
        total_driven_time=float(tracks_meta["numFrames"].sum() / FRAME_RATE),
        num_vehicles=len(tracks_meta), num_cars=len(tracks_meta) - trucks, num_trucks=trucks,
        upper_lane_markings=plan.markings(1), lower_lane_markings=plan.markings(2),
    )  # fmt: skip


# --------------------------------------------------------------------------- picture

_PX_PER_M = 4  # picture scale [px/m]


def highway_image(plan: RecordingPlan) -> np.ndarray:
    """A top view of the road: grass, grey carriageways, white markings (dashed between lanes).

    Returns:
        RGB image, shape (height, width, 3), uint8; pixel (r, c) shows image point (c, r) / px-per-m.
    """
    upper, lower = plan.markings(1), plan.markings(2)
    height = int(np.ceil((lower[-1] + upper[0]) * _PX_PER_M))
    width = int(np.ceil(plan.window_length * _PX_PER_M))
    img = np.empty((height, width, 3), dtype=np.uint8)
    img[:] = (86, 120, 62)
    rows_y = (np.arange(height) + 0.5) / _PX_PER_M
    cols_x = (np.arange(width) + 0.5) / _PX_PER_M
    for m in (upper, lower):
        img[(rows_y >= m[0] - 0.5) & (rows_y <= m[-1] + 0.5)] = (92, 92, 96)
    dash = (cols_x % 18.0) < 6.0  # German motorway dashes: 6 m line, 12 m gap
    for m in (upper, lower):
        for k, y in enumerate(m):
            rows = np.abs(rows_y - y) <= 0.15 + 0.5 / _PX_PER_M
            solid = k in (0, len(m) - 1)
            img[np.ix_(rows, np.ones(width, bool) if solid else dash)] = 235
    return img


def write_png(path: Path, rgb: np.ndarray) -> None:
    """Write an RGB uint8 image of shape (height, width, 3) as a PNG (no filtering, zlib level 6)."""
    height, width, _ = rgb.shape
    raw = np.concatenate([np.zeros((height, 1), np.uint8), rgb.reshape(height, width * 3)], axis=1)

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
                     + chunk(b"IDAT", zlib.compress(raw.tobytes(), 6)) + chunk(b"IEND", b""))  # fmt: skip


# --------------------------------------------------------------------------- entry point


def synthesize_recording(
    recording_id: int, out_dir: Path, duration: float | None = None, seed: int | None = None
) -> dict[str, Path]:
    """Simulate one recording and write ``NN_recordingMeta/tracksMeta/tracks.csv`` and ``NN_highway.png``.

    Args:
        recording_id: highD id; fixes the location and free/dense (see :func:`recording_plan`).
        out_dir: folder to write into (created if missing).
        duration: recorded length [s]; None: :data:`DEFAULT_DURATION`.
        seed: None: derived from the id; the same (id, seed, duration) gives byte-identical files.

    Returns:
        The three CSV files by kind, as :func:`hdsumo.converters.highd.recording_files`.
    """
    out_dir = Path(out_dir)
    plan = recording_plan(recording_id, duration, seed)
    demand = generate_demand(plan)
    with tempfile.TemporaryDirectory(prefix="hdsumo_synth_") as tmp:
        samples = simulate(plan, demand, Path(tmp))
    tracks_meta, tracks = compute_tracks(plan, demand, samples)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = write_recording(out_dir, recording_meta(plan, tracks_meta), tracks_meta, tracks)
    write_png(out_dir / f"{recording_id:02d}_highway.png", highway_image(plan))
    return files
