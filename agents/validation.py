"""Validation of a trained policy on held-out recordings: its action errors against the expert's, offline,
and its collision and off-road rates driving the held-out egos (closed loop).

:func:`hdsumo.agents.train.run_training` writes both into the run's ``validation.json``; they are importable
from :mod:`hdsumo.agents.train` too.
"""

from __future__ import annotations

import numpy as np

from hdsumo.agents.common import Policy
from hdsumo.data.dataset import ExpertDataset
from hdsumo.env.config import EnvConfig


def action_errors(policy: Policy, dataset: ExpertDataset, constant: np.ndarray) -> dict[str, float]:
    """Held-out action errors [m/s^2] of the deterministic policy and of a constant-action baseline.

    Both are compared with the expert action as the env can execute it (clipped, or snapped to the grid);
    ``mse_ratio`` < 1 means the policy beats the constant.

    Args:
        policy: the trained policy.
        dataset: held-out expert pairs.
        constant: the baseline's acceleration (2,) [m/s^2], e.g. the training mean.
    """
    spec = policy.action_spec
    expert = spec.from_env(spec.to_env(dataset.actions))
    predicted = spec.from_env(policy.act(dataset.obs, deterministic=True))
    base = spec.from_env(spec.to_env(np.asarray(constant)[None]))
    err, base_err = (predicted - expert) ** 2, (base - expert) ** 2
    return {
        "samples": len(dataset),
        "rmse_lon": float(np.sqrt(err[:, 0].mean())),
        "rmse_lat": float(np.sqrt(err[:, 1].mean())),
        "baseline_rmse_lon": float(np.sqrt(base_err[:, 0].mean())),
        "baseline_rmse_lat": float(np.sqrt(base_err[:, 1].mean())),
        "mse_ratio": float((err / spec.scale**2).sum() / max((base_err / spec.scale**2).sum(), 1e-12)),
    }


def closed_loop(policy: Policy, env_config: EnvConfig, episodes: int, seed: int = 0) -> dict[str, float]:
    """Drive ``episodes`` episodes (random egos) with the deterministic policy; collision and off-road rates.

    Opens one simulation in this process: call only when no other is open here.
    """
    from hdsumo.env.envs import HighDEnv
    from hdsumo.env.rollout import rollout

    env = HighDEnv(env_config, **policy.env_kwargs)
    ends = {"collision": 0, "off_road": 0}
    distance, steps = [], 0
    try:
        for ep in range(episodes):
            trace, events = rollout(env, policy, seed + ep)
            ends["collision"] += bool(trace.collision_with)
            ends["off_road"] += trace.off_road
            distance.append(trace.distance)
            steps += events["steps"]
    finally:
        env.close()
    return {
        "episodes": episodes,
        "collision_rate": ends["collision"] / max(episodes, 1),
        "off_road_rate": ends["off_road"] / max(episodes, 1),
        "mean_distance_m": float(np.mean(distance)) if distance else 0.0,
        "mean_steps": steps / max(episodes, 1),
    }
