"""The ego environment ``hdsumo/HighD-v0``: one recorded vehicle handed to a policy, the rest replayed.

The ego starts at its recorded first state; every other vehicle of its carriageway follows its log and does
not react to the ego (the seed paper's setting). The other carriageway is not simulated.

Ego motion is our own point-mass integration in the road frame (:mod:`hdsumo.datatypes.dynamics`:
accelerations (a_lon, a_lat) held over each frame of 1/frameRate, no reversing, heading along the velocity),
placed in SUMO with ``moveToXY(keepRoute=2)`` so that leaving the road is explicit and motion is exact and
deterministic. The simulation itself is :class:`hdsumo.env.core.EnvCore`, which both environments here
drive: this module holds their spaces, action mapping and rendering; their configuration is
:class:`hdsumo.env.config.EnvConfig` (importable from here too).

Actions: ``Box(-1, 1, (2,))`` scaled to (a_lon, a_lat) by ``max_acc_lon``/``max_acc_lat``; or, with
``action_type="discrete"``, an index into the grid ``discrete_acc_lon x discrete_acc_lat`` (lon-major).
The default ranges, +-4 m/s^2 along and +-1.5 m/s^2 across the road, cover the 0.1 % and 99.9 % quantiles
of highD's longitudinal (about -3.5 / +2.5 m/s^2) and lateral (about +-1 m/s^2) accelerations.

Episodes terminate on a collision (:mod:`hdsumo.env.collision`: our oriented-box test against every replayed
vehicle, and who is at fault; SUMO's own collisions are recorded in ``info`` as a cross-check) or when the
ego's centre leaves the carriageway; they are truncated when the ego passes the end of the recorded stretch
or its recorded time runs out.

Reward (default, imitation learners replace it): ``progress_weight`` x metres driven along the road, minus
``collision_penalty`` and ``off_road_penalty``; each term is reported in ``info["reward_terms"]``.
"""

from __future__ import annotations

import time
import warnings
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from hdsumo.common.checks import check_count, is_whole
from hdsumo.env.config import EnvConfig
from hdsumo.env.control import HIGHD_FRAME_RATE, ControlConfig
from hdsumo.env.core import EnvCore
from hdsumo.env.ego import EGO_ID, MAX_EGOS_AT_ONCE, Ego
from hdsumo.env.ego_scenario import EgoScenario
from hdsumo.env.observation import observation_bounds
from hdsumo.env.worker import SECOND_SIMULATION, EnvWorker
from hdsumo.sim.render import Window
from hdsumo.sim.replay import Replay
from hdsumo.sim.simulation import libsumo_taken

_said_second = False  # SECOND_SIMULATION is said once per process


class _EgoEnv(gym.Env):
    """What both environments share: config, spaces, actions, rendering, and the :class:`EnvCore` that runs
    their episodes."""

    metadata = {
        "render_modes": ["human", "rgb_array", "rgb_array_list"],
        "render_fps": HIGHD_FRAME_RATE / ControlConfig.frames_per_action,  # one picture per decision
    }

    def __init__(
        self,
        config: EnvConfig | None = None,
        *,
        render_mode: str | None = None,
        gui: bool = False,
        **overrides: Any,
    ) -> None:
        super().__init__()
        self._gui = gui
        self._paced_at: float | None = None  # wall clock of the last decision, when gui
        config = config or EnvConfig()
        self.config = config.override(**overrides)
        c = self.config
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}"
            )
        self.render_mode = render_mode
        # one picture per decision
        self.metadata = {**type(self).metadata, "render_fps": HIGHD_FRAME_RATE / c.control.frames_per_action}
        self._window = Window(self.metadata["render_fps"]) if render_mode == "human" else None
        self._frames: list[np.ndarray] = []  # rgb_array_list's, since the last render()
        low, high = observation_bounds(c.observation)  # finite: observe() clips to them
        self._obs_space = spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)
        self._act_space = c.control.action_space()
        self._core = EnvCore(self.config, gui=gui)
        self._worker: EnvWorker | None = None  # where its simulation runs when another holds libsumo

    @property
    def runs_in_worker(self) -> bool:
        """Whether this environment's episodes run in a worker process (:mod:`hdsumo.env.worker`): it
        reset while another simulation of this process held libsumo."""
        return self._worker is not None

    def _worker_args(self) -> tuple[tuple, dict[str, Any]]:
        """How the worker builds the same environment."""
        return (self.config,), {"render_mode": self.render_mode}

    def _in_worker(self) -> EnvWorker | None:
        """This environment's worker, started at the first reset that finds libsumo taken by another."""
        global _said_second
        replay = self._core.replay
        if self._worker is None and not self._gui and libsumo_taken(replay.sim if replay else None):
            if replay is not None:
                self._core.close()  # its own (stopped) simulation: the worker has one of its own now
            if not _said_second:
                _said_second = True
                warnings.warn(SECOND_SIMULATION, stacklevel=5)  # reset's caller
            args, kwargs = self._worker_args()
            self._worker = EnvWorker(type(self), args, kwargs)
        return self._worker

    def _start_reset(
        self, seed: int | None, options: dict[str, Any] | None
    ) -> EnvWorker | tuple[dict[str, Any], str, EgoScenario]:
        """The opening of both resets: seeds ``np_random`` (gymnasium's reset), then returns this env's
        worker if its episodes run in one (:meth:`_in_worker`), else (options, name, loaded): the options
        ({} for None) and the scenario they pick (``ScenarioReplays.pick_scenario``, hdsumo.env.lifecycle)."""
        super().reset(seed=seed)
        if worker := self._in_worker():
            return worker
        options = options or {}
        return (options, *self._core.scenarios.pick_scenario(options, self.np_random))

    @property
    def frame_dt(self) -> float:
        """Seconds per frame of the current scenario (SUMO's step; 0.04 before the first reset)."""
        return self._core.frame_dt

    @property
    def decision_dt(self) -> float:
        """[s] simulated between two decisions: ``frames_per_action`` frames of the current recording."""
        return self.config.control.frames_per_action * self._core.frame_dt

    @property
    def replay(self) -> Replay | None:
        """The current scenario's replay (its SUMO), None before the first reset; for inspection."""
        return self._core.replay

    @property
    def window(self) -> Window | None:
        """The on-screen window of ``render_mode="human"``, None in the other modes; for inspection."""
        return self._window

    # ------------------------------------------------------------------ actions

    def accelerations(self, action: Any) -> tuple[float, float]:
        """(a_lon, a_lat) [m/s^2] of an action; raises ValueError for a malformed one."""
        return self.config.control.to_acceleration(action)

    # ------------------------------------------------------------------ episodes

    def eligible_egos(self, recording: str) -> np.ndarray:
        """Ids of the vehicles of a scenario an episode may hand to the agent (sorted; no SUMO started)."""
        return self._core.scenarios.scenario(str(recording)).eligible.copy()

    def render(self) -> np.ndarray | list[np.ndarray] | None:
        """The top-down picture of the (first active) ego's surroundings now: an (H, W, 3) uint8 array with
        ``render_mode="rgb_array"``; with ``"rgb_array_list"`` those of every reset and step since the last
        call; with ``"human"`` shown in a window. See :mod:`hdsumo.sim.render`."""
        if self.render_mode is None:
            gym.logger.warn(
                "render() without a render_mode: make the environment with render_mode='rgb_array'"
            )
            return None
        if self._worker is not None:
            frames = self._worker.call("render")
            if self._window is not None:  # the window is this process's
                self._window.show(frames)
                return None
            return frames
        if self.render_mode == "rgb_array_list":
            frames, self._frames = self._frames, []
            return frames
        if not self._core.egos or self._core.replay is None:
            raise RuntimeError("nothing to render before reset()")
        frame = self._core.picture(self._shown_ego())
        if self._window is not None:
            self._window.show(frame)
            return None
        return frame

    def _shown_ego(self) -> Ego:
        """The ego that pictures show: the first active one, else the first."""
        return next(iter(self._core.active()), self._core.egos[0])

    def _draw_on_step(self, reset: bool = False) -> None:
        """Draw at every reset and step in the human and rgb_array_list modes (rgb_array: when asked)."""
        if self.render_mode == "human":
            self.render()
        elif self.render_mode == "rgb_array_list":
            if reset:
                self._frames = []
            self._frames.append(self._core.picture(self._shown_ego()))

    def close(self) -> None:
        if self._window is not None:
            self._window.close()
        if self._worker is not None:
            self._worker.close()
            self._worker = None
        self._core.close()


class HighDEnv(_EgoEnv):
    """One ego vehicle driven by the agent in replayed highD traffic. See the module docstring.

    Args:
        config: an :class:`EnvConfig`; keyword arguments override its fields, and its control's by their
            names (:meth:`EnvConfig.override`)
            (``gym.make("hdsumo/HighD-v0", scenarios=["track_07"], action_type="discrete")``).
        render_mode: None (nothing is drawn), ``"rgb_array"`` (:meth:`render` returns the top-down picture of
            :func:`hdsumo.sim.render.ego_view`), ``"rgb_array_list"`` (those of every reset and step since the
            last :meth:`render`) or ``"human"`` (the same in a window, at the decision rate).
        gui: run SUMO as sumo-gui (over TraCI, needs a display) and pace the steps at real time, to watch an
            episode; the ego is drawn in red.
    """

    @property
    def observation_space(self) -> spaces.Box:  # type: ignore[override]
        return self._obs_space

    @property
    def action_space(self) -> spaces.Space:  # type: ignore[override]
        return self._act_space

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode. ``options``: ``recording`` (a scenario of the config), ``ego_id`` (a recorded
        vehicle id), ``hold_on_log`` (place the ego on its log, ignoring actions)."""
        start = self._start_reset(seed, options)
        if isinstance(start, EnvWorker):
            return start.call("reset", seed=seed, options=options)
        core, (options, name, loaded) = self._core, start
        if "ego_id" in options and options["ego_id"] is not None:
            ego_id = int(options["ego_id"])
            if ego_id not in loaded.rows_of:
                raise ValueError(f"{name}: no recorded vehicle with id {ego_id}")
        else:
            ego_id = int(self.np_random.choice(core.scenarios.eligible(name, loaded)))
        hold = bool(options.get("hold_on_log", False))
        core.begin(name, loaded.first_frame[ego_id], [ego_id], hold_on_log=hold)
        if self.render_mode is not None:
            self._draw_on_step(reset=True)
        ego = core.egos[0]
        return core.observe(ego), core.info(ego)

    def step(self, action: Any):
        if self._worker is not None:
            return self._worker.call("step", action)
        core = self._core
        if not core.egos or core.egos[0].done or core.stopped:
            raise RuntimeError("the episode has ended (or never started): call reset() first")
        acc = self.accelerations(action)
        sid = core.egos[0].sumo_id
        obs, rewards, terms, truncs, infos = core.advance({sid: acc})
        if self.render_mode is not None:
            self._draw_on_step()
        if self._gui:  # sumo-gui draws as fast as it is stepped: hold each decision for its real time
            now, dt = time.perf_counter(), self.decision_dt
            if self._paced_at is not None and now < self._paced_at + dt:
                time.sleep(self._paced_at + dt - now)
            self._paced_at = time.perf_counter()
        return obs[sid], rewards[sid], terms[sid], truncs[sid], infos[sid]

    # ------------------------------------------------------------------ road-frame states (look-ahead)

    def ego_state(self) -> np.ndarray:
        """The ego's road-frame state now: (4,) float64 s, d [m], v_lon, v_lat [m/s], the state
        :func:`hdsumo.datatypes.dynamics.integrate` moves, so a learner can look a decision ahead from it."""
        if self._worker is not None:
            return self._worker.call("ego_state")
        if not self._core.egos:
            raise RuntimeError("no ego before reset()")
        e = self._core.egos[0]
        return np.array([e.s, e.d, e.v_lon, e.v_lat], dtype=np.float64)

    def log_state(self, frame: int) -> np.ndarray | None:
        """The road-frame state (4,) float64 s, d [m], v_lon, v_lat [m/s] that the ego's recorded vehicle
        had at ``frame`` (the scenario's road log, :attr:`hdsumo.env.ego_scenario.EgoScenario.log`); None
        where it was not recorded then (before its first frame, after its log ended)."""
        if self._worker is not None:
            return self._worker.call("log_state", frame)
        if not self._core.egos:
            raise RuntimeError("no ego before reset()")
        row = self._core.egos[0].recorded_row(int(frame))
        if row is None:
            return None
        return self._core.loaded.log.table[row, [0, 1, 3, 4]].astype(np.float64)


class HighDMultiEnv(_EgoEnv, ParallelEnv):
    """``hdsumo/HighDMulti-v0``: up to ``num_egos`` recorded vehicles of one time window driven at once.

    Parameter sharing in the PS-GAIL style: every ego is driven by the same policy and sees the others as
    ordinary neighbours. A :class:`pettingzoo.ParallelEnv` (it passes ``parallel_api_test``), the API that
    keeps each ego's episode its own: ``reset`` returns ``({agent: obs}, {agent: info})`` and ``step``
    takes ``{agent: action}`` and returns five dicts for the agents that acted; :attr:`agents` lists those
    still driving. Agents are named ``ego0``, ``ego1``, ...; ``info["ego_id"]`` is the recorded vehicle.

    At reset an anchor ego is sampled among the eligible ones; the episode starts at its first frame and
    the other egos are cars of the ego classes present then on the same carriageway with at least
    ``min_remaining`` seconds of recording left (sampled with the seed). An ego that ends leaves SUMO.
    When fewer such cars are there, the episode has fewer agents than :attr:`possible_agents`.
    """

    metadata = {**_EgoEnv.metadata, "name": "hdsumo_highd_multi_v0"}

    def __init__(
        self,
        config: EnvConfig | None = None,
        num_egos: int = 4,
        min_remaining: float = 4.0,
        *,
        render_mode: str | None = None,
        **overrides: Any,
    ) -> None:
        super().__init__(config, render_mode=render_mode, **overrides)
        self.num_egos = check_count("num_egos", num_egos, 1, MAX_EGOS_AT_ONCE)
        self.min_remaining = min_remaining
        self.possible_agents = [f"{EGO_ID}{k}" for k in range(num_egos)]
        self.observation_spaces = dict.fromkeys(self.possible_agents, self._obs_space)
        self.action_spaces = dict.fromkeys(self.possible_agents, self._act_space)

    def observation_space(self, agent: str) -> spaces.Space:  # type: ignore[override]
        """PettingZoo-style: every agent shares the single-ego observation space."""
        return self._obs_space

    def action_space(self, agent: str) -> spaces.Space:  # type: ignore[override]
        """PettingZoo-style: every agent shares the single-ego action space."""
        return self._act_space

    @property
    def agents(self) -> list[str]:
        if self._worker is not None:
            return self._worker.call("agents")
        return [e.sumo_id for e in self._core.active()]

    def _worker_args(self) -> tuple[tuple, dict[str, Any]]:
        return (self.config, self.num_egos, self.min_remaining), {"render_mode": self.render_mode}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """``options``: ``recording``; ``ego_id`` (the anchor, else sampled); or ``ego_ids`` (distinct
        recorded ids, at most ``num_egos``, present at ``frame``, default the first one's first frame) to
        choose every ego."""
        start = self._start_reset(seed, options)
        if isinstance(start, EnvWorker):
            return start.call("reset", seed=seed, options=options)
        core, (options, name, loaded) = self._core, start
        traj = loaded.scenario.trajectories
        if options.get("ego_ids"):
            given = options["ego_ids"]
            if isinstance(given, str | bytes) or not all(map(is_whole, given)):
                raise ValueError(f"ego_ids must list recorded vehicle ids (whole numbers), got {given!r}")
            ids = [int(v) for v in given]
            if len(ids) > self.num_egos:  # each ego is one of possible_agents
                agents = f"{self.possible_agents[0]} to {self.possible_agents[-1]}"
                raise ValueError(
                    f"ego_ids names {len(ids)} vehicles {ids[:8]}{' ...' if len(ids) > 8 else ''}, more than "
                    f"num_egos = {self.num_egos} (agents {agents})"
                )
            if twice := sorted({v for v in ids if ids.count(v) > 1}):
                raise ValueError(f"ego_ids names vehicle(s) {twice} more than once: one ego each")
            for vid in ids:
                if vid not in loaded.rows_of:
                    raise ValueError(f"{name}: no recorded vehicle with id {vid}")
            frame = int(options.get("frame") or loaded.first_frame[ids[0]])
            for vid in ids:
                if not loaded.first_frame[vid] <= frame <= loaded.last_frame[vid]:
                    raise ValueError(f"{name}: vehicle {vid} is not recorded at frame {frame}")
        else:
            if options.get("ego_id") is not None:
                anchor = int(options["ego_id"])
                if anchor not in loaded.rows_of:
                    raise ValueError(f"{name}: no recorded vehicle with id {anchor}")
            else:
                anchor = int(self.np_random.choice(core.scenarios.eligible(name, loaded)))
            frame = loaded.first_frame[anchor]
            at = traj.iloc[loaded.scenario.frame_slice(frame)]
            direction = loaded.direction[anchor]
            last = at["id"].map(loaded.last_frame).to_numpy()
            keep = (
                (at["direction"].to_numpy() == direction)
                & at["class"].astype(str).isin(self.config.ego_classes).to_numpy()
                & (last - frame >= self.min_remaining / loaded.scenario.step_length)
                & (at["id"].to_numpy() != anchor)
            )
            pool = at["id"].to_numpy()[keep]
            extra = self.np_random.choice(pool, size=min(self.num_egos - 1, len(pool)), replace=False)
            ids = [anchor, *sorted(int(v) for v in extra)]
        core.begin(name, frame, ids)
        obs = {e.sumo_id: core.observe(e) for e in core.egos}
        infos = {e.sumo_id: core.info(e) for e in core.egos}
        if self.render_mode is not None:
            self._draw_on_step(reset=True)
        return obs, infos

    def step(self, actions: dict[str, Any]):  # type: ignore[override]
        if self._worker is not None:
            return self._worker.call("step", actions)
        if not self._core.egos or not self.agents:
            raise RuntimeError("every ego has finished (or none started): call reset() first")
        unknown = set(actions) - set(self.agents)
        if unknown:
            raise ValueError(
                f"actions for agents that are not driving: {sorted(unknown)} (driving: {self.agents})"
            )
        missing = set(self.agents) - set(actions)
        if missing:
            raise ValueError(f"no action for driving agents {sorted(missing)}")
        accs = {agent: self.accelerations(a) for agent, a in actions.items()}
        out = self._core.advance(accs)
        if self.render_mode is not None:
            self._draw_on_step()
        return out
