"""The vehicles of a built-in recording: arrivals, classes, sizes, insertion lanes, and each one's driver.

Every driver has its own parameters, drawn from per-class distributions (:func:`_drivers`): desired speed
and time headway, acceleration and comfortable deceleration, lane-change eagerness (LC2013's
``lcSpeedGain``), keep-right urge (``lcKeepRight``), cooperativeness and assertiveness, how long a lane
change takes, and a reaction time (SUMO's ``actionStepLength``: the driver decides only that often, holding
its acceleration in between). Trucks change lanes rarely and slowly.

Perception errors were tried and left out: SUMO's driverstate device (gaps and speed differences misjudged
by drifting errors), even at awareness 0.85-1, made the drivers' accelerations unpredictable from what they
see (a behaviour-cloning fit on held-out vehicles came out worse than a constant); the Extended IDM's made
them change lanes twice as often as highD's drivers and jammed dense traffic to half its speed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hdsumo.data.synth.plan import STEP_LENGTH, WARM_UP, RecordingPlan

_MIN_HEADWAY = 1.0  # [s] between insertions on one lane; SUMO delays closer ones anyway
_TRUCK_LANE0_SHARE = 0.92  # share of trucks inserted on the rightmost lane (the rest overtake)
_LANE_LOAD = 0.75  # most of its time a lane may be occupied by insertion headways (capacity margin)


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
        decel: comfortable deceleration [m/s^2].
        speed_gain, keep_right, cooperative, assertive: LC2013's lcSpeedGain, lcKeepRight, lcCooperative,
            lcAssertive (eagerness to overtake, urge to return right, readiness to make room, acceptance of
            short gaps).
        lane_change_time: time the driver takes to cross a 3.75 m lane [s] (the S-shaped profile
            :mod:`hdsumo.data.synth.columns` gives it peaks at 1.875 x the mean lateral speed).
        reaction: reaction time, SUMO's ``actionStepLength``, a multiple of the 0.04 s step [s].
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
    decel: np.ndarray
    speed_gain: np.ndarray
    keep_right: np.ndarray
    cooperative: np.ndarray
    assertive: np.ndarray
    lane_change_time: np.ndarray
    reaction: np.ndarray
    lateral_offset: np.ndarray
    wander: np.ndarray
    wander_period: np.ndarray
    wander_phase: np.ndarray

    def __len__(self) -> int:
        return len(self.depart)


def _lognormal(rng: np.random.Generator, median: np.ndarray | float, sigma: float, n: int) -> np.ndarray:
    return np.asarray(median) * np.exp(rng.normal(0.0, sigma, n))


def _drivers(rng: np.random.Generator, truck: np.ndarray, dense: bool) -> tuple[np.ndarray, ...]:
    """The drivers' parameters beyond speed, headway and acceleration, in :class:`Demand`'s field order
    from ``decel`` to ``reaction``; each of shape (len(truck),)."""
    n = len(truck)
    decel = np.where(truck, rng.uniform(1.8, 3.0, n), rng.uniform(2.5, 4.0, n))
    # Dense traffic leaves short gaps: only a strong speed incentive keeps lane changes near highD's rate
    # (~0.05 complete ones per vehicle), and keeping right matters less when the right lane is full of
    # trucks. Trucks rarely gain enough to overtake.
    gain_car, keep = (5.0, 0.7) if dense else (0.5, 1.0)
    speed_gain = np.clip(_lognormal(rng, np.where(truck, 0.15, gain_car), 0.5, n), 0.02, 30.0)
    keep_right = np.clip(_lognormal(rng, keep, 0.5, n), 0.1, 5.0)
    cooperative = rng.uniform(0.4, 1.0, n)
    assertive = np.clip(_lognormal(rng, 1.0, 0.25, n), 0.5, 2.0)
    # highD's lane changes last a few seconds, trucks' longer; medians give peaks of about 1.1 / 0.85 m/s.
    lane_change_time = np.clip(_lognormal(rng, np.where(truck, 8.5, 6.5), 0.2, n), 4.5, 12.0)
    reaction = np.where(truck, rng.uniform(0.4, 1.0, n), rng.uniform(0.3, 0.8, n))
    reaction = np.round(reaction / STEP_LENGTH) * STEP_LENGTH  # SUMO decides in whole steps
    return decel, speed_gain, keep_right, cooperative, assertive, lane_change_time, reaction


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
        drivers = _drivers(rng, truck, plan.dense)
        parts.append((depart, np.full(n, direction), lane, truck, length, width, speed, tau, accel, *drivers,
                      *lateral))  # fmt: skip
    arrays = [np.concatenate(column) for column in zip(*parts, strict=True)]
    order = np.argsort(arrays[0], kind="stable")
    return Demand(*(a[order] for a in arrays))
