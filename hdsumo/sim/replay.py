"""Log replay: every recorded vehicle forced along its recorded trajectory inside SUMO.

Each vehicle is added at its first frame (its own length and width, its recorded speed, speed mode 0 and
lane-change mode 0, so SUMO's models never intervene), placed every step with ``moveToXY(keepRoute=2)`` at its
recorded front bumper and heading, given its recorded speed with ``setSpeed`` (otherwise SUMO reports the
moved distance over the step, which carries the 1 cm rounding of highD positions as ±0.3 m/s of noise), and
removed after its last frame. SUMO steps at 1/frameRate, so frame f is shown at time (f - 1)/frameRate.

Vehicles that a policy drives (egos) are added with :meth:`Replay.add_driven` and placed with
:meth:`Replay.place_driven`: the replay owns every SUMO call, theirs too.

In sumo-gui (``gui=True``) the replay plays by itself (``--start``), framed on the recorded stretch by a
gui-settings file written at launch (vehicles as boxes in :mod:`hdsumo.sim.render`'s colours, 1.5 times their
size so that a car is a dozen pixels long), and the window closes when the replay ends (``--quit-on-end``: no
modal dialog holding the command). :meth:`Replay.run` paces it: sumo-gui's ``--delay`` does not slow down
steps that TraCI asks for (measured), so the replay sleeps between steps itself.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Collection
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hdsumo.common.deprecation import moved, no_attribute
from hdsumo.datatypes.scenario import Scenario, edge_id, route_id
from hdsumo.sim.simulation import SumoSimulation
from hdsumo.sim.sumo_setup import SUMO_OPTIONS, gui_args, option_args, vtype_xml

# Car-following of vehicles handed over to SUMO (reactive traffic): IDM, with a desired time headway
# near highD's median (about 1.5 s in free flow, less in dense traffic) and typical comfortable
# accelerations; replayed vehicles ignore it (speed mode 0, forced every step).
IDM_TYPES = {
    "Car": dict(accel=1.5, decel=3.0, emergencyDecel=9.0, tau=1.2, minGap=2.0, delta=4),
    "Truck": dict(accel=0.8, decel=2.5, emergencyDecel=7.0, tau=1.6, minGap=2.5, delta=4),
}
# [m] radius of SUMO's map matching in moveToXY (its default is 100 m): a recorded front bumper lies within
# half a lane (< 2 m) of a lane's centre line, and searching 100 m around it cost a third of moveToXY's time
# (lanes of both carriageways and their shapes); off the road a vehicle is still placed exactly (keepRoute=2).
MATCH_RADIUS = 5.0
DRIVEN_COLOUR = (220, 30, 30, 255)  # RGBA of driven vehicles (egos) in sumo-gui: red among the others


@dataclass
class VehicleStates:
    """Vehicle states read back from SUMO after a step; arrays of shape (num_vehicles,), sorted by id.

    Attributes:
        ids: recorded vehicle ids.
        x, y: front-bumper centre in SUMO's frame [m].
        angle: heading [navigational deg].
        speed: [m/s].
        lane: SUMO lane index.
    """

    ids: np.ndarray
    x: np.ndarray
    y: np.ndarray
    angle: np.ndarray
    speed: np.ndarray
    lane: np.ndarray


@dataclass
class ReplayStats:
    """What SUMO reported during a replay."""

    frames: int = 0
    collisions: list[tuple[float, str, str]] = field(default_factory=list)  # (time, collider, victim)
    teleports: int = 0
    wall_seconds: float = 0.0  # in the steps themselves (without pacing)
    run_seconds: float = 0.0  # of Replay.run, pacing included
    window_closed: bool = False  # sumo-gui's window was closed before the end


class Replay:
    """Replays a scenario in SUMO, one frame per step.

    Args:
        scenario: from :func:`hdsumo.datatypes.scenario.load_scenario`.
        directions: driving directions to replay (1, 2 or both); the other carriageway stays empty.
        exclude: recorded ids not to replay (e.g. the vehicle an ego policy drives).
        gui: run sumo-gui through TraCI instead of headless.
        backend: ``"libsumo"`` (default headless) or ``"traci"``.
        sumo_args: extra SUMO options (e.g. ``["--fcd-output", "fcd.xml"]``).
    """

    def __init__(
        self,
        scenario: Scenario,
        directions: Collection[int] = (1, 2),
        exclude: Collection[int] = (),
        gui: bool = False,
        sumo_args: Collection[str] = (),
        backend: str | None = None,
    ) -> None:
        self.scenario = scenario
        self.gui = gui
        self.directions = tuple(sorted(set(directions)))
        self.exclude = {int(v) for v in exclude}
        self.sim = SumoSimulation(self._sumo_args(list(sumo_args)), gui=gui, backend=backend)
        self.frame = 0
        self.stats = ReplayStats()
        self._present: set[int] = set()
        self.released: set[int] = set()  # handed over to SUMO's own models, still on the road
        self._driven: set[str] = set()  # SUMO ids of the driven vehicles (egos) added since the start
        #: SUMO's collisions of the last step
        self.last_collisions: tuple = ()
        traj = scenario.trajectories
        #: trajectory columns as numpy arrays, by name; the hot loop slices them per frame
        self.columns: dict[str, np.ndarray] = {
            c: traj[c].to_numpy()
            for c in ("id", "x", "y", "angle", "speed", "lane", "lane_pos", "direction", "length", "width")
        }
        self._edge = np.array([edge_id(1), edge_id(2)], dtype=object)[self.columns["direction"] - 1]
        self._sid = traj["id"].astype(str).to_numpy(dtype=object)
        first = traj.drop_duplicates("id")
        ids = first["id"].to_numpy().tolist()
        self._size = dict(
            zip(ids, zip(first["length"].tolist(), first["width"].tolist(), strict=True), strict=True)
        )
        self._vtype = dict(zip(ids, first["class"].astype(str).tolist(), strict=True))
        # the same sizes by id, for :meth:`sizes` (every observation asks for a dozen vehicles')
        self._size_by_id = np.full((int(max(ids, default=0)) + 1, 2), np.nan)
        self._size_by_id[ids] = first[["length", "width"]].to_numpy(dtype=float)
        # the frames' first rows as Python ints (Scenario.frame_slice's bounds, asked every frame)
        self._offsets: list[int] = scenario.frame_offsets.tolist()
        self.last_rows = np.zeros(0, dtype=np.int64)
        self._window: tuple[np.ndarray, float, float] | None = None

    def _sumo_args(self, extra: list[str]) -> list[str]:
        return [
            "-n",
            str(self.scenario.net_file),
            "--additional-files",
            str(self._types_file()),
            "--step-length",
            f"{self.scenario.step_length:g}",
            *option_args(SUMO_OPTIONS),
            *(gui_args(self.scenario, Path(self._tmp.name)) if self.gui else []),
            *extra,
        ]

    def _types_file(self) -> Path:
        """The vTypes ``Car`` and ``Truck`` (IDM, for handed-over vehicles), in a file of their own."""
        lines = ["<additional>"]
        for name, idm in IDM_TYPES.items():
            lines.append(f"    {vtype_xml(name, name, carFollowModel='IDM', maxSpeed=100, **idm)}")
        lines.append("</additional>")
        self._tmp = tempfile.TemporaryDirectory(prefix="hdsumo-replay-")
        path = Path(self._tmp.name) / "vtypes.add.xml"
        path.write_text("\n".join(lines) + "\n")
        return path

    # ------------------------------------------------------------------ lifecycle

    def start(self, frame: int = 1) -> None:
        """Start SUMO so that the next :meth:`step` shows ``frame``; vehicles present then appear in place."""
        if self.sim.running:
            self.close()
        begin = (frame - 1) * self.scenario.step_length
        self.sim.start(["--begin", f"{begin:.6f}"])
        api = self.sim.api
        for d in (1, 2):
            api.route.add(route_id(d), [edge_id(d)])
        self.frame = frame - 1
        self._present = set()
        self.released = set()
        self._driven = set()
        self.last_collisions = ()
        self.stats = ReplayStats()

    def jump(
        self, frame: int, directions: Collection[int] | None = None, exclude: Collection[int] = ()
    ) -> None:
        """Remove every replayed and driven vehicle, without restarting SUMO, so that the next step shows
        ``frame``.

        SUMO's clock keeps running forward; only the replayed frame jumps.
        """
        vehicle = self.sim.api.vehicle
        alive = set(vehicle.getIDList())
        for sid in sorted(self._driven & alive):
            vehicle.remove(sid)
        self._driven = set()
        for vid in self._present | self.released:
            if str(vid) in alive:
                vehicle.remove(str(vid))
        self._present = set()
        self.released = set()
        if directions is not None:
            self.directions = tuple(sorted(set(directions)))
        self.exclude = {int(v) for v in exclude}
        self.frame = frame - 1

    def close(self) -> None:
        self.sim.close()
        self._present = set()
        self.released = set()
        self._driven = set()

    def alive(self) -> bool:
        """Whether SUMO runs and still answers; libsumo may have been closed behind the replay's back, and
        then the replay closes too."""
        if not self.sim.running:
            return False
        try:
            self.sim.api.simulation.getTime()
        except Exception:  # noqa: BLE001 - any failure means it is gone
            self.close()
            return False
        return True

    def __enter__(self) -> Replay:
        if not self.sim.running:
            self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ stepping

    def _rows(self, frame: int) -> np.ndarray:
        """Rows of the trajectories replayed at ``frame`` (its directions, without the excluded ids)."""
        # Scenario.frame_slice's rows (from the offsets kept as ints), and one mask over them: slices and
        # in-place ands instead of a fancy index per condition (each costs more than its arithmetic here)
        offsets = self._offsets
        start, stop = (offsets[frame - 1], offsets[frame]) if 0 < frame < len(offsets) else (0, 0)
        sl = slice(start, stop)
        keep = np.ones(stop - start, dtype=bool)
        if len(self.directions) == 1:
            keep &= self.columns["direction"][sl] == self.directions[0]
        for vid in self.exclude | self.released:
            keep &= self.columns["id"][sl] != vid
        if self._window is not None:
            along, lo, hi = self._window
            at = along[sl]
            keep &= at >= lo
            keep &= at <= hi
        return keep.nonzero()[0] + start

    def restrict(self, along: np.ndarray | None, lo: float = -np.inf, hi: float = np.inf) -> None:
        """Replay, from the next step on, only the rows whose coordinate ``along[row]`` lies in [lo, hi].

        Vehicles that leave the window leave SUMO; vehicles that enter it are added where their logs put
        them. An environment keeps the window around its ego, so that SUMO only moves the vehicles the ego
        can sense or touch. ``along=None`` replays every row again.

        Args:
            along: a coordinate of every trajectory row, shape (rows,) (e.g. s in the road frame [m]).
            lo, hi: the window's bounds, in the same unit.
        """
        self._window = None if along is None else (along, lo, hi)

    def step(self) -> None:
        """Advance SUMO by one frame with every replayed vehicle at its recorded state."""
        t0 = time.perf_counter()
        api = self.sim.api
        vehicle = api.vehicle
        frame = self.frame + 1
        rows = self._rows(frame)
        c = self.columns
        ids = c["id"][rows].tolist()
        now = set(ids)
        for vid in self._present - now:
            vehicle.remove(str(vid))
        move, set_speed = vehicle.moveToXY, vehicle.setSpeed
        # Python lists, not numpy scalars, in the per-vehicle loop: it runs 25 times per simulated second.
        columns = (self._sid[rows].tolist(), self._edge[rows].tolist(), c["lane"][rows].tolist(),
                   c["x"][rows].tolist(), c["y"][rows].tolist(), c["angle"][rows].tolist(),
                   c["speed"][rows].tolist())  # fmt: skip
        for k, (vid, sid, edge, lane, x, y, angle, speed) in enumerate(zip(ids, *columns, strict=True)):
            if vid not in self._present:
                self._add(vid, sid, lane, speed, int(rows[k]))
            move(sid, edge, lane, x, y, angle, 2, MATCH_RADIUS)
            set_speed(sid, speed)
        self._present = now
        self.last_rows = rows
        self.sim.step()
        if self.released:
            self.released -= {int(v) for v in api.simulation.getArrivedIDList() if v.isdigit()}
        self.frame = frame
        self.stats.frames += 1
        self.last_collisions = api.simulation.getCollisions()
        for col in self.last_collisions:
            self.stats.collisions.append((self.sim.time, col.collider, col.victim))
        self.stats.teleports += api.simulation.getStartingTeleportNumber()
        self.stats.wall_seconds += time.perf_counter() - t0

    def _add(self, vid: int, sid: str, lane: int, speed: float, row: int) -> None:
        self._add_placed(
            sid, route_id(int(self.columns["direction"][row])), self._vtype[vid], *self._size[vid],
            departLane=str(max(lane, 0)), departPos=f"{max(float(self.columns['lane_pos'][row]), 0.0):.3f}",
            departSpeed=f"{speed:.3f}",
        )  # fmt: skip

    def _add_placed(
        self, sid: str, route: str, vtype: str, length: float, width: float, **depart: str
    ) -> None:
        """Add a vehicle that only its placements move: speed mode 0, no lane changes of its own."""
        vehicle = self.sim.api.vehicle
        vehicle.add(sid, route, typeID=vtype, depart="now", **depart)
        vehicle.setLength(sid, length)
        vehicle.setWidth(sid, width)
        vehicle.setSpeedMode(sid, 0)
        vehicle.setLaneChangeMode(sid, 0)

    def run(self, end_frame: int | None = None, speed: float | None = None) -> ReplayStats:
        """Step until ``end_frame`` (default: the recording's last frame), with ``speed`` no faster than that
        many times real time. In sumo-gui, closing the window ends the run (``stats.window_closed``)."""
        end = self.scenario.num_frames if end_frame is None else min(end_frame, self.scenario.num_frames)
        t0, first = time.perf_counter(), self.frame
        while self.frame < end:
            try:
                self.step()
            except Exception as err:
                if self.gui and type(err).__name__ == "FatalTraCIError":  # sumo-gui is gone
                    self.stats.window_closed = True
                    break
                raise
            if speed:
                wait = t0 + (self.frame - first) * self.scenario.step_length / speed - time.perf_counter()
                if wait > 0:
                    time.sleep(wait)
        self.stats.run_seconds += time.perf_counter() - t0
        return self.stats

    def release(self, vid: int, desired_speed: float) -> None:
        """Hand a replayed vehicle over to SUMO's car-following (IDM) from its current state.

        It keeps its lane (no lane changes), its position and speed carry on from the last frame, and it
        leaves the simulation when it reaches the end of its edge.

        Args:
            vid: a recorded vehicle present in the replay.
            desired_speed: its desired speed from now on [m/s] (e.g. its recorded maximum).
        """
        if vid not in self._present:
            raise ValueError(f"vehicle {vid} is not replayed now")
        vehicle = self.sim.api.vehicle
        sid = str(vid)
        vehicle.setMaxSpeed(sid, desired_speed)
        vehicle.setSpeedMode(sid, 31)  # SUMO's default: safe speed, braking limits
        vehicle.setSpeed(sid, -1)  # no more forced speed: the car-following model decides
        self._present.discard(vid)
        self.released.add(vid)

    # ------------------------------------------------------------------ driven vehicles

    def add_driven(self, sid: str, direction: int, length: float, width: float, speed: float) -> None:
        """Add a vehicle that a policy drives (an ego) on a carriageway (1 or 2), ``length`` x ``width`` [m],
        departing at ``speed`` [m/s] along it; SUMO's models never move it (:meth:`place_driven` does)."""
        self._add_placed(sid, route_id(direction), "Car", length, width, departSpeed=f"{max(speed, 0.0):.3f}")
        self.sim.api.vehicle.setColor(sid, DRIVEN_COLOUR)
        self._driven.add(sid)

    def place_driven(
        self, sid: str, direction: int, lane: int, x: float, y: float, angle: float, speed: float
    ) -> None:
        """Put a driven vehicle at front bumper (x, y) [m] with heading ``angle`` [navigational deg] and
        ``speed`` [m/s] for the next step; off the road too (``keepRoute=2``)."""
        vehicle = self.sim.api.vehicle
        # matched within MATCH_RADIUS, as the replayed vehicles are: SUMO's default 100 m made this call cost
        # three times theirs (measured); on or near the carriageway a lane lies within it
        vehicle.moveToXY(sid, edge_id(direction), lane, x, y, angle, 2, MATCH_RADIUS)  # keepRoute=2
        vehicle.setSpeed(sid, speed)

    def remove_driven(self, sid: str) -> None:
        """Take a driven vehicle out of SUMO (an ego that has ended, leaving the road to the others)."""
        self.sim.api.vehicle.remove(sid)
        self._driven.discard(sid)

    def collided(self) -> set[str]:
        """SUMO ids of the vehicles in the collisions SUMO saw in the last step (either party)."""
        return {v for col in self.last_collisions for v in (col.collider, col.victim)}

    def replayed_ids(self) -> np.ndarray:
        """Recorded ids of the vehicles following their logs now, sorted."""
        return np.array(sorted(self._present), dtype=np.int64)

    @property
    def present(self) -> np.ndarray:
        """Recorded ids of the vehicles in SUMO now (replayed and handed over), sorted."""
        return np.array(sorted(self._present | self.released), dtype=np.int64)

    def read_states(self, released_only: bool = False) -> VehicleStates:
        """States as SUMO holds them now, vectorised over the present (or only the handed-over) vehicles.

        Read with getters when asked, not subscribed to: SUMO computes a subscription's results every step
        for every subscribed vehicle, and an environment reads once per decision (every fifth frame), so
        subscriptions cost it a tenth of its step (measured in ``benchmarks/README.md``).
        """
        vehicle = self.sim.api.vehicle
        ids = np.array(sorted(self.released), dtype=np.int64) if released_only else self.present
        sids = [str(v) for v in ids.tolist()]
        pos = np.array([vehicle.getPosition(s) for s in sids], dtype=float).reshape(-1, 2)
        return VehicleStates(
            ids=ids,
            x=pos[:, 0],
            y=pos[:, 1],
            angle=np.array([vehicle.getAngle(s) for s in sids], dtype=float),
            speed=np.array([vehicle.getSpeed(s) for s in sids], dtype=float),
            lane=np.array([vehicle.getLaneIndex(s) for s in sids], dtype=np.int64),
        )

    def sizes(self, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lengths and widths [m] of recorded vehicles, shape (len(ids),) each."""
        pairs = self._size_by_id[np.asarray(ids, dtype=np.int64)]
        return pairs[:, 0], pairs[:, 1]

    def recorded_states(self, frame: int | None = None) -> VehicleStates:
        """The recorded states of a frame (default: the one shown now), in the same layout."""
        rows = self._rows(self.frame if frame is None else frame)
        order = np.argsort(self.columns["id"][rows], kind="stable")
        rows = rows[order]
        c = self.columns
        return VehicleStates(
            ids=c["id"][rows].astype(np.int64),
            x=c["x"][rows],
            y=c["y"][rows],
            angle=c["angle"][rows],
            speed=c["speed"][rows],
            lane=c["lane"][rows].astype(np.int64),
        )


def replay_scenario(
    scenario: Scenario,
    gui: bool = False,
    begin: float | None = None,
    end: float | None = None,
    sumo_args: Collection[str] = (),
    backend: str | None = None,
    speed: float | None = None,
) -> ReplayStats:
    """Replay a scenario from ``begin`` to ``end`` seconds of the recording (default: all of it); in sumo-gui
    at ``speed`` times real time (default 1), headless as fast as it goes unless ``speed`` is given."""
    fps = 1.0 / scenario.step_length
    first = 1 if begin is None else max(1, int(round(begin * fps)) + 1)
    last = None if end is None else int(round(end * fps)) + 1
    replay = Replay(scenario, gui=gui, sumo_args=sumo_args, backend=backend)
    replay.start(first)
    try:
        return replay.run(last, speed=speed if speed or not gui else 1.0)
    finally:
        replay.close()


def __getattr__(name: str) -> object:
    # The vTypes and sumo-gui's settings moved to hdsumo.sim.sumo_setup in 0.2 (every run shares them)
    if name in ("VEHICLE_TYPES", "GUI_COLOURS", "GUI_WINDOW"):
        from hdsumo.sim import sumo_setup

        return moved(f"{__name__}.{name}", f"hdsumo.sim.sumo_setup.{name}", getattr(sumo_setup, name))
    raise no_attribute(__name__, name)
