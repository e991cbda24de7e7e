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
from stable_baselines3.common.env_util import is_wrapped
from stable_baselines3.common.vec_env import SubprocVecEnv, VecEnv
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
        self.env = env_fns[0]()
        super().__init__(len(env_fns), self.env.observation_space, self.env.action_space)
        self._actions: np.ndarray | None = None

    def reset(self) -> VecEnvObs:
        options = {"options": self._options[0]} if self._options[0] else {}
        obs, info = self.env.reset(seed=self._seeds[0], **options)
        if self.remote is None:
            self.reset_infos = [info]
            self._reset_seeds()
            self._reset_options()
            return np.asarray(obs)[None]
        self.remote._seeds, self.remote._options = self._seeds[1:], self._options[1:]
        r_obs = self.remote.reset()
        self.reset_infos = [info, *self.remote.reset_infos]
        self._reset_seeds()
        self._reset_options()
        return np.concatenate([np.asarray(obs)[None], r_obs])

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)
        if self.remote is not None:
            self.remote.step_async(self._actions[1:])

    def step_wait(self) -> VecEnvStepReturn:
        # Environment 0 steps here while the workers step theirs. Its info is fresh every step, so unlike
        # DummyVecEnv's it needs no deep copy (a tenth of a step for hdsumo's info).
        obs, reward, terminated, truncated, info = self.env.step(self._actions[0])
        done = terminated or truncated
        info["TimeLimit.truncated"] = truncated and not terminated
        reset_info: dict[str, Any] = {}
        if done:
            info["terminal_observation"] = obs
            obs, reset_info = self.env.reset()
        local = (np.asarray(obs)[None], np.array([reward], dtype=np.float32), np.array([done]), [info])
        if self.remote is None:
            self.reset_infos = [reset_info]
            return local
        r_obs, r_rewards, r_dones, r_infos = self.remote.step_wait()
        self.reset_infos = [reset_info, *self.remote.reset_infos]
        return (
            np.concatenate([local[0], r_obs]),
            np.concatenate([local[1], r_rewards]),
            np.concatenate([local[2], r_dones]),
            [info, *r_infos],
        )

    def close(self) -> None:
        self.env.close()
        if self.remote is not None:
            self.remote.close()

    def _gather(self, local: Callable[[], Any], method: str, indices: VecEnvIndices, *args: Any) -> list[Any]:
        """``local()`` for environment 0 and the workers' ``method(*args, indices=...)`` for the others."""
        chosen = list(self._get_indices(indices))
        out = [local()] if 0 in chosen else []
        workers = [i - 1 for i in chosen if i > 0]
        if workers:
            out += getattr(self.remote, method)(*args, indices=workers) or []
        return out

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return self._gather(lambda: self.env.get_wrapper_attr(attr_name), "get_attr", indices, attr_name)

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        self._gather(lambda: setattr(self.env, attr_name, value), "set_attr", indices, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        chosen = list(self._get_indices(indices))
        out = [self.env.get_wrapper_attr(method_name)(*method_args, **method_kwargs)] if 0 in chosen else []
        workers = [i - 1 for i in chosen if i > 0]
        if workers:
            out += self.remote.env_method(method_name, *method_args, indices=workers, **method_kwargs)
        return out

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return self._gather(
            lambda: is_wrapped(self.env, wrapper_class), "env_is_wrapped", indices, wrapper_class
        )

    def has_attr(self, attr_name: str) -> bool:
        try:
            self.env.get_wrapper_attr(attr_name)
        except AttributeError:
            return False
        return True

    def get_images(self) -> Sequence[np.ndarray | None]:
        return []
