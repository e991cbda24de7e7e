"""Where work items run: in this process, on a local process pool (one libsumo per worker process, started
with ``forkserver``), or on a Ray cluster.

A :data:`Mapper` is ``map(fn, items)`` yielding ``fn(item)`` as each finishes. The local pool sends each
worker more of the recording it has loaded (an item's ``recording`` attribute, :func:`next_recording`), and
yields :class:`Tick` progress reports between results. On Ray nothing but this process needs the data:
files go to the cluster once, through Ray's object store (:func:`ship`), each node writes them into its own
cache (:func:`materialise`), and a task lost with its worker or node is run again (:data:`RAY_RETRIES`).
"""

from __future__ import annotations

import hashlib
import importlib
import ipaddress
import json
import os
import queue
import shutil
import socket
import sys
from collections.abc import Callable, Collection, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from hdsumo.common.errors import EvaluationError

BACKENDS = ("local", "ray")

Mapper = Callable[[Callable, list], Iterator]
"""``map(fn, items)`` yielding ``fn(item)`` results as they finish (in any order)."""


def map_inline(fn: Callable, items: list) -> Iterator:
    """The :data:`Mapper` of one worker: this process, in order."""
    for item in items:
        yield fn(item)


@dataclass(frozen=True)
class Tick:
    """Episodes finished in a worker, reported before its task ends (progress only)."""

    episodes: int


class _Progress:
    """Where a work item reports a finished episode: a pool worker's queue to the parent, or a callback
    when items run in the caller's process."""

    def __init__(self) -> None:
        self.ticks: Any = None  # a pool worker's progress queue to the parent
        self.on_episode: Callable[[], None] | None = None

    def tick(self) -> bool:
        """Report one finished episode to whoever shows progress; whether anyone listens."""
        if self.ticks is not None:
            self.ticks.put(1)
        elif self.on_episode is not None:
            self.on_episode()
        else:
            return False
        return True


PROGRESS = _Progress()
"""This process's progress channel (a pool worker's is set by its initializer)."""


def prepare_worker(modules: Iterable[str], sys_path: Iterable[str]) -> None:
    """Make the parent's classes (policies, trainers) importable and registered (they may live outside
    hdsumo, e.g. in tests): workers start from a fresh interpreter under forkserver and Ray.

    ``modules`` are :func:`hdsumo.agents.registry.registered_here` of the parent: modules it had already
    imported itself, never names read from a file."""
    for p in sys_path:
        if p not in sys.path:
            sys.path.append(p)
    for m in modules:
        importlib.import_module(m)


# ------------------------------------------------------------------------------------------ local pool


def _init_pool_worker(ticks: Any) -> None:
    # One thread per worker: a policy acts on one observation at a time, and W workers share W cores
    # (Ray sets the same for tasks of one CPU). Set before torch is first imported in this process.
    os.environ["OMP_NUM_THREADS"] = "1"
    os.environ["MKL_NUM_THREADS"] = "1"
    if "torch" in sys.modules:  # imported already: the forkserver preloads the caller's __main__ module,
        # and a script that imports hdsumo.agents before evaluating brings torch with it; two threads
        # per worker on two cores then spin against each other (a 50x slower policy)
        sys.modules["torch"].set_num_threads(1)
    PROGRESS.ticks = ticks


def _drain(ticks: Any) -> int:
    n = 0
    while True:
        try:
            n += ticks.get_nowait()
        except queue.Empty:
            return n


def _affinity(item: Any) -> str:
    """The recording a work item reads, '' when it names none."""
    return str(getattr(item, "recording", ""))


def next_recording(
    todo: dict[str, list], after: str | None, busy: set[str], loaded: Collection[str] = ()
) -> str | None:
    """Which recording's work a worker that just finished ``after`` takes next: more of the same (it has
    the recording loaded), else one it has loaded before that no other worker is on, else the recording
    with the most work left that no other worker is on (loading a recording costs a worker about half a
    second), else the one with the most work left."""
    if not todo:
        return None
    if after in todo:
        return after
    free = [k for k in todo if k not in busy]
    known = [k for k in free if k in loaded]
    return max(known or free or list(todo), key=lambda k: len(todo[k]))


@contextmanager
def local_pool(workers: int) -> Iterator[Mapper]:
    """A :data:`Mapper` on ``workers`` processes, each running torch on one thread."""
    # forkserver: a fresh interpreter per worker, never a fork of a process that may hold libsumo.
    ctx = get_context("forkserver")
    ticks = ctx.Queue()
    with ProcessPoolExecutor(
        max_workers=workers, mp_context=ctx, initializer=_init_pool_worker, initargs=(ticks,)
    ) as pool:
        loaded: dict[int | None, set[str]] = {}  # worker process -> recordings it has worked on

        def map_(fn: Callable, items: list) -> Iterator:
            # At most one task per worker in flight, so that the worker that finished a task is the one
            # that takes the next: it gets another of the same recording while there is one (see
            # next_recording).
            todo: dict[str, list] = {}
            for item in items:
                todo.setdefault(_affinity(item), []).append(item)
            running: dict[Any, str] = {}

            def submit(after: str | None, worker: int | None = None) -> None:
                key = next_recording(todo, after, set(running.values()), loaded.get(worker, ()))
                if key is not None:
                    running[pool.submit(fn, todo[key].pop(0))] = key
                    if not todo[key]:
                        del todo[key]

            for _ in range(workers):
                submit(None)
            try:
                while running:
                    done, _ = wait(running, timeout=0.25, return_when=FIRST_COMPLETED)
                    n = _drain(ticks)
                    if n:
                        yield Tick(n)
                    for f in done:
                        key = running.pop(f)
                        result = f.result()
                        worker = getattr(result, "worker", None)  # tasks and preparations say it
                        loaded.setdefault(worker, set()).add(key)
                        submit(key, worker)
                        yield result
            except BrokenProcessPool:
                raise EvaluationError(
                    "a worker process died (finished episodes are saved: rerun the same command to resume)"
                ) from None
            finally:
                for f in running:
                    f.cancel()

        yield map_


# ------------------------------------------------------------------------------------------ inputs on Ray

INPUTS_CACHE = "ray-inputs"
"""Folder of the node-local cache (under :func:`hdsumo.common.paths.cache_root`) of files shipped through
Ray."""


@dataclass(frozen=True)
class Files:
    """A folder's files in Ray's object store, for workers that cannot see the driver's disk: one object
    (name -> bytes) per content, written by each node once into its cache (:func:`materialise`)."""

    key: str  # sha256 of the folder's name and its files' sha256: the cache folder's name
    name: str  # the folder's name (a recording, a policy label)
    files: dict[str, str] = field(hash=False, compare=False)  # file name -> sha256 (see fingerprint)
    ref: Any = field(hash=False, compare=False, repr=False)  # ray.ObjectRef of {file name: bytes}


def files_key(name: str, files: dict[str, str]) -> str:
    """The cache folder's name of a shipped folder: a digest of its name and its files' sha256."""
    return hashlib.sha256(json.dumps([name, sorted(files.items())]).encode()).hexdigest()


def ship(ray: Any, folder: Path, files: dict[str, str]) -> Files:
    """Put a folder's fingerprinted files into the object store (read once, here, where they are)."""
    blobs = {}
    for name, digest in files.items():
        blobs[name] = (folder / name).read_bytes()
        if hashlib.sha256(blobs[name]).hexdigest() != digest:
            raise EvaluationError(f"{folder / name} changed while the evaluation started; run it again")
    return Files(files_key(folder.name, files), folder.name, dict(files), ray.put(blobs))


def materialise(shipped: Files) -> Path:
    """The shipped folder in this node's cache: written on first use (into a temporary folder renamed into
    place, so that a folder there is complete), found there by later tasks of any worker of the node."""
    from hdsumo.common.paths import cache_root, file_inside

    base = cache_root() / INPUTS_CACHE / shipped.key
    if not base.is_dir():
        import ray

        blobs: dict[str, bytes] = ray.get(shipped.ref)
        tmp = base.with_name(f".{shipped.key}.{os.getpid()}.tmp")
        shutil.rmtree(tmp, ignore_errors=True)
        (tmp / shipped.name).mkdir(parents=True)
        for name, blob in blobs.items():
            if hashlib.sha256(blob).hexdigest() != shipped.files.get(name):  # the key promises these bytes
                raise EvaluationError(f"{shipped.name}/{name}: the shipped bytes differ from their sha256")
            path = file_inside(tmp / shipped.name, name, shipped.name, EvaluationError)
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(blob)
        try:
            tmp.rename(base)
        except OSError:  # another worker of this node was first; its copy holds the same bytes
            shutil.rmtree(tmp, ignore_errors=True)
    return base / shipped.name


# ------------------------------------------------------------------------------------------ Ray

RAY_CONNECT_TIMEOUT_S = 5.0
"""How long ``--ray-address`` may take to accept a connection (Ray itself retries for minutes)."""


def start_local_ray(ray: Any, workers: int) -> None:
    """A Ray of this machine only, every server of it on 127.0.0.1.

    Ray binds its gRPC servers to the node's IP, which it looks up on the network unless it believes
    clusters are off (``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0``: the loopback address), and maps a
    ``_node_ip_address`` of 127.0.0.1 to that IP too. The setting is read at import, so it is switched for
    the start only; if Ray took another address all the same, it is shut down.
    """
    constants = importlib.import_module("ray._private.ray_constants")
    cluster = constants.ENABLE_RAY_CLUSTER
    constants.ENABLE_RAY_CLUSTER = False
    try:
        ray.init(
            address="local",  # a new Ray of its own, never one that happens to run here already
            num_cpus=workers,
            include_dashboard=False,
            log_to_driver=False,
            _node_ip_address="127.0.0.1",
        )
    finally:
        constants.ENABLE_RAY_CLUSTER = cluster
    ip = ray.util.get_node_ip_address()
    if not ipaddress.ip_address(ip).is_loopback:
        ray.shutdown()
        raise EvaluationError(f"the local Ray started on {ip}, not on 127.0.0.1 only: refusing to use it")


def _check_reachable(address: str) -> None:
    """Refuse a Ray address that does not accept a TCP connection within :data:`RAY_CONNECT_TIMEOUT_S`."""
    if address == "auto":  # Ray's own lookup of a cluster running here: fails fast by itself
        return
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not port.isdigit():
        raise EvaluationError(f"--ray-address {address!r}: expected HOST:PORT, ray://HOST:PORT or auto")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=RAY_CONNECT_TIMEOUT_S).close()
    except OSError as err:
        raise EvaluationError(f"--ray-address {address}: no Ray cluster answers there ({err})") from None


RAY_RETRIES = 3
"""How often a Ray task lost with its worker process or node is run again before the evaluation fails."""


def _work_keys(item: Any) -> str:
    """What a work item stands for (its episode keys, its recording), for an error message."""
    if callable(getattr(item, "describe", None)):  # the evaluation's tasks and preparations, dataset jobs
        return item.describe()
    return repr(item)


class RayMapper:
    """Runs work items as Ray tasks of one CPU and yields their results as they finish.

    A task whose worker process or node was lost (a system failure, not an exception of its own) is
    submitted again, up to :data:`RAY_RETRIES` times, here rather than by Ray's ``max_retries``, so that
    retries are counted (``on_retry``) and a task that failed every time is named by its episodes. A
    retried task cannot duplicate episodes: its rows come back once, with the one result that is read.
    """

    def __init__(self, ray: Any) -> None:
        self.ray = ray
        self.shipped: dict[str, Files] = {}  # by key: each content goes to the object store once
        self.retried = 0
        self.on_retry: Callable[[str], None] | None = None
        ex = ray.exceptions
        self.system_failures = (ex.WorkerCrashedError, ex.NodeDiedError, ex.LocalRayletDiedError,
                                ex.ObjectLostError, ex.OutOfMemoryError)  # fmt: skip

    def ship(self, folder: Path, files: dict[str, str]) -> Files:
        key = files_key(folder.name, files)
        if key not in self.shipped:
            self.shipped[key] = ship(self.ray, folder, files)
        return self.shipped[key]

    def __call__(self, fn: Callable, items: list) -> Iterator:
        ray = self.ray
        remote = ray.remote(num_cpus=1, max_retries=0)(fn)
        pending = {remote.remote(item): (item, 0) for item in items}
        lost: list[str] = []
        try:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    item, tries = pending.pop(ref)
                    try:
                        result = ray.get(ref)
                    except self.system_failures as e:
                        why = type(e).__name__
                        if tries < RAY_RETRIES:
                            self.retried += 1
                            if self.on_retry is not None:
                                self.on_retry(
                                    f"{_work_keys(item)} lost ({why}): retry {tries + 1}/{RAY_RETRIES}"
                                )
                            pending[remote.remote(item)] = (item, tries + 1)
                        else:
                            lost.append(f"{_work_keys(item)} (lost {tries + 1} times, last: {why})")
                        continue
                    except ray.exceptions.RayError as e:  # the task's own error: running it again repeats it
                        cause = getattr(e, "cause", None) or e
                        lost.append(f"{_work_keys(item)} ({type(cause).__name__}: {cause})")
                        continue
                    yield result
        finally:
            for ref in pending:  # interrupted: leave no work running on the cluster
                ray.cancel(ref)
        if lost:
            raise EvaluationError(
                "Ray tasks failed (the others' episodes are saved: rerun the same command to resume): "
                + "; ".join(lost)
            )


@contextmanager
def ray_cluster(workers: int, address: str | None) -> Iterator[RayMapper]:
    """A :class:`RayMapper` on the cluster at ``address`` (None or "local": a local Ray of ``workers``
    CPUs), shut down at the end if it was started here."""
    try:
        import ray
    except ImportError:
        raise EvaluationError("--backend ray needs Ray: pip install 'hdsumo[ray]'") from None
    started = not ray.is_initialized()
    if started and address in (None, "local"):  # "local": Ray's name for a new one on this machine
        start_local_ray(ray, workers)
    elif started:
        _check_reachable(address)
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
    try:
        yield RayMapper(ray)
    finally:
        if started:
            ray.shutdown()


@contextmanager
def backend_mapper(backend: str, workers: int, ray_address: str | None = None) -> Iterator[Mapper]:
    """A :data:`Mapper` on ``backend`` ("local": a pool of ``workers`` processes, or this process for one,
    :func:`map_inline`; "ray": the cluster at ``ray_address``, or a local Ray of ``workers`` CPUs)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend == "ray":
        with ray_cluster(workers, ray_address) as map_:
            yield map_
    elif workers > 1:
        with local_pool(workers) as map_:
            yield map_
    else:
        yield map_inline
