"""The SUMO run of a built-in recording: its demand, each vehicle with its own driver (IDM, LC2013 and a
reaction time), sampled at 25 Hz."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hdsumo.converters.network import Carriageway, write_network
from hdsumo.data.synth.demand import Demand
from hdsumo.data.synth.plan import FRAME_RATE, STEP_LENGTH, WARM_UP, CongestionEvent, RecordingPlan
from hdsumo.datatypes.scenario import edge_id
from hdsumo.sim.simulation import SumoSimulation
from hdsumo.sim.sumo_setup import SUMO_OPTIONS, option_args, vtype_xml

# [m] of road before the window. Vehicles are inserted on lanes by their desired speed, which is not how
# drivers share the lanes once they have overtaken and kept right for a while: over a short run-up the
# window saw three lane changes to the left for each one to the right. After 1.6 km the lanes' shares
# have settled and lane changes go either way about equally often, as on a road without ramps.
RUN_UP = 1600.0
# [m] after the window: room for the slow zone that makes congestion waves, and for any lane change begun
# in the window to end on the road (more than SAMPLE_MARGIN)
RUN_OUT = 700.0
LANE_SPEED = 70.0  # [m/s] network speed; never binding, desired speeds are per vehicle
# Sampled before frame 1, after the last frame and beyond the window's edges: more than any lane change
# lasts and travels, so each one seen in the window is seen whole.
SAMPLE_LEAD = 15.0  # [s]
SAMPLE_MARGIN = 600.0  # [m]
NOMINAL_LANE_WIDTH = 3.75  # [m] a lane change's lateral distance a driver's lane_change_time refers to
_SLOW_ZONE_DECEL = 2.0  # [m/s^2] with which vehicles entering a slow zone brake to its speed
# Any positive value switches SUMO to its gradual ("continuous") lane changes; each vType's maxSpeedLat then
# sets its driver's lateral speed instead of this duration.
_LANE_CHANGE_DURATION = 5.0

# What all drivers of a class share: IDM and LC2013; everything else is the driver's own (see
# hdsumo.data.synth.demand, which also says why neither the Extended IDM nor the driverstate device is used).
_CLASS_DRIVING = {
    "Car": dict(carFollowModel="IDM", emergencyDecel=8.0, minGap=2.0, delta=4, speedDev=0,
                laneChangeModel="LC2013"),
    "Truck": dict(carFollowModel="IDM", emergencyDecel=7.0, minGap=2.5, delta=4, speedDev=0,
                  laneChangeModel="LC2013"),
}  # fmt: skip
# The generator's options on top of the shared ones: its own seed and lane-change duration, and quiet.
# No collision occurs (the tests check dhw > 0 in every built-in recording), and SUMO's collision checks
# took 70 % of its step here: they are off, which changes no trajectory.
_EXTRA_OPTIONS = {
    "no-warnings": "true", "duration-log.disable": "true",
    "collision.action": "none", "collision.check-junctions": "false",
}  # fmt: skip


def vehicle_type_id(index: int) -> str:
    """The vType of the demand's vehicle ``index``: every vehicle has its own driver."""
    return f"t{index}"


def driver_vtype(demand: Demand, i: int) -> str:
    """One vehicle's vType: its size and its driver's parameters."""
    cls = "Truck" if demand.truck[i] else "Car"
    return vtype_xml(
        vehicle_type_id(i), cls, **_CLASS_DRIVING[cls],
        length=f"{demand.length[i]:.2f}", width=f"{demand.width[i]:.2f}", maxSpeed=f"{demand.speed[i]:.4f}",
        tau=f"{demand.tau[i]:.3f}", accel=f"{demand.accel[i]:.3f}", decel=f"{demand.decel[i]:.3f}",
        actionStepLength=f"{demand.reaction[i]:.2f}", lcSpeedGain=f"{demand.speed_gain[i]:.3f}",
        lcKeepRight=f"{demand.keep_right[i]:.3f}", lcCooperative=f"{demand.cooperative[i]:.3f}",
        lcAssertive=f"{demand.assertive[i]:.3f}",
        maxSpeedLat=f"{NOMINAL_LANE_WIDTH / demand.lane_change_time[i]:.4f}",
    )  # fmt: skip


def _additional_xml(demand: Demand, routes: dict[int, str]) -> str:
    """Every vehicle's vType and one route per direction."""
    lines = ["<additional>"]
    lines += [f"    {driver_vtype(demand, i)}" for i in range(len(demand))]
    lines += [f'    <route id="{r}" edges="{r}"/>' for r in routes.values()]
    return "\n".join([*lines, "</additional>"]) + "\n"


@dataclass(frozen=True)
class Samples:
    """Front-bumper samples of the vehicles near the window; arrays of shape (num_samples,).

    Attributes:
        frame: highD frame (1 = first recorded frame; frames before it and after the last one are sampled
            so that every lane change seen in the window is seen whole).
        vehicle: index into the :class:`Demand`.
        x, y: SUMO position of the front bumper's centre [m].
    """

    frame: np.ndarray
    vehicle: np.ndarray
    x: np.ndarray
    y: np.ndarray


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
        self.active: list[tuple[CongestionEvent, set[int]]] = []  # with the vehicles each one slowed
        # Front-bumper x beyond which a vehicle is in the slow zone: its centre has left the window.
        self.exit_x = {1: -20.0, 2: plan.window_length + 20.0}
        self.done = np.zeros(len(direction), dtype=bool)  # by demand index: slowed once, never again
        self.hold: dict[int, tuple[float, float]] = {}  # vehicle -> (time its ramp ends [s], speed [m/s])

    def update(self, t: float, live: set[int], index: np.ndarray, x: np.ndarray) -> None:
        """Act on the step ending at t [s]: ``live`` the vehicles in the network, ``index`` those of them
        whose front-bumper x [m] was read (every one that may be past a zone's entry) and ``x`` theirs."""
        while self.pending and self.pending[0].start <= t:
            self.active.append((self.pending.pop(0), set()))
        for event, slowed in [a for a in self.active if t >= a[0].start + a[0].duration]:
            for i in slowed & live:
                self.api.setSpeed(str(i), -1.0)  # back to car following (also ends a running slowDown)
                self.hold.pop(i, None)
            self.active.remove((event, slowed))
        for i, (t_hold, speed) in list(self.hold.items()):
            if t >= t_hold:
                if i in live:
                    self.api.setSpeed(str(i), speed)
                del self.hold[i]
        for event, slowed in self.active:
            exit_x = self.exit_x[event.direction]
            beyond = (x > exit_x) if event.direction == 2 else (x < exit_x)
            entering = index[beyond & (self.direction[index] == event.direction) & ~self.done[index]]
            for i in entering.tolist():
                ramp = max(self.api.getSpeed(str(i)) - event.speed, 0.0) / _SLOW_ZONE_DECEL
                self.api.slowDown(str(i), event.speed, ramp)
                self.hold[i] = (t + ramp, event.speed)
                slowed.add(i)
            self.done[entering] = True


class _Reader:
    """Reads the front-bumper positions SUMO's vehicles have after each step, skipping those still too
    far upstream to reach the sampled stretch ``[lo, hi]`` before a later read: a vehicle moves at most
    its maximum speed, so one ``gap`` metres upstream is next read ``gap / (max_speed * step)`` steps on.

    The run-up holds about a third of the vehicles on the road; reading each one through SUMO's getters
    every step was the generator's largest cost after SUMO's own step (benchmarks/bench_synth.py --profile).
    Subscriptions cost more: SUMO evaluates them inside every step, which doubled its step time.
    """

    def __init__(self, api: Any, demand: Demand, lo: float, hi: float) -> None:
        self.api = api
        self.names = [str(i) for i in range(len(demand))]  # the SUMO ids are the demand's indices
        self.live: set[int] = set()
        self._live = np.empty(0, dtype=np.int64)
        self.due = np.zeros(len(demand), dtype=np.int64)  # the step of each vehicle's next read
        # [m] the entry into [lo, hi] by direction of travel, and the most a vehicle moves in a step
        self.entry = np.where(demand.direction == 2, lo, -hi)
        self.sign = np.where(demand.direction == 2, 1.0, -1.0)
        self.reach = demand.speed * STEP_LENGTH * 1.01  # 1 %: SUMO's speeds never exceed the maximum

    def read(self, step: int) -> tuple[np.ndarray, np.ndarray]:
        """After SUMO's step ``step``: (demand indices read, their positions (n, 2) [m])."""
        sim = self.api.simulation
        departed, arrived = sim.getDepartedIDList(), sim.getArrivedIDList()
        if departed or arrived:
            self.live.update(map(int, departed))
            self.live.difference_update(map(int, arrived))
            self._live = np.fromiter(sorted(self.live), dtype=np.int64, count=len(self.live))
        index = self._live[self.due[self._live] <= step]
        if not len(index):
            return index, np.empty((0, 2))
        get_position, names = self.api.vehicle.getPosition, self.names
        xy = np.array([get_position(names[i]) for i in index.tolist()])
        gap = self.entry[index] - self.sign[index] * xy[:, 0]  # > 0: upstream of the sampled stretch
        self.due[index] = step + np.maximum(np.floor(gap / self.reach[index]), 1).astype(np.int64)
        return index, xy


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
    add.write_text(_additional_xml(demand, routes))
    warm_steps = int(round(WARM_UP / STEP_LENGTH))
    lead_steps = int(np.ceil(SAMPLE_LEAD * FRAME_RATE))
    num_steps = warm_steps + plan.num_frames + lead_steps  # on past the last frame: lane changes end
    args = [
        "-n", str(net), "-a", str(add),
        "--step-length", f"{STEP_LENGTH}", "--begin", "0", "--end", f"{num_steps * STEP_LENGTH + 1:.2f}",
        "--seed", str(plan.seed % 2**31), "--lanechange.duration", f"{_LANE_CHANGE_DURATION}",
        *option_args({**SUMO_OPTIONS, **_EXTRA_OPTIONS}),
    ]  # fmt: skip
    # A lane change seen in the window gets its S-shape from the whole manoeuvre (hdsumo.data.synth.columns),
    # which may begin out of sight.
    first_frame = -lead_steps
    lo, hi = -SAMPLE_MARGIN, plan.window_length + SAMPLE_MARGIN
    frames: list[np.ndarray] = []
    vehicles: list[np.ndarray] = []
    points: list[np.ndarray] = []
    with SumoSimulation(args) as sim:
        api = sim.api
        veh = api.vehicle
        # departSpeed "desired": SUMO retries each step until that speed is safe. "max" (the fastest safe
        # speed) inserts slow vehicles into short gaps, which then jam the entry and cap the flow.
        for i in range(len(demand)):
            veh.add(str(i), routes[int(demand.direction[i])], typeID=vehicle_type_id(i),
                    depart=f"{demand.depart[i]:.2f}", departLane=str(int(demand.lane[i])),
                    departSpeed="desired")  # fmt: skip
        zones = _SlowZones(plan, veh, demand.direction)
        reader = _Reader(api, demand, lo, hi)
        for step in range(1, num_steps + 1):
            api.simulationStep()
            index, xy = reader.read(step)
            zones.update(step * STEP_LENGTH, reader.live, index, xy[:, 0])
            frame = step - warm_steps
            if frame < first_frame:
                continue
            near = (xy[:, 0] >= lo) & (xy[:, 0] <= hi)
            vehicles.append(index[near])
            points.append(xy[near])
            frames.append(np.full(len(vehicles[-1]), frame, dtype=np.int64))
    xy = np.concatenate(points) if points else np.empty((0, 2))
    return Samples(
        frame=np.concatenate(frames) if frames else np.empty(0, np.int64),
        vehicle=np.concatenate(vehicles) if vehicles else np.empty(0, np.int64),
        x=np.ascontiguousarray(xy[:, 0]), y=np.ascontiguousarray(xy[:, 1]),
    )  # fmt: skip
