"""The step loop of the simulation that :class:`hdsumo.env.HighDEnv` and :class:`hdsumo.env.HighDMultiEnv`
share.

:class:`EnvCore` starts an episode in a scenario's replay (:mod:`hdsumo.env.lifecycle` keeps the scenarios
and their SUMO) with the egos in it, moves the egos (:mod:`hdsumo.datatypes.dynamics`) and the traffic one
frame at a time, and ends each ego on a collision (:mod:`hdsumo.env.collision`) or on leaving the road; in
reactive traffic it hands followers over (:mod:`hdsumo.env.handover`). What a step earns and reports is
:mod:`hdsumo.env.reward`'s, its pictures :mod:`hdsumo.env.pictures`'. Every SUMO call goes through the
episode's :class:`hdsumo.sim.replay.Replay`. The environments add the Gymnasium and PettingZoo APIs, the
action mapping and rendering on top.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from hdsumo.datatypes.dynamics import integrate
from hdsumo.datatypes.road_log import Others
from hdsumo.env.collision import at_fault, first_overlap, follower_gap, is_cut_in
from hdsumo.env.config import EnvConfig
from hdsumo.env.control import FRAME_S, interval_remains
from hdsumo.env.ego import EGO_ID, Ego
from hdsumo.env.ego_scenario import EgoScenario
from hdsumo.env.handover import followers_to_hand_over
from hdsumo.env.lifecycle import ScenarioReplays
from hdsumo.env.observation import observe
from hdsumo.env.pictures import Pictures
from hdsumo.env.reward import ego_info, reward_terms
from hdsumo.env.trace import distance, lane_changes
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
        self.scenarios = ScenarioReplays(config, gui)
        self.egos: list[Ego] = []
        self.stopped = True  # no episode runs: none started yet, or SUMO failed during the last one
        self.frame_dt = FRAME_S  # [s] a frame of the current scenario (its own from the first reset)
        self._hold_on_log = False
        self._handed_over: set[int] = set()
        self._shown: dict[str, Others] = {}  # the other vehicles each ego saw at the last frame
        self._last_accs: dict[str, tuple[float, float]] = {}
        self._pictures = Pictures()
        self._log: Others = Others(np.zeros(0, np.int64), np.zeros((0, 9)))  # the episode's (begin)
        self._along = self._log.s
        self._reach = 0.0

    @property
    def replay(self) -> Replay | None:
        """The current scenario's replay, once an episode has started."""
        return self.scenarios.replay

    @property
    def current(self) -> str | None:
        """The current scenario's name."""
        return self.scenarios.current

    @property
    def loaded(self) -> EgoScenario:
        """The current scenario, once an episode has started."""
        return self.scenarios.loaded

    def active(self) -> list[Ego]:
        """The egos still driving."""
        return [e for e in self.egos if not e.done]

    # ------------------------------------------------------------------ episodes

    def begin(self, name: str, frame: int, ego_ids: list[int], hold_on_log: bool = False) -> None:
        """Show ``frame`` with the given recorded vehicles handed to the agent, at their recorded states;
        ``hold_on_log``: keep them on their logs, ignoring their accelerations."""
        loaded = self.scenarios.scenario(name)
        direction = loaded.direction[ego_ids[0]]
        road = loaded.roads[direction]
        self._hold_on_log = hold_on_log
        self.frame_dt = loaded.scenario.step_length
        self.scenarios.start(name, frame, direction, ego_ids)
        # what every frame reads of the scenario, looked up once an episode: its road-frame log, the log's s
        # (the replay's window coordinate) and the window's reach beyond the egos
        self._log = loaded.log
        self._along = self._log.s
        self._reach = self.config.observation.sensing_range + loaded.max_length + 1.0
        columns = self.replay.columns
        self.egos = []
        for k, vid in enumerate(ego_ids):
            rows = loaded.rows_of[vid]
            first = loaded.first_frame[vid]
            row = int(rows[frame - first])
            s, d, _, v_lon, v_lat = loaded.log.table[row, :5]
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

    def _follow_egos(self) -> None:
        """Keep in SUMO only the replayed vehicles an active ego can sense or touch in the next frame.

        A vehicle is sensed when its bumper-to-bumper gap is within the sensing range, so when its centre
        is within the range plus half the two lengths of the ego's; the window adds the longest vehicle's
        length to the range. Moving the others as well would cost SUMO time and change nothing the ego sees.
        """
        s = [e.s for e in self.egos if not e.done]
        if not s:
            return
        self.replay.restrict(self._along, min(s) - self._reach, max(s) + self._reach)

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
        s, d, _, v_lon, v_lat = self.loaded.log.table[row, :5]
        e.s, e.d, e.v_lon, e.v_lat = float(s), float(d), float(v_lon), float(v_lat)

    def observe(self, e: Ego) -> np.ndarray:
        """An ego's observation: the recorded vehicles as SUMO holds them now, plus every active ego."""
        states = self.replay.read_states()
        sizes = self.replay.sizes(states.ids)
        # observed only, never checked for overlaps: no hulls (about 1 % of a step)
        snap = Others.from_sumo(
            e.road, states.ids, states.x, states.y, states.angle, states.speed, *sizes, False
        )
        # the egos' rows as Ego.as_others has them, hull left out as above, in one concatenation (building
        # each ego's table apart cost more than the observation's own arithmetic)
        egos = [o for o in self.active() if o is not e] + [e]
        rows = [(o.s, o.d, o.psi, o.v_lon, o.v_lat, o.length, o.width, np.nan, np.nan) for o in egos]
        snap = Others(
            np.concatenate([snap.ids, np.array([o.id for o in egos])]), np.concatenate([snap.table, rows])
        )
        return observe(snap, np.array([len(snap) - 1]), e.road, self.config.observation)[0].astype(np.float32)

    def _others(self, e: Ego) -> Others:
        """The other vehicles of an ego's carriageway as shown now.

        Replayed vehicles are where their logs put them (the replay forces them there to the centimetre), so
        their states come from the precomputed road-frame log; handed-over ones are read back from SUMO;
        other egos are where the agent drove them.
        """
        rows = self.replay.last_rows
        others = self._log.take(rows)
        if self.replay.released:
            st = self.replay.read_states(released_only=True)
            others = others.concat(
                Others.from_sumo(e.road, st.ids, st.x, st.y, st.angle, st.speed, *self.replay.sizes(st.ids))
            )
        for o in self.egos:
            if o is not e and not o.done:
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
            self.replay.release(int(vid), self.loaded.max_speed[int(vid)])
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
                # lane != e.lane first: the same lane is no change by the definition, and it is this loop's
                # every frame, so it skips the definition's array work (about 3 % of a step)
                if lane != e.lane and lane_changes((e.lane, lane)):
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
            e.distance += distance((s_before[sid], e.s))
            terminated = bool(r["collision_with"] or r["off_road"])
            terms_of = reward_terms(c, e.s - s_before[sid], bool(r["collision_with"]), r["off_road"])
            obs[sid] = self.observe(e)
            rewards[sid] = float(sum(terms_of.values()))
            terms[sid], truncs[sid] = terminated, r["truncated"]
            infos[sid] = self.info(
                e, r["collision_with"], r["off_road"], r["sumo_collision"], accs[sid], terms_of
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
        """An ego's ``info`` dict now (:func:`hdsumo.env.reward.ego_info`); the defaults are a reset's."""
        r = self.replay
        xy = self.ego_pose(e)[:2]
        return ego_info(
            e, self.current, r.frame, r.columns, xy, self._handed_over,
            collision_with, off_road, sumo_collision, a, terms,
        )  # fmt: skip

    def picture(self, e: Ego) -> np.ndarray:
        """The top-down picture of an ego's surroundings now (:mod:`hdsumo.env.pictures`)."""
        return self._pictures.picture(
            self.current, self.loaded, e, self._shown[e.sumo_id], self._handed_over,
            [o.id for o in self.egos], self.replay.frame, self.frame_dt, self._last_accs.get(e.sumo_id),
        )  # fmt: skip

    def close(self) -> None:
        self.scenarios.close()


def _is_sumo_error(err: Exception) -> bool:
    return type(err).__module__.startswith(("libsumo", "traci")) or isinstance(err, SumoError)
