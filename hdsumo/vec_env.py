"""A Stable-Baselines3 vector environment for small machines: one environment in the calling process.

:class:`SumoVecEnv` steps environment 0 in this process and the others in worker processes (one libsumo
each), all at once: the actions go out to the workers first, then environment 0 steps here while they step
theirs, then their results are collected. With n environments it occupies n processes, not n + 1 with the
learner idle between steps, and the pipe's latency is spent while this process works.

Between steps a worker polls its pipe for a few milliseconds before it blocks (when the workers fit on the
machine's cores): a process that sleeps between 1-ms steps on a small VM comes back slow, its step taking
1.45 ms instead of 1.0 ms on this project's 2-vCPU machine, which is what kept SB3's ``SubprocVecEnv`` over
two workers below one process there (figures in ``benchmarks/README.md``).

Same semantics as SB3's vector environments: auto-reset on done, ``info["terminal_observation"]`` and
``info["TimeLimit.truncated"]``, seeds and options applied at the next :meth:`reset`. An exception in a
worker's environment is raised here as a :class:`RuntimeError` that names it. Because environment 0 lives
in this process, this process must not start another libsumo simulation while the vector environment is
open (:class:`hdsumo.simulation.SumoSimulation` raises if it does).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import time
from collections.abc import Callable, Sequence
from multiprocessing.connection import Connection
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.env_util import is_wrapped
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.base_vec_env import (
    CloudpickleWrapper,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)

SPIN_SECONDS = 0.005  # [s] a worker polls this long for its next command before it blocks


def _step(env: gym.Env, action: Any) -> tuple[Any, float, bool, dict, dict]:
    """One SB3-style step: auto-reset on done, the final observation kept in the info."""
    obs, reward, terminated, truncated, info = env.step(action)
    done = terminated or truncated
    info["TimeLimit.truncated"] = truncated and not terminated
    reset_info: dict[str, Any] = {}
    if done:
        info["terminal_observation"] = obs
        obs, reset_info = env.reset()
    return obs, float(reward), done, info, reset_info


def _reset(env: gym.Env, seed: int | None, options: dict | None) -> tuple[Any, dict]:
    return env.reset(seed=seed, **({"options": options} if options else {}))


def _worker(conn: Connection, parent: Connection, make: CloudpickleWrapper, spin_s: float) -> None:
    parent.close()
    env = make.var()
    commands: dict[str, Callable[[Any], Any]] = {
        "step": lambda a: _step(env, a),
        "reset": lambda d: _reset(env, *d),
        "get_attr": env.get_wrapper_attr,
        "set_attr": lambda d: setattr(env, *d),
        "env_method": lambda d: env.get_wrapper_attr(d[0])(*d[1], **d[2]),
        "is_wrapped": lambda w: is_wrapped(env, w),
    }
    try:
        while True:
            deadline = time.perf_counter() + spin_s
            while spin_s and not conn.poll(0) and time.perf_counter() < deadline:
                pass
            cmd, data = conn.recv()
            if cmd == "close":
                break
            try:
                conn.send(("ok", commands[cmd](data)))
            except Exception as e:  # noqa: BLE001 - reported to the parent, which raises it
                conn.send(("error", f"{type(e).__name__}: {e}"))
    except (EOFError, KeyboardInterrupt):
        pass
    finally:
        env.close()
        conn.close()


class SumoVecEnv(VecEnv):
    """Environment 0 in this process, environments 1..n-1 in worker processes, stepped concurrently.

    Args:
        env_fns: functions that build the environments (picklable for the workers).
        start_method: multiprocessing start method of the workers (``forkserver`` keeps the parent's
            libsumo, torch threads and open files out of them).
        spin_s: how long a worker polls for its next command before blocking [s]; default
            :data:`SPIN_SECONDS` when every environment has a core of its own, else 0.
    """

    def __init__(
        self,
        env_fns: Sequence[Callable[[], gym.Env]],
        start_method: str = "forkserver",
        spin_s: float | None = None,
    ) -> None:
        if not env_fns:
            raise ValueError("SumoVecEnv needs at least one environment function")
        if spin_s is None:
            spin_s = SPIN_SECONDS if len(env_fns) <= (os.cpu_count() or 1) else 0.0
        # Workers first: a worker must not inherit a SUMO that this process has started.
        ctx = mp.get_context(start_method)
        self._conns: list[Connection] = []
        self._procs: list[Any] = []
        for fn in env_fns[1:]:
            here, there = ctx.Pipe()
            proc = ctx.Process(
                target=_worker, args=(there, here, CloudpickleWrapper(fn), spin_s), daemon=True
            )
            proc.start()
            there.close()
            self._conns.append(here)
            self._procs.append(proc)
        self._spin_s = spin_s
        self.env = env_fns[0]()
        super().__init__(len(env_fns), self.env.observation_space, self.env.action_space)
        self._actions: np.ndarray | None = None
        self._closed = False

    def _recv(self, workers: Sequence[int]) -> list[Any]:
        """The answers of these workers (worker i runs environment i + 1), all read before any is raised."""
        answers = []
        for i in workers:
            deadline = time.perf_counter() + self._spin_s  # they are about done: do not sleep and wake
            while self._spin_s and not self._conns[i].poll(0) and time.perf_counter() < deadline:
                pass
            try:
                answers.append(self._conns[i].recv())
            except EOFError:
                answers.append(("error", "its worker process died"))
        for i, (status, payload) in zip(workers, answers, strict=True):
            if status == "error":
                raise RuntimeError(f"environment {i + 1} (worker process): {payload}")
        return [payload for _, payload in answers]

    def _ask(self, cmd: str, data: Sequence[Any], workers: Sequence[int]) -> list[Any]:
        for i, d in zip(workers, data, strict=True):
            self._conns[i].send((cmd, d))
        return self._recv(workers)

    def _here_and_workers(self, here: Callable[[], Any]) -> list[Any]:
        """``here()`` for environment 0, then every worker's answer to the command already sent to it."""
        try:
            mine = here()
        finally:
            answers = self._recv(range(len(self._conns)))  # read even if env 0 failed: pipes stay in step
        return [mine, *answers]

    def reset(self) -> VecEnvObs:
        for i, conn in enumerate(self._conns):
            conn.send(("reset", (self._seeds[i + 1], self._options[i + 1])))
        results = self._here_and_workers(lambda: _reset(self.env, self._seeds[0], self._options[0]))
        self.reset_infos = [r[1] for r in results]
        self._reset_seeds()
        self._reset_options()
        return np.stack([r[0] for r in results])

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)
        for i, conn in enumerate(self._conns):
            conn.send(("step", self._actions[i + 1]))

    def step_wait(self) -> VecEnvStepReturn:
        # Environment 0 steps here while the workers step theirs. Its info is fresh every step, so unlike
        # DummyVecEnv's it needs no deep copy (a tenth of a step for hdsumo's info).
        results = self._here_and_workers(lambda: _step(self.env, self._actions[0]))
        obs, rewards, dones, infos, self.reset_infos = map(list, zip(*results, strict=True))
        return np.stack(obs), np.array(rewards, dtype=np.float32), np.array(dones), infos

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for conn in self._conns:
            try:
                conn.send(("close", None))
            except (BrokenPipeError, OSError):
                pass  # already gone (Ctrl-C reaches the workers too)
        for proc in self._procs:
            proc.join(timeout=10)
        self.env.close()

    def _split(self, indices: VecEnvIndices) -> tuple[bool, list[int]]:
        """Whether environment 0 is among ``indices``, and the workers of the others."""
        chosen = list(self._get_indices(indices))
        return 0 in chosen, [i - 1 for i in chosen if i > 0]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        local, workers = self._split(indices)
        here = [self.env.get_wrapper_attr(attr_name)] if local else []
        return here + self._ask("get_attr", [attr_name] * len(workers), workers)

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        local, workers = self._split(indices)
        if local:
            setattr(self.env, attr_name, value)
        self._ask("set_attr", [(attr_name, value)] * len(workers), workers)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        local, workers = self._split(indices)
        here = [self.env.get_wrapper_attr(method_name)(*method_args, **method_kwargs)] if local else []
        data = [(method_name, method_args, method_kwargs)] * len(workers)
        return here + self._ask("env_method", data, workers)

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        local, workers = self._split(indices)
        here = [is_wrapped(self.env, wrapper_class)] if local else []
        return here + self._ask("is_wrapped", [wrapper_class] * len(workers), workers)

    def has_attr(self, attr_name: str) -> bool:
        try:
            self.env.get_wrapper_attr(attr_name)
        except AttributeError:
            return False
        return True

    def get_images(self) -> Sequence[np.ndarray | None]:
        return []
