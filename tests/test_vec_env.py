"""hdsumo's vector environment: its shared-memory channel, and SumoVecEnv against lone environments."""

from __future__ import annotations

import functools
import multiprocessing as mp
import os
import signal
import time

import numpy as np
import pytest

from hdsumo.env import HighDEnv
from hdsumo.env.vec_env import CHANNEL_BYTES, SPIN_SECONDS, Link, SumoVecEnv


def _echo(link: Link, spin_s: float) -> None:
    """A worker that sends every message back until it gets None."""
    link.here.close()
    while (msg := link.down.recv(link.there, spin_s)) is not None:
        link.up.send(link.there, msg)


@pytest.mark.parametrize("spin_s", [0.0, 0.05], ids=["sleeping", "spinning"])
def test_channel_carries_small_and_large_messages(spin_s: float) -> None:
    """Messages in shared memory and, beyond its size, through the pipe, in order, whether the receiver
    spins or sleeps (a pause longer than the spin makes the worker fall asleep between messages)."""
    ctx = mp.get_context("forkserver")
    link = Link(ctx)
    proc = ctx.Process(target=_echo, args=(link, spin_s), daemon=True)
    proc.start()
    link.there.close()
    try:
        rng = np.random.default_rng(0)
        messages = [
            ("small", 1),
            rng.normal(size=3 * CHANNEL_BYTES // 8),
            {"a": [1.5] * 10},
            b"x" * CHANNEL_BYTES,
        ]
        for k, msg in enumerate(messages * 3):
            if k % 4 == 3:
                time.sleep(0.1)  # longer than any spin: the worker sleeps on the pipe and must be rung
            link.down.send(link.here, msg)
            back = link.up.recv(link.here, spin_s)
            if isinstance(msg, np.ndarray):
                np.testing.assert_array_equal(back, msg)
            else:
                assert back == msg
        link.down.send(link.here, None)
        proc.join(timeout=10)
        assert proc.exitcode == 0
    finally:
        proc.kill()


def test_a_dead_worker_is_reported(nets) -> None:
    make = functools.partial(HighDEnv, scenarios=("track_07",), scenario_root=str(nets))
    vec = SumoVecEnv([make, make])
    try:
        vec.reset()
        os.kill(vec.worker_processes[0].pid, signal.SIGKILL)
        vec.worker_processes[0].join(timeout=10)
        with pytest.raises(RuntimeError, match=r"environment 1 \(worker process\): its worker process died"):
            vec.step(np.zeros((2, 2), dtype=np.float32))
    finally:
        vec.close()


def test_actions_the_slots_do_not_fit_reach_the_env_as_sent(nets) -> None:
    """A float64 action (not the space's float32) and one of the wrong shape go in the message, so a
    worker's env meets them exactly as env 0 here does (the latter refused with the env's own error)."""
    make = functools.partial(HighDEnv, scenarios=("track_07",), scenario_root=str(nets))
    vec = SumoVecEnv([make, make])
    try:
        ego = int(vec.env_method("eligible_egos", "track_07", indices=0)[0][0])
        vec.set_options({"recording": "track_07", "ego_id": ego})
        vec.reset()
        for t in range(5):
            action = np.array([0.3, -0.1 * t])
            obs, _, _, _ = vec.step(np.stack([action, action]))
            np.testing.assert_array_equal(obs[1], obs[0])
        refused = r"environment 1 \(worker process\): ValueError: action must have shape \(2,\)"
        with pytest.raises(RuntimeError, match=refused):
            vec.step(np.zeros((2, 3)))
    finally:
        vec.close()


@pytest.mark.parametrize("spin_s", [0.0, SPIN_SECONDS], ids=["sleeping", "spinning"])
def test_sumo_vector_env_matches_separate_environments(nets, spin_s: float) -> None:
    """SumoVecEnv (env 0 here, the rest in workers) steps each env as a lone env would, and auto-resets,
    whether the receivers sleep on the pipe or spin on shared memory between messages."""
    make = functools.partial(HighDEnv, scenarios=("track_07",), scenario_root=str(nets))
    # env 0 drives straight, env 1 steers left hard (leaves the road within seconds), env 2 steers right
    actions = np.array([[0.0, 0.0], [0.2, 1.0], [-0.1, -1.0]], dtype=np.float32)
    steps = 30
    vec = SumoVecEnv([make, make, make], spin_s=spin_s)
    try:
        assert vec.get_attr("config")[2].scenarios == ("track_07",)
        vec.reset()
        bad = actions.copy()
        bad[2] = np.nan  # a worker's env refuses it: raised here, naming the env, and the pipes stay in step
        with pytest.raises(
            RuntimeError, match=r"environment 2 \(worker process\): ValueError: action must be finite"
        ):
            vec.step(bad)
        assert [len(e) > 0 for e in vec.env_method("eligible_egos", "track_07")] == [True] * 3
        vec.seed(5)
        trace = [vec.reset()]
        dones, infos = [], []
        for _ in range(steps):
            obs, _, done, info = vec.step(actions)
            trace.append(obs)
            dones.append(done)
            infos.append(info)
    finally:
        vec.close()
    dones_arr = np.array(dones)
    assert dones_arr[:, 1].any() and dones_arr[:, 2].any(), "the steering envs should have left the road"
    for i in range(3):
        env = make()
        try:
            expected = [env.reset(seed=5 + i)[0]]
            for t in range(steps):
                o, _, term, trunc, _ = env.step(actions[i])
                if term or trunc:  # the vector env shows the next episode's first observation instead
                    np.testing.assert_array_equal(infos[t][i]["terminal_observation"], o)
                    assert infos[t][i]["TimeLimit.truncated"] == (trunc and not term)
                    break
                expected.append(o)
            np.testing.assert_array_equal(np.array([tr[i] for tr in trace[: len(expected)]]), expected)
        finally:
            env.close()
