"""The simulation that :class:`hdsumo.env.HighDEnv` and :class:`hdsumo.env.HighDMultiEnv` share.

:class:`EnvCore` keeps the scenarios loaded, starts an episode's replay with the egos in it, moves the egos
(:mod:`hdsumo.datatypes.dynamics`) and the traffic one frame at a time, and ends each ego on a collision
(:mod:`hdsumo.env.collision`) or on leaving the road; in reactive traffic it hands followers over
(:mod:`hdsumo.env.handover`). Every SUMO call goes through the episode's :class:`hdsumo.sim.replay.Replay`.
The environments add the Gymnasium and PettingZoo APIs, the action mapping and rendering on top.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from hdsumo.datatypes.dynamics import integrate
from hdsumo.datatypes.geometry import speed_components
from hdsumo.env.collision import Others, at_fault, first_overlap, follower_gap, is_cut_in
from hdsumo.env.config import EnvConfig
from hdsumo.env.control import FRAME_S, interval_remains
from hdsumo.env.ego import EGO_ID, Ego
from hdsumo.env.ego_scenario import EgoScenario, load_ego_scenario
from hdsumo.env.handover import followers_to_hand_over
from hdsumo.env.observation import Snapshot, observe
from hdsumo.sim.render import CAR, HANDED_OVER, OTHER_EGO, TRUCK, Boxes, ego_view
from hdsumo.sim.replay import Replay
from hdsumo.sim.simulation import SumoError

Step = tuple[dict[str, np.ndarray], dict[str, float], dict[str, bool], dict[str, bool], dict[str, dict]]


class EnvCore:
    """Episodes of one or more egos in replayed (or reactive) traffic, keyed by the egos' SUMO ids.

    Args:
        config: the environment's :class:`hdsumo.env.EnvConfig`.
        gui: run the replays in sumo-gui.
    """

    def __init__(self, config: EnvConfig, gui: bool = False) -> None:
        self.config = config
        self._gui = gui
        self._loaded: dict[str, EgoScenario] = {}
        self.replay: Replay | None = None  # of the current scenario, once an episode has started
        self.current: str | None = None  # name of the current scenario
        self.egos: list[Ego] = []
        self.stopped = True  # no episode runs: none started yet, or SUMO failed during the last one
        self.frame_dt = FRAME_S  # [s] a frame of the current scenario (its own from the first reset)
        self._hold_on_log = False
        self._handed_over: set[int] = set()
        self._shown: dict[str, Others] = {}  # the other vehicles each ego saw at the last frame
        self._last_accs: dict[str, tuple[float, float]] = {}
        self._trucks: dict[str, np.ndarray] = {}

    # ------------------------------------------------------------------ scenarios

    def scenario(self, name: str) -> EgoScenario:
        """A scenario of the config's ``scenario_root``, loaded at its first use."""
        if name not in self._loaded:
            c = self.config
            self._loaded[name] = load_ego_scenario(name, c.scenario_root, c.ego_classes, c.min_ego_coverage)
        return self._loaded[name]

    def pick_scenario(self, options: dict[str, Any], rng: np.random.Generator) -> tuple[str, EgoScenario]:
        """``options["recording"]``, else one of the config's scenarios drawn with ``rng``."""
        c = self.config
        name = options.get("recording")
        if name is None:
            name = c.scenarios[int(rng.integers(len(c.scenarios)))]
        return str(name), self.scenario(str(name))

    def eligible(self, name: str, loaded: EgoScenario) -> np.ndarray:
        """The ids an ego may be sampled from; raises ValueError without any."""
        if len(loaded.eligible) == 0:
            raise ValueError(f"{name}: no vehicle eligible as ego (classes {self.config.ego_classes})")
        return loaded.eligible

    def active(self) -> list[Ego]:
        """The egos still driving."""
        return [e for e in self.egos if not e.done]

    # ------------------------------------------------------------------ episodes

    def begin(self, name: str, frame: int, ego_ids: list[int], hold_on_log: bool = False) -> None:
        """Show ``frame`` with the given recorded vehicles handed to the agent, at their recorded states;
        ``hold_on_log``: keep them on their logs, ignoring their accelerations."""
        loaded = self.scenario(name)
        direction = loaded.direction[ego_ids[0]]
        road = loaded.roads[direction]
        self._hold_on_log = hold_on_log
        self.frame_dt = loaded.scenario.step_length
        self._start_replay(name, loaded, frame, direction, ego_ids)
        columns = self.replay.columns
        self.egos = []
        for k, vid in enumerate(ego_ids):
            rows = loaded.rows_of[vid]
            first = loaded.first_frame[vid]
            row = int(rows[frame - first])
            s, d, psi = loaded.road_state[row]
            v_lon, v_lat = speed_components(float(columns["speed"][row]), psi)
            e = Ego(
                id=vid,
                road=road,
                s=float(s),
                d=float(d),
                v_lon=float(v_lon),
                v_lat=float(v_lat),
                length=float(columns["length"][row]),
                width=float(columns["width"][row]),
                last_frame=loaded.last_frame[vid],
                rows=rows,
                first_frame=first,
                sumo_id=EGO_ID if len(ego_ids) == 1 else f"{EGO_ID}{k}",
                lane=int(road.lane_of(d)),
            )
            self.egos.append(e)
            self.replay.add_driven(e.sumo_id, road.direction, e.length, e.width, e.v_lon)
        for e in self.egos:
            self._place(e)
        self._follow_egos()
        self.replay.step()
        self._handed_over = set()
        self._last_accs = {}
        self._shown = {e.sumo_id: self._others(e) for e in self.egos}
        self.stopped = False

    def _start_replay(
        self, name: str, loaded: EgoScenario, frame: int, direction: int, ego_ids: list[int]
    ) -> None:
        if self.replay is None or self.current != name or not self.replay.alive():
            if self.replay is not None:
                self.replay.close()
            if loaded.replay is None:  # kept per scenario: switching back only restarts SUMO
                # The episode records collisions itself; SUMO's warnings (emergency braking of handed-over
                # vehicles, its own collision notes) would only flood the console of a batch evaluation.
                loaded.replay = Replay(loaded.scenario, sumo_args=["--no-warnings", "true"], gui=self._gui)
            self.replay = loaded.replay
            self.replay.start(frame)
            self.current = name
        self.replay.jump(frame, directions=(direction,), exclude=ego_ids)

    def _follow_egos(self) -> None:
        """Keep in SUMO only the replayed vehicles an active ego can sense or touch in the next frame.

        A vehicle is sensed when its bumper-to-bumper gap is within the sensing range, so when its centre
        is within the range plus half the two lengths of the ego's; the window adds the longest vehicle's
        length to the range. Moving the others as well would cost SUMO time and change nothing the ego sees.
        """
        s = [e.s for e in self.active()]
        if not s:
            return
        loaded = self._loaded[self.current]
        reach = self.config.observation.sensing_range + loaded.max_length + 1.0
        self.replay.restrict(loaded.road_state[:, 0], min(s) - reach, max(s) + reach)

    def ego_pose(self, e: Ego) -> tuple[float, float, float]:
        """An ego's SUMO front bumper (x, y) [m] and angle [deg]; its heading follows its velocity."""
        return e.road.pose_to_sumo(e.s, e.d, e.psi, e.length)

    def _place(self, e: Ego) -> None:
        x, y, angle = self.ego_pose(e)
        lane = max(e.road.lane_index(e.d), 0)
        self.replay.place_driven(e.sumo_id, e.road.direction, lane, x, y, angle, math.hypot(e.v_lon, e.v_lat))

    def _hold_on_recorded_state(self, e: Ego) -> None:
        """Move an ego to its recorded state of the frame about to be shown."""
        row = e.recorded_row(self.replay.frame + 1)
        if row is None:
            return
        s, d, psi = self._loaded[self.current].road_state[row]
        v_lon, v_lat = speed_components(self.replay.columns["speed"][row], psi)
        e.s, e.d, e.v_lon, e.v_lat = float(s), float(d), float(v_lon), float(v_lat)

    def observe(self, e: Ego) -> np.ndarray:
        """An ego's observation: the recorded vehicles as SUMO holds them now, plus every active ego."""
        states = self.replay.read_states()
        sizes = self.replay.sizes(states.ids)
        snap = Snapshot.from_sumo(e.road, states.ids, states.x, states.y, states.angle, states.speed, *sizes)
        egos = [o for o in self.active() if o is not e] + [e]
        for o in egos:
            snap = snap.concat(o.snapshot())
        return observe(snap, np.array([len(snap) - 1]), e.road, self.config.observation)[0].astype(np.float32)

    def _others(self, e: Ego) -> Others:
        """The other vehicles of an ego's carriageway as shown now.

        Replayed vehicles are where their logs put them (the replay forces them there to the centimetre), so
        their states come from the precomputed road-frame log; handed-over ones are read back from SUMO;
        other egos are where the agent drove them.
        """
        rows = self.replay.last_rows
        others = Others(self.replay.columns["id"][rows], self._loaded[self.current].others_table[rows])
        if self.replay.released:
            st = self.replay.read_states(released_only=True)
            length, width = self.replay.sizes(st.ids)
            s, d, psi = e.road.to_road(st.x, st.y, st.angle, length)
            v_lon, v_lat = speed_components(st.speed, psi)
            others = others.concat(Others.of(st.ids, s, d, psi, v_lon, v_lat, length, width))
        for o in self.active():
            if o is not e:
                others = others.concat(o.as_others())
        return others

    def _handover(self, e: Ego, others: Others) -> None:
        """Reactive traffic: hand replayed followers in the ego's way over to SUMO's car-following model."""
        c = self.config
        replayed = self.replay.replayed_ids()
        ids = followers_to_hand_over(
            e.road, e.s, e.d, e.v_lon, e.length, e.width, others, replayed, c.handover_ttc, c.handover_gap
        )
        for vid in ids:
            self.replay.release(int(vid), self._loaded[self.current].max_speed[int(vid)])
            self._handed_over.add(int(vid))

    def _collision(self, e: Ego, others: Others) -> tuple[int, bool | None]:
        """(id of a vehicle overlapping the ego now, or 0; whether the ego is at fault, None without one)."""
        c = self.config
        k = first_overlap(e.s, e.d, e.psi, e.length, e.width, others)
        if k is None:
            return 0, None
        since_entry = (self.replay.frame - e.cut_in_frame) * self.frame_dt
        cut_in = is_cut_in(since_entry, e.cut_in_gap, c.cut_in_window, c.cut_in_gap)
        return int(others.ids[k]), at_fault(e.s, e.d, e.v_lat, e.length, e.width, others, k, cut_in)

    # ------------------------------------------------------------------ stepping

    def advance(self, accs: dict[str, tuple[float, float]]) -> Step:
        """:meth:`_advance`; SUMO's failures stop the episode and raise :class:`SumoError`."""
        self._last_accs = accs
        try:
            return self._advance(accs)
        except Exception as err:
            if isinstance(err, (ValueError, RuntimeError)) and not _is_sumo_error(err):
                raise
            # SUMO died or refused a command: drop it, so that the next reset starts a fresh one.
            self.stopped = True
            if self.replay is not None:
                self.replay.close()
            raise SumoError(
                f"SUMO stopped during the episode ({err}); call reset() to start a new one"
            ) from err

    def _advance(self, accs: dict[str, tuple[float, float]]) -> Step:
        """Hold each active ego's accelerations (a_lon, a_lat) [m/s^2] for ``frames_per_action`` frames.

        An ego that collides, leaves the road or runs out of stretch or recorded time stops there (and leaves
        SUMO); the others go on. Returns obs, rewards, terminations, truncations, infos, keyed by SUMO id.
        """
        c, dt = self.config, self.frame_dt
        egos = [e for e in self.active() if e.sumo_id in accs]
        s_before = {e.sumo_id: e.s for e in egos}
        out: dict[str, dict[str, Any]] = {
            e.sumo_id: {
                "collision_with": 0,
                "at_fault": None,
                "off_road": False,
                "sumo_collision": False,
                "truncated": False,
            }
            for e in egos
        }
        running = list(egos)
        for _ in range(c.control.frames_per_action):
            if not running:
                break
            for e in running:
                if c.traffic == "reactive":
                    self._handover(e, self._shown[e.sumo_id])
                if self._hold_on_log:
                    self._hold_on_recorded_state(e)
                else:
                    e.s, e.d, e.v_lon, e.v_lat = integrate(e.s, e.d, e.v_lon, e.v_lat, *accs[e.sumo_id], dt)
                self._place(e)
            self._follow_egos()
            self.replay.step()
            sumo_hits = self.replay.collided()
            ended = []
            for e in running:
                r = out[e.sumo_id]
                r["sumo_collision"] |= e.sumo_id in sumo_hits
                others = self._shown[e.sumo_id] = self._others(e)
                lane = e.road.lane_index(e.d)
                if lane >= 0 and lane != e.lane:
                    e.lane_changes += 1
                    e.lane = lane
                    # a collision soon after may be this cut-in's fault
                    e.cut_in_frame = self.replay.frame
                    e.cut_in_gap = follower_gap(e.road, e.s, e.length, others, lane)
                r["off_road"] = not 0.0 <= e.d <= e.road.width
                r["collision_with"], r["at_fault"] = self._collision(e, others)
                if r["collision_with"] or r["off_road"]:
                    ended.append(e)
                elif e.s >= e.road.s_end or not interval_remains(
                    self.replay.frame, e.last_frame, c.control.frames_per_action
                ):
                    r["truncated"] = True
                    ended.append(e)
            running = [e for e in running if e not in ended]
        obs, rewards, terms, truncs, infos = {}, {}, {}, {}, {}
        for e in egos:
            r, sid = out[e.sumo_id], e.sumo_id
            e.distance += e.s - s_before[sid]
            terminated = bool(r["collision_with"] or r["off_road"])
            reward_terms = {
                "progress": c.progress_weight * (e.s - s_before[sid]),
                "collision": -c.collision_penalty if r["collision_with"] else 0.0,
                "off_road": -c.off_road_penalty if r["off_road"] else 0.0,
            }
            obs[sid] = self.observe(e)
            rewards[sid] = float(sum(reward_terms.values()))
            terms[sid], truncs[sid] = terminated, r["truncated"]
            infos[sid] = self.info(
                e, r["collision_with"], r["off_road"], r["sumo_collision"], accs[sid], reward_terms
            )
            infos[sid]["collision_at_fault"] = r["at_fault"]
        for e in egos:
            if terms[e.sumo_id] or truncs[e.sumo_id]:
                e.done = True
                if len(self.egos) > 1:  # with several egos an ended one leaves the road to the others
                    self.replay.remove_driven(e.sumo_id)
        return obs, rewards, terms, truncs, infos

    def info(
        self,
        e: Ego,
        collision_with: int = 0,
        off_road: bool = False,
        sumo_collision: bool = False,
        a: tuple[float, float] = (0.0, 0.0),
        terms: dict[str, float] | None = None,
    ) -> dict[str, Any]:
        """An ego's ``info`` dict (see the README); the defaults are a reset's."""
        row = e.recorded_row(self.replay.frame)
        cols = self.replay.columns
        return {
            "recording": self.current,
            "ego_id": e.id,
            "frame": self.replay.frame,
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
            "xy": self.ego_pose(e)[:2],
            "recorded_xy": None if row is None else (float(cols["x"][row]), float(cols["y"][row])),
            "reward_terms": {} if terms is None else terms,
            "handed_over": sorted(self._handed_over),
        }

    def picture(self, e: Ego) -> np.ndarray:
        """The top-down picture of an ego's surroundings now (:func:`hdsumo.sim.render.ego_view`)."""
        loaded = self._loaded[self.current]
        if self.current not in self._trucks:
            first = loaded.scenario.trajectories.drop_duplicates("id")
            trucks = first["class"].astype(str).to_numpy() == "Truck"
            self._trucks[self.current] = first["id"].to_numpy()[trucks]
        others = self._shown[e.sumo_id]
        colours = np.empty((len(others.ids), 3), dtype=np.uint8)
        colours[:] = CAR
        colours[np.isin(others.ids, self._trucks[self.current])] = TRUCK
        colours[np.isin(others.ids, list(self._handed_over))] = HANDED_OVER
        colours[np.isin(others.ids, [o.id for o in self.egos])] = OTHER_EGO
        vehicles = Boxes(others.s, others.d, others.psi, others.length, others.width, colours)
        row = e.recorded_row(self.replay.frame)
        ghost = None
        if row is not None:
            cols = self.replay.columns
            ghost = (*loaded.road_state[row], cols["length"][row], cols["width"][row])
        acc = self._last_accs.get(e.sumo_id)
        t = (self.replay.frame - 1) * self.frame_dt
        text = (
            f"t {t:6.1f} s  v {3.6 * math.hypot(e.v_lon, e.v_lat):5.1f} km/h  "
            + ("a   -    -  " if acc is None else f"a {acc[0]:+.1f} {acc[1]:+.1f}")
            + f" m/s2  ego {e.id}"
        )
        return ego_view(e.road, (e.s, e.d, e.psi, e.length, e.width), vehicles, ghost, text)

    def close(self) -> None:
        if self.replay is not None:
            self.replay.close()
            self.replay = None
        self.current = None


def _is_sumo_error(err: Exception) -> bool:
    return type(err).__module__.startswith(("libsumo", "traci")) or isinstance(err, SumoError)
