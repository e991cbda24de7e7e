"""A Stable-Baselines3 vector environment for small machines: one environment in the calling process.

:class:`SumoVecEnv` steps environment 0 in this process and the others in worker processes (one libsumo
each), all at once: the actions go out to the workers first, then environment 0 steps here while they step
theirs, then their results are collected. With n environments it occupies n processes, not n + 1 with the
learner idle between steps.

Commands and answers travel through shared memory (:class:`_Channel`): the receiver of a message spins on a
shared counter for a few milliseconds before it sleeps on a pipe (when the environments fit on the CPUs
this process may use). Measured on this project's 2-vCPU machine (``benchmarks/README.md``): a process
that sleeps between 1-ms steps comes back slow (its step took 1.45 ms instead of 1.0 ms), which kept SB3's
``SubprocVecEnv`` over two workers below one process; a receiver that polls its pipe instead spins through
system calls, which slowed the other process's step by 15-40 %; spinning on memory costs the other process
nothing. A step's action and observation skip pickling (shared arrays, :class:`Link`).

Same semantics as SB3's vector environments: auto-reset on done, ``info["terminal_observation"]`` and
``info["TimeLimit.truncated"]``, seeds and options applied at the next :meth:`reset`. An exception in a
worker's environment is raised here as a :class:`RuntimeError` that names it. Because environment 0 lives
in this process, this process must not start another libsumo simulation while the vector environment is
open (:class:`hdsumo.sim.simulation.SumoSimulation` raises if it does).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import pickle
import time
from collections.abc import Callable, Sequence
from multiprocessing.connection import Connection
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.env_util import is_wrapped
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.base_vec_env import (
    CloudpickleWrapper,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)

SPIN_SECONDS = 0.005  # [s] a receiver spins this long for its next message before it sleeps
CHANNEL_BYTES = 1 << 16  # shared buffer of one direction; a larger message goes through the pipe
LOCK_TIMEOUT_S = 10.0  # [s] the channel's lock is held for microseconds; longer means its holder died
SLOT_BYTES = 1 << 14  # shared array of a step's action, and of its observation


class _Channel:
    """One direction of the link between this process and a worker: a message in shared memory, announced
    by a shared counter, so that a receiver spinning on the counter gets it without a system call.

    A receiver that has spun ``spin_s`` without news marks itself asleep and blocks on the pipe; the sender
    then rings it with an empty message. The counter and the mark change under one lock, so that a message
    cannot slip in between the receiver's last look and its sleep, and the receiver takes the lock once
    before it reads a message, so that it sees the message's bytes on any CPU's memory order. A message
    larger than the buffer travels through the pipe itself (it also wakes a sleeper). One message is in
    flight at a time: the link is request and answer, and a sender writes again only after it has had the
    answer to its last message (which is also why a waking receiver may clear its mark without the lock).

    Args:
        ctx: the multiprocessing context the worker is started with (the shared objects go to it).
    """

    _SEQ, _SIZE, _ASLEEP = 0, 1, 2  # slots of the shared header

    def __init__(self, ctx: Any) -> None:
        self._buf = ctx.RawArray("B", CHANNEL_BYTES)
        self._head = ctx.RawArray("q", 3)
        self._lock = ctx.Lock()
        self._seen = 0  # messages taken by the receiver (each side counts only its own direction)

    def send(self, conn: Connection, obj: Any) -> None:
        data = pickle.dumps(obj, pickle.HIGHEST_PROTOCOL)  # not ForkingPickler: 10 µs more a message
        big = len(data) > CHANNEL_BYTES
        if not big:
            memoryview(self._buf).cast("B")[: len(data)] = data
        head = self._head
        self._acquire()
        try:
            head[self._SIZE] = -1 if big else len(data)
            head[self._SEQ] += 1
            asleep = head[self._ASLEEP]
        finally:
            self._lock.release()
        if big:
            conn.send_bytes(data)
        elif asleep:
            conn.send_bytes(b"")

    def _acquire(self) -> None:
        # A process killed while it held the lock (a microsecond's window) must not hang the other one.
        if not self._lock.acquire(timeout=LOCK_TIMEOUT_S):
            raise EOFError("the other process died holding the channel's lock")

    def recv(self, conn: Connection, spin_s: float) -> Any:
        """The next message; raises EOFError (or OSError) if the other process is gone."""
        head, seen = self._head, self._seen
        deadline = time.perf_counter() + spin_s
        while head[self._SEQ] == seen and time.perf_counter() < deadline:
            pass
        payload = b""
        while head[self._SEQ] == seen:  # nothing yet: sleep on the pipe until rung
            self._acquire()
            try:
                asleep = head[self._SEQ] == seen
                head[self._ASLEEP] = int(asleep)
            finally:
                self._lock.release()
            if asleep:
                payload = conn.recv_bytes()  # the bell (empty) or a large message itself
                head[self._ASLEEP] = 0  # the sender reads it only after our answer (see above)
                if payload:
                    break
        self._seen = seen + 1
        self._acquire()  # pairs with the sender's release: its buffer and size are visible past this point
        try:
            size = head[self._SIZE]
        finally:
            self._lock.release()
        if size >= 0:
            return pickle.loads(memoryview(self._buf).cast("B")[:size])
        while not payload:  # a large message is the pipe's next non-empty one (skip a stray bell)
            payload = conn.recv_bytes()
        return pickle.loads(payload)


class Link:
    """Both directions between this process and one worker, over one pipe (see :class:`_Channel`), and two
    shared arrays for a step's action and observation.

    A step's arrays skip pickling: an ndarray took 20-40 µs to pickle between two SUMO steps (cold caches),
    five times the rest of the message. Each side views the slots through the spaces of its own environment
    (the same in a vector env); a space without a fixed-size array, or too large, goes in the message.
    """

    def __init__(self, ctx: Any) -> None:
        self.here, self.there = ctx.Pipe()
        self.down, self.up = _Channel(ctx), _Channel(ctx)  # to the worker, from the worker
        self._slots = ctx.RawArray("B", 2 * SLOT_BYTES)
        self.action: np.ndarray | None = None
        self.obs: np.ndarray | None = None

    def view(self, action_space: gym.Space, observation_space: gym.Space) -> None:
        """Set :attr:`action` and :attr:`obs`, this process's views of the slots (None: not shareable)."""
        mem = memoryview(self._slots).cast("B")
        self.action = _slot(mem[:SLOT_BYTES], action_space)
        self.obs = _slot(mem[SLOT_BYTES:], observation_space)

    @staticmethod
    def put(slot: np.ndarray | None, value: Any) -> Any:
        """Write ``value`` into ``slot`` and return None for the message if it is an array of the slot's
        shape and dtype; else return ``value`` itself (sent as it is, to meet the same checks as ever)."""
        if (
            slot is None
            or not isinstance(value, np.ndarray | np.generic)
            or value.shape != slot.shape
            or value.dtype != slot.dtype
        ):
            return value
        slot[...] = value
        return None

    @staticmethod
    def take(slot: np.ndarray | None, sent: Any) -> Any:
        """What :meth:`put` sent: a copy of the slot if the message carries None."""
        if sent is not None or slot is None:
            return sent
        return slot.copy() if slot.ndim else slot[()]


def _slot(mem: memoryview, space: gym.Space) -> np.ndarray | None:
    """An array of ``space``'s shape and dtype over ``mem``, if its values are fixed-size arrays that fit."""
    if isinstance(space, spaces.Discrete):
        shape, dtype = (), np.dtype(np.int64)
    elif isinstance(space, spaces.Box):
        shape, dtype = space.shape, space.dtype
    else:
        return None
    size = int(np.prod(shape)) * dtype.itemsize
    if size > len(mem):
        return None
    return np.frombuffer(mem[:size], dtype=dtype).reshape(shape)


def _usable_cores() -> int:
    """CPUs this process may run on (a container's or taskset's share, not the machine's count)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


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


def _worker(link: Link, make: CloudpickleWrapper, spin_s: float) -> None:
    link.here.close()
    conn = link.there
    env = make.var()
    link.view(env.action_space, env.observation_space)

    def step(sent: Any) -> tuple[Any, float, bool, dict, dict]:
        obs, *rest = _step(env, link.take(link.action, sent))
        return (link.put(link.obs, obs), *rest)

    commands: dict[str, Callable[[Any], Any]] = {
        "step": step,
        "reset": lambda d: _reset(env, *d),
        "get_attr": env.get_wrapper_attr,
        "set_attr": lambda d: setattr(env, *d),
        "env_method": lambda d: env.get_wrapper_attr(d[0])(*d[1], **d[2]),
        "is_wrapped": lambda w: is_wrapped(env, w),
    }
    try:
        while True:
            cmd, data = link.down.recv(conn, spin_s)
            if cmd == "close":
                break
            try:
                link.up.send(conn, ("ok", commands[cmd](data)))
            except Exception as e:  # noqa: BLE001 - reported to the parent, which raises it
                link.up.send(conn, ("error", f"{type(e).__name__}: {e}"))
    except (EOFError, OSError, KeyboardInterrupt):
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
        spin_s: how long a receiver (a worker waiting for its next command, this process for an answer)
            spins before it sleeps [s]; default :data:`SPIN_SECONDS` when every environment has a core of
            its own, else 0.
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
            spin_s = SPIN_SECONDS if len(env_fns) <= _usable_cores() else 0.0
        # Workers first: a worker must not inherit a SUMO that this process has started.
        ctx = mp.get_context(start_method)
        self._links: list[Link] = []
        self._procs: list[Any] = []
        for fn in env_fns[1:]:
            link = Link(ctx)
            proc = ctx.Process(target=_worker, args=(link, CloudpickleWrapper(fn), spin_s), daemon=True)
            proc.start()
            link.there.close()
            self._links.append(link)
            self._procs.append(proc)
        self._spin_s = spin_s
        self.env = env_fns[0]()
        for link in self._links:
            link.view(self.env.action_space, self.env.observation_space)
        super().__init__(len(env_fns), self.env.observation_space, self.env.action_space)
        self._actions: np.ndarray | None = None
        self._closed = False

    @property
    def worker_processes(self) -> tuple[Any, ...]:
        """The worker processes (``multiprocessing`` processes) of environments 1..n-1, in order; for
        watching them (their ``pid``, ``exitcode``), not for talking to them."""
        return tuple(self._procs)

    def _send(self, i: int, cmd: str, data: Any) -> None:
        """A command to worker i (which runs environment i + 1)."""
        link = self._links[i]
        link.down.send(link.here, (cmd, data))

    def _recv(self, workers: Sequence[int]) -> list[Any]:
        """The answers of these workers, all read before any is raised."""
        answers = []
        for i in workers:
            link = self._links[i]
            try:  # they are about done: spin rather than sleep and wake
                answers.append(link.up.recv(link.here, self._spin_s))
            except (EOFError, OSError):
                answers.append(("error", "its worker process died"))
        for i, (status, payload) in zip(workers, answers, strict=True):
            if status == "error":
                raise RuntimeError(f"environment {i + 1} (worker process): {payload}")
        return [payload for _, payload in answers]

    def _ask(self, cmd: str, data: Sequence[Any], workers: Sequence[int]) -> list[Any]:
        for i, d in zip(workers, data, strict=True):
            self._send(i, cmd, d)
        return self._recv(workers)

    def _here_and_workers(self, here: Callable[[], Any]) -> list[Any]:
        """``here()`` for environment 0, then every worker's answer to the command already sent to it."""
        try:
            mine = here()
        finally:
            answers = self._recv(range(len(self._links)))  # read even if env 0 failed: links stay in step
        return [mine, *answers]

    def reset(self) -> VecEnvObs:
        for i in range(len(self._links)):
            self._send(i, "reset", (self._seeds[i + 1], self._options[i + 1]))
        results = self._here_and_workers(lambda: _reset(self.env, self._seeds[0], self._options[0]))
        self.reset_infos = [r[1] for r in results]
        self._reset_seeds()
        self._reset_options()
        return np.stack([r[0] for r in results])

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)
        for i, link in enumerate(self._links):
            self._send(i, "step", link.put(link.action, self._actions[i + 1]))

    def step_wait(self) -> VecEnvStepReturn:
        # Environment 0 steps here while the workers step theirs. Its info is fresh every step, so unlike
        # DummyVecEnv's it needs no deep copy (a tenth of a step for hdsumo's info).
        mine, *theirs = self._here_and_workers(lambda: _step(self.env, self._actions[0]))
        results = [mine] + [
            (link.take(link.obs, obs), *rest) for link, (obs, *rest) in zip(self._links, theirs, strict=True)
        ]
        obs, rewards, dones, infos, self.reset_infos = map(list, zip(*results, strict=True))
        return np.stack(obs), np.array(rewards, dtype=np.float32), np.array(dones), infos

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for i in range(len(self._links)):
            try:
                self._send(i, "close", None)
            except (OSError, EOFError):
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
