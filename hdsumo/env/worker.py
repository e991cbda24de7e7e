"""An environment whose simulation runs in a worker process: what a second environment in a process becomes.

libsumo holds one simulation per process. When an environment resets while another simulation of this
process holds libsumo (SB3's default ``DummyVecEnv``, PettingZoo's ``parallel_seed_test``, Gymnasium's
``check_environments_match``), it builds the same environment in a worker process of its own, with its own
libsumo, and forwards its calls there: the same episodes, bit for bit, at close to libsumo's speed
(``benchmarks/bench_envs_in_one_process.py``: several times faster than a TraCI connection would be).

The worker starts with ``forkserver`` (a fresh interpreter, never a fork of a process holding libsumo) and
ends with the environment's :meth:`close`, or with its parent.
"""

from __future__ import annotations

import multiprocessing as mp
from multiprocessing.connection import Connection
from typing import Any

SECOND_SIMULATION = (
    "a libsumo simulation is already running in this process, so this environment runs its simulation in "
    "a worker process of its own (each step crosses a pipe). For speed, run one environment per process: "
    "SB3's SubprocVecEnv, hdsumo.env.vec_env.SumoVecEnv or worker processes."
)


def _serve(conn: Connection, cls: type, args: tuple, kwargs: dict) -> None:
    """The worker: build the environment, then answer ``(method, args, kwargs)`` requests until closed."""
    env = cls(*args, **kwargs)
    try:
        while True:
            try:
                request = conn.recv()
            except EOFError:  # the parent is gone
                return
            name, call_args, call_kwargs = request
            try:
                value = getattr(env, name)
                reply = ("ok", value(*call_args, **call_kwargs) if callable(value) else value)
            except Exception as err:  # noqa: BLE001 - raised again in the caller, as it would be here
                reply = ("error", err)
            conn.send(reply)
            if name == "close":
                return
    finally:
        env.close()


class EnvWorker:
    """The environment ``cls(*args, **kwargs)`` in a worker process; :meth:`call` runs one of its methods
    (or reads an attribute) there and returns what it returned, raising what it raised."""

    def __init__(self, cls: type, args: tuple, kwargs: dict) -> None:
        ctx = mp.get_context("forkserver")
        self._conn, child = ctx.Pipe()
        self._process = ctx.Process(target=_serve, args=(child, cls, args, kwargs), daemon=True)
        self._process.start()
        child.close()

    def call(self, name: str, *args: Any, **kwargs: Any) -> Any:
        try:
            self._conn.send((name, args, kwargs))
            status, value = self._conn.recv()
        except (EOFError, BrokenPipeError, ConnectionResetError) as err:
            code = self._process.exitcode
            raise RuntimeError(f"the environment's worker process has died (exit code {code})") from err
        if status == "error":
            raise value
        return value

    def close(self) -> None:
        if self._process.is_alive():
            try:
                self.call("close")
            except (RuntimeError, OSError):
                pass
        self._conn.close()
        self._process.join(timeout=10)
        if self._process.is_alive():
            self._process.kill()
