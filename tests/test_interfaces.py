"""The standard interfaces users reach for: registration on `import hdsumo`, `--version`, `python -m
hdsumo`, finite observation bounds that both env checkers accept, and PettingZoo's parallel API."""

from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from pettingzoo.test import parallel_api_test
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import hdsumo
from hdsumo.env import HighDEnv, HighDMultiEnv
from hdsumo.observation import ObservationConfig, observation_bounds


def test_import_hdsumo_registers_without_side_effects(nets) -> None:
    code = (
        "import sys, gymnasium as gym, hdsumo\n"
        "heavy = [m for m in ('libsumo', 'traci', 'torch', 'hdsumo.env') if m in sys.modules]\n"
        "assert not heavy, heavy\n"
        "assert {'hdsumo/HighD-v0', 'hdsumo/HighDMulti-v0'} <= set(gym.registry)\n"
        f"env = gym.make('hdsumo/HighD-v0', scenarios=('track_07',), scenario_root={str(nets)!r})\n"
        "obs, info = env.reset(seed=0)\n"
        "assert env.observation_space.contains(obs)\n"
        "env.close()\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr


def test_version_and_python_dash_m() -> None:
    def run(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "hdsumo", *args], capture_output=True, text=True)

    proc = run("--version")
    assert proc.returncode == 0 and proc.stdout.strip() == f"hdsumo {hdsumo.__version__}", proc.stderr
    proc = run("replay", "--help")
    assert proc.returncode == 0 and "Usage: hdsumo replay" in proc.stdout


def test_bounds_are_finite_and_follow_the_sensing_range() -> None:
    low, high = observation_bounds(ObservationConfig(sensing_range=60.0))
    assert np.all(np.isfinite(low)) and np.all(np.isfinite(high)) and np.all(low < high)
    assert high[7] == 60.0 and low[7] == -60.0  # the first neighbour's gap


@pytest.mark.parametrize("action_type", ["continuous", "discrete"])
def test_both_checkers_pass_without_warnings(nets, action_type: str) -> None:
    env = HighDEnv(scenarios=("track_07",), scenario_root=str(nets), action_type=action_type)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            gym_check_env(env, skip_render_check=True)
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


def test_multi_env_passes_pettingzoo_parallel_api_test(nets) -> None:
    env = HighDMultiEnv(scenarios=("track_07",), scenario_root=str(nets), num_egos=2)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # its warnings flag API slips (dead agents given rewards ...)
            parallel_api_test(env, num_cycles=1000)
    finally:
        env.close()
