"""The standard interfaces users reach for: registration on `import hdsumo`, finite observation bounds that
both env checkers accept, PettingZoo's seed test, several environments in one process (PettingZoo's parallel
API test: test_multi.py; `--version` and `python -m hdsumo`: test_cli.py)."""

from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from hdsumo.env import HighDEnv, HighDMultiEnv
from hdsumo.env.observation import OBS_DIM, ObservationConfig, observation_bounds


def test_import_hdsumo_registers_without_side_effects(nets) -> None:
    """Both ids are registered on `import hdsumo` alone, and gym.make builds working environments."""
    code = (
        "import sys, numpy as np, gymnasium as gym, hdsumo\n"
        "heavy = [m for m in ('libsumo', 'traci', 'torch', 'hdsumo.env') if m in sys.modules]\n"
        "assert not heavy, heavy\n"
        "assert {'hdsumo/HighD-v0', 'hdsumo/HighDMulti-v0'} <= set(gym.registry)\n"
        f"env = gym.make('hdsumo/HighD-v0', scenarios=('track_07',), scenario_root={str(nets)!r})\n"
        "obs, info = env.reset(seed=0)\n"
        "assert env.observation_space.contains(obs)\n"
        "obs, info = env.reset(seed=1)\n"
        f"assert obs.shape == ({OBS_DIM},) and obs.dtype == np.float32, obs.shape\n"
        "assert info['frame'] >= 1 and info['recording'] == 'track_07', info\n"
        "env.close()\n"
        "env = gym.make('hdsumo/HighDMulti-v0', scenarios=('track_07',),"
        f" scenario_root={str(nets)!r}, num_egos=2)\n"
        "obs, _ = env.unwrapped.reset(seed=0)\n"
        "assert 1 <= len(obs) <= 2, obs\n"
        "env.close()\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr


def test_bounds_are_finite_and_follow_the_sensing_range() -> None:
    low, high = observation_bounds(ObservationConfig(sensing_range=60.0))
    assert np.all(np.isfinite(low)) and np.all(np.isfinite(high)) and np.all(low < high)
    assert high[7] == 60.0 and low[7] == -60.0  # the first neighbour's gap


@pytest.mark.parametrize("action_type", ["continuous", "discrete"])
def test_both_checkers_pass_without_warnings(nets, action_type: str) -> None:
    """Gymnasium's checker, its render check included, and SB3's; neither warns about the bounds."""
    env = HighDEnv(
        scenarios=("track_07",), scenario_root=str(nets), action_type=action_type, render_mode="rgb_array"
    )
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            gym_check_env(env)  # with its render check
            sb3_check_env(env, warn=True)
        messages = [str(w.message) for w in caught]
        assert not [m for m in messages if "inf" in m.lower() or "bound" in m.lower()], messages
    finally:
        env.close()


def test_observations_stay_inside_the_bounds_when_flooring_it(nets) -> None:
    """Full throttle and full steer: speeds grow and the ego leaves the road, yet every observation lies
    in the space (observe clips); the recorded ones lie there unclipped."""
    env = HighDEnv(scenarios=("track_07",), scenario_root=str(nets), frames_per_action=25)
    try:
        space = env.observation_space
        for seed, action in ((0, [1.0, 0.0]), (1, [1.0, 1.0]), (2, [-1.0, -1.0])):
            obs, _ = env.reset(seed=seed)
            assert space.contains(obs)
            for _ in range(100):
                obs, _, term, trunc, _ = env.step(np.array(action, dtype=np.float32))
                assert space.contains(obs), obs
                if term or trunc:
                    break
    finally:
        env.close()


# ------------------------------------------------------------------ several environments in one process


def test_sb3_default_vec_env_runs_two_environments_in_one_process(nets) -> None:
    """SB3's make_vec_env uses DummyVecEnv: both environments live in this process. The first runs on
    this process's libsumo, the second in a worker process of its own, said once."""
    from stable_baselines3.common.env_util import make_vec_env

    from hdsumo.env.worker import SECOND_SIMULATION

    kwargs = {"scenarios": ("track_07",), "scenario_root": str(nets)}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        venv = make_vec_env("hdsumo/HighD-v0", n_envs=2, env_kwargs=kwargs)
        try:
            venv.seed(3)  # both the same seed: the same ego, the same episode
            obs = venv.reset()
            assert [env.unwrapped.runs_in_worker for env in venv.envs] == [False, True]
            for _ in range(30):
                action = np.tile(venv.action_space.sample(), (2, 1))
                obs, rewards, dones, _ = venv.step(action)
                assert obs.shape == (2, *venv.observation_space.shape)
        finally:
            venv.close()
    said = [w for w in caught if SECOND_SIMULATION in str(w.message)]
    assert len(said) <= 1  # once per process (an earlier test may have said it already)


def test_gymnasium_environments_match_in_one_process(nets) -> None:
    from gymnasium.utils.env_match import check_environments_match

    envs = [HighDEnv(scenarios=("track_07",), scenario_root=str(nets)) for _ in range(2)]
    try:
        envs[1].action_space.seed(0)
        check_environments_match(envs[0], envs[1], num_steps=60, seed=7, skip_render=True)
        assert [e.runs_in_worker for e in envs] == [False, True]
    finally:
        for env in envs:
            env.close()


def test_pettingzoo_parallel_seed_test_passes(nets) -> None:
    from pettingzoo.test import parallel_seed_test

    def make() -> HighDMultiEnv:
        return HighDMultiEnv(scenarios=("track_07",), scenario_root=str(nets), num_egos=2)

    parallel_seed_test(make, num_cycles=60)


def test_an_explicit_libsumo_still_refuses_a_second_simulation(nets) -> None:
    from hdsumo.datatypes.scenario import load_scenario
    from hdsumo.sim.replay import Replay
    from hdsumo.sim.simulation import SumoError

    scenario = load_scenario("track_07", nets)
    first, second = Replay(scenario), Replay(scenario, backend="libsumo")
    try:
        first.start()
        with pytest.raises(SumoError, match="already running"):
            second.start()
    finally:
        first.close()
        second.close()


def test_a_second_environment_renders_and_fails_as_the_first(nets) -> None:
    """In its worker, the second environment draws the same pictures and raises the same errors."""
    kwargs = {"scenarios": ("track_07",), "scenario_root": str(nets), "render_mode": "rgb_array"}
    first, second = HighDEnv(**kwargs), HighDEnv(**kwargs)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # said once per process
            for env in (first, second):
                env.reset(seed=5)
                env.step(np.zeros(2, dtype=np.float32))
        assert second.runs_in_worker and not first.runs_in_worker
        np.testing.assert_array_equal(first.render(), second.render())
        for env in (first, second):
            with pytest.raises(ValueError, match="no recorded vehicle with id 999999"):
                env.reset(options={"ego_id": 999999})
    finally:
        first.close()
        second.close()
    assert not second.runs_in_worker  # closed with its environment
