"""A study's training jobs on a Ray cluster: one task per (driver, seed) run, each on one node.

Inputs travel with the job, as an evaluation's do (the driver's disk is not the workers'): the expert pairs
go to the object store once, the scenario folders of the run's recordings are shipped by content and
materialised in the node's cache (:func:`hdsumo.data.backends.materialise`), and a run that resumes takes its
checkpoint along. Results come back to the driver, which alone writes into the study folder: every
checkpoint a job writes on its node is handed to a small actor pinned to the driver's node
(:class:`_Checkpoints`), from which the driver takes it into the run folder about once a second; the finished
run's files come back with the job's result. A job lost with its worker process or its node is submitted
again (up to :data:`hdsumo.data.backends.RAY_RETRIES` times) and resumes from the last checkpoint that
reached the driver; a job that raises is an error, named by its run.

An uninterrupted job runs exactly the code, seed and threads a local run does, so its policy is the one
``hdsumo train`` would have written.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from hdsumo.agents.train import STATE_FILE, VALIDATION_FILE, TrainConfig
from hdsumo.common.atomic import write_bytes
from hdsumo.common.paths import file_inside
from hdsumo.data.dataset import ExpertDataset

CHECKPOINT_POLL_S = 1.0
"""How often the driver takes the checkpoints that jobs have sent, while it waits for them to finish."""


class TrainingJobError(RuntimeError):
    """A training job failed on the cluster (its own error, or lost on every retry)."""


@dataclass(frozen=True)
class TrainJob:
    """One run to train: its config, its algorithm fields and its folder on the driver."""

    cfg: TrainConfig
    overrides: dict[str, Any]
    out: Path

    @property
    def label(self) -> str:
        return self.out.name

    @property
    def recordings(self) -> list[int]:
        """The recordings whose scenarios the job reads: training (GAIL's env) and validation."""
        return sorted({*self.cfg.train_recordings, *self.cfg.val_recordings})


def environments(job: TrainJob) -> int:
    """The environments a job drives at once: its algorithm's ``n_envs`` (GAIL's), else 1."""
    from hdsumo.agents.train import get_trainer, make_config

    algo = make_config(get_trainer(job.cfg.algo).config_class, job.overrides)
    return int(getattr(algo, "n_envs", 1))


def folder_files(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` by its relative path (a run folder: config, policy, checkpoint, logs)."""
    return {
        p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def write_files(folder: Path, files: dict[str, bytes]) -> None:
    """Write ``files`` into ``folder``, each whole (a temporary file renamed into place); the checkpoint and
    the validation summary last, so that their presence says the files before them are there."""
    last = (STATE_FILE, VALIDATION_FILE)
    for name in sorted(files, key=lambda n: (last.index(n) + 1 if n in last else 0, n)):
        path = file_inside(folder, name, folder, TrainingJobError)
        path.parent.mkdir(parents=True, exist_ok=True)
        write_bytes(path, files[name])


def _checkpoint_of(out: Path) -> dict[str, bytes] | None:
    """The run folder's files to resume from, or None (and no folder) when it holds no checkpoint yet."""
    if (out / STATE_FILE).is_file():
        return folder_files(out)
    shutil.rmtree(out, ignore_errors=True)  # lost before its first checkpoint: nothing to keep
    return None


class _Checkpoints:
    """A Ray actor holding the latest checkpoint of each job (label -> (attempt, files)) until the driver
    takes it. It lives on the driver's node, so that a worker node taken away does not take it along."""

    def __init__(self) -> None:
        self.latest: dict[str, tuple[int, dict[str, bytes]]] = {}

    def put(self, label: str, attempt: int, files: dict[str, bytes]) -> None:
        self.latest[label] = (attempt, files)

    def take(self) -> dict[str, tuple[int, dict[str, bytes]]]:
        taken, self.latest = self.latest, {}
        return taken


def _expert_blobs(train: ExpertDataset, val: ExpertDataset | None) -> dict[str, bytes]:
    """The expert pairs as the files :meth:`ExpertDataset.save` writes (arrays and JSON only)."""
    with tempfile.TemporaryDirectory() as tmp:
        train.save(Path(tmp) / "train.npz")
        if val is not None:
            val.save(Path(tmp) / "val.npz")
        return folder_files(Path(tmp))


def _train_job(
    job: TrainJob,
    attempt: int,
    expert: dict[str, bytes],
    scenarios: tuple[Any, ...],
    checkpoint: dict[str, bytes] | None,
    sink: Any,
    modules: tuple[str, ...],
    sys_path: tuple[str, ...],
) -> tuple[dict[str, Any], dict[str, bytes]]:
    """Run one training job on this node; returns its validation summary and the run folder's files."""
    import ray

    from hdsumo.agents.train import run_training
    from hdsumo.data.backends import materialise, prepare_worker

    prepare_worker(modules, sys_path)
    work = Path(tempfile.mkdtemp(prefix=f"hdsumo-train-{job.label}-"))
    try:
        root = work / "scenarios"  # the run's recordings, as links into this node's cache
        root.mkdir()
        for shipped in scenarios:
            (root / shipped.name).symlink_to(materialise(shipped), target_is_directory=True)
        write_files(work / "expert", expert)
        train = ExpertDataset.load(work / "expert" / "train.npz")
        val = ExpertDataset.load(work / "expert" / "val.npz") if "val.npz" in expert else None
        out = work / job.label
        if checkpoint is not None:
            write_files(out, checkpoint)

        def send() -> None:  # waits until the actor holds it: a checkpoint sent is one the driver gets
            ray.get(sink.put.remote(job.label, attempt, folder_files(out)))

        cfg = replace(job.cfg, scenario_root=str(root), highd_dir=None)
        summary = run_training(cfg, job.overrides, out, resume=checkpoint is not None, status=lambda m: None,
                               expert=(train, val), on_checkpoint=send)  # fmt: skip
        return summary, folder_files(out)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _cpus(job: TrainJob, largest_node: float) -> float:
    """The CPUs a job reserves: its torch threads, or its environment workers if it has more (GAIL's
    ``n_envs``), at most the largest node's (a job runs on one node)."""
    from hdsumo.agents.train import get_trainer

    want = max(job.cfg.threads or get_trainer(job.cfg.algo).threads, environments(job))
    return float(min(want, max(largest_node, 1.0)))


def train_on_ray(
    jobs: list[TrainJob],
    expert: tuple[ExpertDataset, ExpertDataset | None],
    workers: int,
    address: str | None,
    status: Any = print,
) -> Iterator[tuple[TrainJob, dict[str, Any]]]:
    """Train ``jobs`` on the cluster at ``address`` (None: a local Ray of ``workers`` CPUs); yields each
    finished job with its validation summary once its run folder on the driver is complete.

    ``status`` receives one line per retried job. Raises :class:`TrainingJobError` naming the jobs that
    failed (after the others finished: their runs are saved, and a rerun resumes the failed ones).
    """
    from hdsumo.agents.registry import registered_here
    from hdsumo.data.backends import RAY_RETRIES, ray_cluster
    from hdsumo.datatypes.scenario import load_scenario, recording_name, scenario_files

    if not jobs:  # nothing to train: no Ray to start
        return
    with ray_cluster(workers, address) as mapper:
        ray = mapper.ray
        from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

        here = NodeAffinitySchedulingStrategy(ray.get_runtime_context().get_node_id(), soft=False)
        sink = ray.remote(num_cpus=0)(_Checkpoints).options(scheduling_strategy=here).remote()
        expert_ref = ray.put(_expert_blobs(*expert))
        shipped: dict[tuple[str, int], Any] = {}
        for job in jobs:
            for r in job.recordings:
                if (job.cfg.scenario_root, r) not in shipped:
                    scenario = load_scenario(recording_name(r), job.cfg.scenario_root)
                    folder = Path(scenario.folder)
                    shipped[job.cfg.scenario_root, r] = mapper.ship(folder, scenario_files(scenario))
        largest = max((n["Resources"].get("CPU", 0.0) for n in ray.nodes() if n["Alive"]), default=1.0)
        remote = ray.remote(_train_job)

        def submit(job: TrainJob, attempt: int) -> Any:
            scenarios = tuple(shipped[job.cfg.scenario_root, r] for r in job.recordings)
            modules = registered_here()  # drivers registered in this process, on the worker too
            return remote.options(num_cpus=_cpus(job, largest), max_retries=0).remote(
                job, attempt, expert_ref, scenarios, _checkpoint_of(job.out), sink, modules, tuple(sys.path)
            )

        attempts = {job.label: 0 for job in jobs}
        by_label = {job.label: job for job in jobs}

        def take_checkpoints() -> None:
            for label, (attempt, files) in ray.get(sink.take.remote()).items():
                if attempts.get(label) == attempt:  # not a late one of an attempt given up on
                    write_files(by_label[label].out, files)

        pending = {submit(job, 0): job for job in jobs}
        failed: list[str] = []
        try:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1, timeout=CHECKPOINT_POLL_S)
                take_checkpoints()
                for ref in done:
                    job = pending.pop(ref)
                    try:
                        summary, files = ray.get(ref)
                    except mapper.system_failures as e:
                        tries = attempts[job.label]
                        if tries >= RAY_RETRIES:
                            failed.append(f"{job.label} (lost {tries + 1} times, last: {type(e).__name__})")
                            continue
                        attempts[job.label] = tries + 1
                        start = "its last checkpoint" if (job.out / STATE_FILE).is_file() else "the start"
                        status(f"{job.label}: lost ({type(e).__name__}), retry {tries + 1}/{RAY_RETRIES} "
                               f"from {start}")  # fmt: skip
                        pending[submit(job, tries + 1)] = job
                        continue
                    except ray.exceptions.RayError as e:  # its own error: running it again repeats it
                        cause = getattr(e, "cause", None) or e
                        failed.append(f"{job.label} ({type(cause).__name__}: {cause})")
                        continue
                    write_files(job.out, files)
                    yield job, summary
        finally:
            for ref in pending:  # interrupted: leave no job running on the cluster
                ray.cancel(ref, force=True)
        if failed:
            raise TrainingJobError(
                "training jobs failed on the cluster (rerun to resume them): " + "; ".join(failed)
            )
