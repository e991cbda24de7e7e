"""The ego environment: API checks, determinism, episode ends, bad input and recovery."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from hdsumo.datatypes.scenario import ScenarioError
from hdsumo.env import HighDEnv, HighDMultiEnv
from hdsumo.env.observation import NEIGHBOURS, OBS_DIM
from hdsumo.sim.simulation import SumoError


@pytest.fixture
def make_env(nets):
    envs = []

    def make(**overrides) -> HighDEnv:
        env = HighDEnv(scenarios=("track_07",), scenario_root=str(nets), **overrides)
        envs.append(env)
        return env

    yield make
    for env in envs:
        env.close()


def _episode(env: HighDEnv, seed: int, steps: int = 25) -> np.ndarray:
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    out = [obs]
    for _ in range(steps):
        obs, _, term, trunc, _ = env.step(rng.uniform(-0.3, 0.3, 2).astype(np.float32))
        out.append(obs)
        if term or trunc:
            break
    return np.array(out)


def test_same_seed_same_episode(make_env) -> None:
    env = make_env()
    a, b = _episode(env, 3), _episode(env, 3)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a[0], _episode(env, 4)[0])
    env.close()  # one libsumo per process: a fresh environment after this one
    np.testing.assert_array_equal(a, _episode(make_env(), 3))


def test_decision_dt_is_frames_per_action_frames(make_env, nets) -> None:
    """Both environments: a decision holds ``frames_per_action`` frames of 1/25 s."""
    env = make_env(frames_per_action=3)
    _, first = env.reset(seed=0)
    assert env.frame_dt == pytest.approx(1 / 25) and env.decision_dt == pytest.approx(3 * 0.04, abs=1e-15)
    _, _, _, _, info = env.step(np.zeros(2, dtype=np.float32))
    assert info["frame"] - first["frame"] == 3  # a decision holds for decision_dt
    env.close()  # one libsumo per process: the multi-ego environment's is its own
    multi = HighDMultiEnv(scenarios=("track_07",), scenario_root=str(nets), num_egos=3)
    try:
        _, firsts = multi.reset(seed=0)
        assert multi.frame_dt == pytest.approx(1 / 25)
        assert multi.decision_dt == pytest.approx(multi.config.control.frames_per_action / 25)
        _, _, _, _, infos = multi.step({a: np.zeros(2, dtype=np.float32) for a in multi.agents})
        assert infos and all(
            infos[a]["frame"] - firsts[a]["frame"] == multi.config.control.frames_per_action for a in infos
        )
    finally:
        multi.close()


def test_reset_jumps_without_restarting_sumo(make_env) -> None:
    env = make_env()
    _, info = env.reset(seed=0)
    sim = env.replay.sim
    traj = env.replay.scenario.trajectories
    for seed in range(1, 6):
        _, info = env.reset(seed=seed)
        assert info["frame"] == int(traj.loc[traj["id"] == info["ego_id"], "frame"].min())
        assert env.replay.sim is sim


def test_absent_neighbours_are_far_not_touching(make_env) -> None:
    env = make_env()
    absent = 0
    for seed in range(20):
        obs, _ = env.reset(seed=seed)
        for k in range(len(NEIGHBOURS)):
            present, gap, *rest = obs[6 + 5 * k : 11 + 5 * k]
            if present == 0:
                absent += 1
                assert gap == env.config.observation.sensing_range and rest == [0.0, 0.0, 0.0]
    assert absent > 0, "every neighbour slot was occupied in every episode: nothing was checked"


def _hold(env, action: list[float], steps: int = 200) -> tuple[float, bool, bool, dict]:
    """Step with one action until the episode ends (or ``steps`` pass); the last reward, flags and info."""
    for _ in range(steps):
        _, reward, term, trunc, info = env.step(np.array(action, dtype=np.float32))
        if term or trunc:
            break
    return reward, term, trunc, info


def test_full_throttle_ends_in_a_collision(make_env) -> None:
    env = make_env()
    # an ego that starts with a vehicle ahead in its lane (recorded vehicles do not react to the ego)
    for ego in env.eligible_egos("track_07"):
        obs, info = env.reset(options={"ego_id": int(ego)})
        if obs[6] == 1 and obs[7] < 60:
            break
    else:
        pytest.fail("no eligible ego with a vehicle ahead in the built-in recording")
    reward, term, trunc, info = _hold(env, [1.0, 0.0])
    assert term and not trunc and info["collision"] and info["collision_with"] != 0
    assert info["reward_terms"]["collision"] < 0 and reward < 0
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2, dtype=np.float32))


def test_steering_off_the_road_terminates(make_env) -> None:
    env = make_env()
    # an ego in the leftmost lane: steering left, it leaves the road with no lane to cross (and nobody to hit)
    for ego in env.eligible_egos("track_07"):
        _, info = env.reset(options={"ego_id": int(ego)})
        if info["lane"] == 2:  # track_07 has three lanes per direction
            break
    else:
        pytest.fail("no eligible ego starting in the leftmost lane in the built-in recording")
    reward, term, trunc, info = _hold(env, [0.0, 1.0])
    assert term and not trunc and info["off_road"] and not info["collision"]
    assert info["reward_terms"]["off_road"] == -env.config.off_road_penalty


def test_log_held_ego_is_truncated_not_terminated(make_env) -> None:
    env = make_env()
    for ego in env.eligible_egos("track_07"):  # one that changes lanes in its recording
        _, info = env.reset(options={"ego_id": int(ego), "hold_on_log": True})
        traj = env.replay.scenario.trajectories
        lanes = traj.loc[traj["id"] == ego, "lane"].to_numpy()
        if np.count_nonzero(np.diff(lanes)) == 1:
            break
    else:
        pytest.fail("no eligible ego with one lane change in the built-in recording")
    for _ in range(10_000):
        _, _, term, trunc, info = env.step(np.zeros(2, dtype=np.float32))
        if term or trunc:
            break
    assert trunc and not term and not info["collision"] and not info["off_road"]
    assert info["lane_changes"] == 1  # it drove its recording, lane change included
    assert info["lane"] == lanes[-1]


def test_bad_input(make_env) -> None:
    env = make_env()
    with pytest.raises(ScenarioError):
        env.reset(options={"recording": "track_55"})
    with pytest.raises(ValueError, match="no recorded vehicle"):
        env.reset(options={"ego_id": 999_999})
    env.reset(seed=0)
    for bad in (np.zeros(3), np.array([np.nan, 0.0]), [[0.1, 0.2]]):
        with pytest.raises(ValueError, match="action"):
            env.step(bad)
    env.close()
    discrete = make_env(action_type="discrete")
    discrete.reset(seed=0)
    with pytest.raises(ValueError, match="integer"):
        discrete.step(0.5)


def test_recovers_after_sumo_dies(make_env) -> None:
    env = make_env()
    env.reset(seed=0)
    import libsumo

    libsumo.close()  # SUMO goes away behind the environment's back
    with pytest.raises(SumoError, match="call reset"):
        env.step(np.zeros(2, dtype=np.float32))
    obs, _ = env.reset(seed=1)
    assert obs.shape == (OBS_DIM,)


def _rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096 / 2**20


def test_many_resets_do_not_grow_memory(make_env) -> None:
    env = make_env()
    for seed in range(50):
        env.reset(seed=seed)
    before = _rss_mb()
    for seed in range(1000):
        env.reset(seed=seed)
        env.step(np.zeros(2, dtype=np.float32))
    assert _rss_mb() - before < 5.0


def test_subprocess_vector_env(nets) -> None:
    from stable_baselines3.common.vec_env import SubprocVecEnv

    def make():
        return HighDEnv(scenarios=("track_07",), scenario_root=str(nets))

    vec = SubprocVecEnv([make, make], start_method="forkserver")
    try:
        vec.seed(5)
        obs = vec.reset()
        assert obs.shape == (2, OBS_DIM)
        for _ in range(5):
            obs, rewards, dones, infos = vec.step(np.zeros((2, 2), dtype=np.float32))
        assert obs.shape == (2, OBS_DIM) and len(infos) == 2
    finally:
        vec.close()


def test_gymnasium_async_vector_env(nets, make_env) -> None:
    """Gymnasium's AsyncVectorEnv: one libsumo per worker, each worker's episode the same as a lone env's."""

    def make():
        return HighDEnv(scenarios=("track_07",), scenario_root=str(nets))

    vec = gym.vector.AsyncVectorEnv([make, make], context="forkserver")
    try:
        obs, infos = vec.reset(seed=[3, 4])
        actions = np.array([[0.3, 0.0], [-0.2, 0.1]], dtype=np.float32)
        steps = [vec.step(actions) for _ in range(5)]
    finally:
        vec.close()
    assert obs.shape == (2, OBS_DIM)
    lone = make_env()
    for k, seed in enumerate((3, 4)):
        first, info = lone.reset(seed=seed)
        np.testing.assert_array_equal(first, obs[k])
        assert info["ego_id"] == infos["ego_id"][k]
        for vec_obs, *_ in steps:
            np.testing.assert_array_equal(lone.step(actions[k])[0], vec_obs[k])
