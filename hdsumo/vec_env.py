"""A Stable-Baselines3 vector environment that steps one environment in the calling process.

:class:`SumoVecEnv` steps environment 0 in this process and the others in ``SubprocVecEnv`` worker
processes (one libsumo each), all at once: the actions go out to the workers first, then environment 0
steps here while they step theirs, then their results are collected. With n environments it occupies n
processes, not n + 1 with the learner idle between steps, and the pipe's wake-up latency (about 0.1-0.2 ms
a round trip on a small VM, as long as a fifth of an environment step) is spent while this process works.
On a 2-core machine that is what lets two environments step nearly twice as fast as one; SB3's
``SubprocVecEnv`` over two workers does not beat one process there (``benchmarks/bench_replay.py``).

Same semantics as SB3's vector environments: auto-reset on done, ``info["terminal_observation"]`` and
``info["TimeLimit.truncated"]``, seeds and options applied at the next :meth:`reset`. Because environment 0
lives in this process, this process must not start another libsumo simulation while the vector environment
is open (:class:`hdsumo.simulation.SumoSimulation` raises if it does).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvObs, VecEnvStepReturn


class SumoVecEnv(VecEnv):
    """Environment 0 in this process, environments 1..n-1 in worker processes, stepped concurrently.

    Args:
        env_fns: functions that build the environments (picklable for the workers).
        start_method: multiprocessing start method of the workers (``forkserver`` keeps the parent's
            libsumo, torch threads and open files out of them).
    """

    def __init__(self, env_fns: Sequence[Callable[[], gym.Env]], start_method: str = "forkserver") -> None:
        if not env_fns:
            raise ValueError("SumoVecEnv needs at least one environment function")
        # Workers first: forking after this process has started SUMO would copy it into them.
        self.remote = (
            SubprocVecEnv(list(env_fns[1:]), start_method=start_method) if len(env_fns) > 1 else None
        )
        self.local = DummyVecEnv([env_fns[0]])
        super().__init__(len(env_fns), self.local.observation_space, self.local.action_space)

    def _parts(self, indices: VecEnvIndices) -> tuple[list[int], list[int]]:
        """Split vector indices into the local one ([0] or []) and worker indices (0-based in the workers)."""
        chosen = list(self._get_indices(indices))
        return [0] if 0 in chosen else [], [i - 1 for i in chosen if i > 0]

    def reset(self) -> VecEnvObs:
        self.local._seeds, self.local._options = self._seeds[:1], self._options[:1]
        obs = [self.local.reset()]
        infos = list(self.local.reset_infos)
        if self.remote is not None:
            self.remote._seeds, self.remote._options = self._seeds[1:], self._options[1:]
            obs.append(self.remote.reset())
            infos += list(self.remote.reset_infos)
        self.reset_infos = infos
        self._reset_seeds()
        self._reset_options()
        return np.concatenate(obs)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)
        if self.remote is not None:
            self.remote.step_async(self._actions[1:])

    def step_wait(self) -> VecEnvStepReturn:
        self.local.step_async(self._actions[:1])
        obs, rewards, dones, infos = self.local.step_wait()  # the workers step theirs meanwhile
        self.reset_infos = list(self.local.reset_infos)
        if self.remote is None:
            return obs, rewards, dones, infos
        r_obs, r_rewards, r_dones, r_infos = self.remote.step_wait()
        self.reset_infos += list(self.remote.reset_infos)
        return (
            np.concatenate([obs, r_obs]),
            np.concatenate([rewards, r_rewards]),
            np.concatenate([dones, r_dones]),
            [*infos, *r_infos],
        )

    def close(self) -> None:
        self.local.close()
        if self.remote is not None:
            self.remote.close()

    def _gather(self, method: str, indices: VecEnvIndices, *args: Any, **kwargs: Any) -> list[Any]:
        local, remote = self._parts(indices)
        out: list[Any] = []
        for part, chosen in ((self.local, local), (self.remote, remote)):
            if chosen:
                out += getattr(part, method)(*args, indices=chosen, **kwargs) or []
        return out

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return self._gather("get_attr", indices, attr_name)

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        self._gather("set_attr", indices, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        return self._gather("env_method", indices, method_name, *method_args, **method_kwargs)

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return self._gather("env_is_wrapped", indices, wrapper_class)

    def has_attr(self, attr_name: str) -> bool:
        return self.local.has_attr(attr_name)

    def get_images(self) -> Sequence[np.ndarray | None]:
        return []
