"""One closed-loop episode of a policy in an environment: what evaluation (:mod:`hdsumo.eval.evaluate`), its
videos (:mod:`hdsumo.study.videos`) and training's validation (:mod:`hdsumo.agents.train`) all drive."""

from __future__ import annotations

from typing import Any

import numpy as np

from hdsumo.datatypes.dynamics import inverse
from hdsumo.env.trace import V_LAT, V_LON, Trace, episode_events


def rollout(
    env: Any,
    policy: Any,
    seed: int | None,
    recording: str | None = None,
    ego: int | None = None,
    deterministic: bool = True,
) -> tuple[Trace, dict[str, Any]]:
    """Drive one episode of ``ego`` on ``recording`` (None: the env draws them from ``seed``).

    With a :class:`~hdsumo.env.HighDMultiEnv` the ego drives beside the other policy-driven egos of its
    time window (the same policy acts for all); the episode (and its record) is the ego's own, and ends
    with it.

    Returns:
        The ego's :class:`Trace` (its realised accelerations [m/s^2], from the speeds) and its events: the
        end ("collision", "off_road", "end"), steps, collision details (time [s], x, y, s [m], at fault)
        and how many vehicles were handed over to SUMO.
    """
    from hdsumo.env.envs import HighDMultiEnv

    all_obs, info = env.reset(seed=seed, options={"recording": recording, "ego_id": ego})
    me = None
    if isinstance(env, HighDMultiEnv):  # the anchor of the window is the first ego
        me = next(a for a in all_obs if ego is None or info[a]["ego_id"] == ego)
    obs, info = (all_obs, info) if me is None else (all_obs[me], info[me])
    frame0 = int(info["frame"])
    dt_frame = env.frame_dt  # [s] of one recorded frame
    observations, actions, errors = [], [], []
    while True:
        before, frame = obs, int(info["frame"])
        obs, terminated, truncated, info, all_obs = _step(env, policy, all_obs, me, deterministic)
        observations.append(before)
        # the realised acceleration, from the speeds, as the recorded drivers' is: the commanded one differs
        # where the ego's speed is held at 0 (over the frames it drove: an episode may end mid-step)
        held = max(int(info["frame"]) - frame, 1) * dt_frame
        actions.append(inverse(before[V_LON], before[V_LAT], obs[V_LON], obs[V_LAT], held))
        rec = info["recorded_xy"]
        errors.append(float(np.hypot(*np.subtract(info["xy"], rec))) if rec is not None else np.nan)
        if terminated or truncated:
            break
    trace = Trace(
        obs=np.asarray(observations, dtype=np.float64),
        actions=np.asarray(actions, dtype=np.float64),
        dt=env.decision_dt,
        log_error=np.asarray(errors),
        distance=float(info["distance"]),
        lane_changes=int(info["lane_changes"]),
        collision_with=int(info["collision_with"]),
        off_road=bool(info["off_road"]),
    )
    hit = bool(info["collision"])
    events = episode_events(
        len(actions),
        "collision" if hit else "off_road" if info["off_road"] else "end",
        collision_with=int(info["collision_with"]),
        sumo_collision=bool(info["sumo_collision"]),
        handed_over=len(info["handed_over"]),
        **(_collision(info, (int(info["frame"]) - frame0) * dt_frame) if hit else {}),
    )
    return trace, events


def _collision(info: dict[str, Any], time: float) -> dict[str, float]:
    """A collision's events: its time [s] from the episode's start, where (SUMO x, y, road s [m]), fault."""
    x, y = info["xy"]
    return {
        "collision_time": time,
        "collision_x": float(x),
        "collision_y": float(y),
        "collision_s": float(info["s"]),
        "collision_at_fault": float(info["collision_at_fault"]),
    }


def _step(env: Any, policy: Any, all_obs: Any, me: str | None, deterministic: bool):
    """One decision of every policy-driven ego; the step's (obs, terminated, truncated, info) of the
    evaluated one (``me``; None: the single-ego env's only one), then every ego's observations."""
    if me is None:
        obs, _, terminated, truncated, info = env.step(policy.act(all_obs, deterministic=deterministic))
        return obs, terminated, truncated, info, obs
    agents = env.agents
    batch = policy.act(np.stack([all_obs[a] for a in agents]), deterministic=deterministic)
    all_obs, _, terms, truncs, infos = env.step(dict(zip(agents, batch, strict=True)))
    return all_obs[me], terms[me], truncs[me], infos[me], all_obs
