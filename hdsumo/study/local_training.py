"""A study's training jobs on this machine: the runs that train on one core side by side, the runs that
drive environments of their own one at a time.

An offline learner (BC, MDN-BC, GAN, CAT-K: minibatches of hundreds of pairs) trained with two torch
threads slows four to eight times when anything else uses the two cores (benchmarks/README.md, "Today's
figures"); on a quiet machine two one-thread processes side by side train about as fast as one after
another on two threads (measured: the stage 921 s against 936 s). Here those runs go to a pool of
``workers`` processes with one torch thread each. torch gives the same weights on one thread as on two
(``tests/test_experiment.py``), so each run's policy is the one a lone ``hdsumo train`` writes.

The pool takes the runs longest first (each learner's ``budget_cost`` times its budget; runs of unknown
cost first of all), so that the stage does not end on one long run alone: in the study of 2026-12-21, in
the protocol's order, the last GAN trained alone for about its last 210 s.

A run that drives several environments at once (GAIL's ``n_envs`` worker processes, which spin on a shared
counter while they wait for each other) needs the cores to itself: those run in this process, after the
pool, one after another.
"""

from __future__ import annotations

import functools
import math
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from hdsumo.data.dataset import ExpertDataset
from hdsumo.study.ray_training import TrainJob, environments


@dataclass(frozen=True)
class _PoolJob:
    """A pool worker's work item: the job, and where the study saved its expert pairs."""

    job: TrainJob
    train_file: str
    val_file: str | None
    modules: tuple[str, ...]
    sys_path: tuple[str, ...]


@functools.lru_cache(maxsize=1)
def _expert(train_file: str, val_file: str | None) -> tuple[ExpertDataset, ExpertDataset | None]:
    """The expert pairs, loaded once per worker process (every run of a study trains on the same)."""
    val = ExpertDataset.load(Path(val_file)) if val_file else None
    return ExpertDataset.load(Path(train_file)), val


def _train_pooled(item: _PoolJob) -> tuple[str, dict[str, Any], float]:
    """Train one job in a pool worker on one torch thread: (its label, validation summary, seconds)."""
    from hdsumo.agents.train import STATE_FILE, run_training
    from hdsumo.data.backends import prepare_worker

    prepare_worker(item.modules, item.sys_path)
    t0 = time.perf_counter()
    job = item.job
    summary = run_training(replace(job.cfg, threads=1), job.overrides, job.out,
                           resume=(job.out / STATE_FILE).is_file(), status=lambda m: None,
                           expert=_expert(item.train_file, item.val_file))  # fmt: skip
    return job.label, summary, time.perf_counter() - t0


def train_on_pool(
    jobs: list[TrainJob],
    train_file: Path,
    val_file: Path | None,
    workers: int,
) -> Iterator[tuple[TrainJob, dict[str, Any], float]]:
    """Train single-core ``jobs`` on ``workers`` local processes; yields each finished job with its
    validation summary and its own wall time [s], in the order they finish.

    ``train_file``/``val_file``: the expert pairs as :meth:`ExpertDataset.save` wrote them (each worker
    loads them once, instead of receiving them with every job).
    """
    from hdsumo.agents.registry import registered_here
    from hdsumo.data.backends import local_pool

    by_label = {job.label: job for job in jobs}
    val = str(val_file) if val_file else None
    modules, path = registered_here(), tuple(sys.path)
    items = [_PoolJob(job, str(train_file), val, modules, path) for job in pool_order(jobs)]
    with local_pool(min(workers, len(items))) as map_:
        for result in map_(_train_pooled, items):
            if isinstance(result, tuple):  # not a progress tick
                label, summary, seconds = result
                yield by_label[label], summary, seconds


def expected_cost(job: TrainJob) -> float:
    """A job's training time in BC epochs on the same pairs: :func:`training_cost` of its learner."""
    from hdsumo.agents.train import get_trainer

    return training_cost(get_trainer(job.cfg.algo), job.overrides)


def training_cost(trainer: type, overrides: dict[str, Any]) -> float:
    """The learner's own ``budget_cost`` (not one inherited: a subclass may do other work per unit) x the
    budget its config gets from ``overrides``; infinity when either is unknown, so that such runs start
    first."""
    from hdsumo.agents.train import make_config

    cost = vars(trainer).get("budget_cost")
    budget = getattr(make_config(trainer.config_class, overrides), trainer.budget_field, None)
    if cost is None or not isinstance(budget, int | float) or not math.isfinite(budget):
        return float("inf")
    return float(cost) * float(budget)


def pool_order(jobs: list[TrainJob]) -> list[TrainJob]:
    """The order the pool starts ``jobs`` in: longest :func:`expected_cost` first; ties keep their order."""
    return sorted(jobs, key=expected_cost, reverse=True)


def split_jobs(jobs: list[tuple[str, TrainJob]], workers: int) -> tuple[list, list]:
    """(the jobs for the pool, those to run here one after another): the pool takes the single-core ones
    when there are workers for more than one at a time."""
    if workers < 2:
        return [], jobs
    pooled = [(head, job) for head, job in jobs if environments(job) <= 1]
    if len(pooled) < 2:
        return [], jobs
    return pooled, [(head, job) for head, job in jobs if environments(job) > 1]
