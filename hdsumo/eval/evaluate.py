"""Headless closed-loop batch evaluation: every selected ego of every recording, driven by every policy in
the replayed traffic, plus the recorded (human) drivers of the same egos.

This module runs an evaluation: which tasks, where, and what they write. Each task is one recording and
a few egos of one group of policies that share an environment configuration (:mod:`hdsumo.eval.tasks`), run
here, on a local process pool or on Ray (:mod:`hdsumo.data.backends`); each finished episode goes at once into
the results folder (:mod:`hdsumo.eval.results`), so that a crashed worker loses only the episode it was
driving and a rerun skips every finished (policy, recording, ego, rollout) key. With ``rollouts`` R a
stochastic policy drives each ego R times (the realism score's distributions, :mod:`hdsumo.eval.realism`); a
deterministic one, and the recorded driver (:mod:`hdsumo.eval.human`), once (rollout 0).

Every episode's result depends only on (policy, recording, ego, rollout, seed): ego selection and environment
seeds are derived from them with a stable hash (:func:`~hdsumo.eval.plan.episode_seed`), never from the order
in which workers pick up tasks. The configuration and the plan's seeds, egos and policy specs are
:mod:`hdsumo.eval.plan`. A rerun refuses a policy or scenario whose files changed since, so that one label
never mixes two policies.
"""

from __future__ import annotations

import json
import sys
import time
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

import hdsumo
from hdsumo.agents.registry import registered_here
from hdsumo.common.atomic import replacing
from hdsumo.common.deprecation import moved_attributes
from hdsumo.common.errors import EvaluationError, ResultsError
from hdsumo.data.backends import (
    PROGRESS,
    Files,
    Mapper,
    RayMapper,
    Tick,
    backend_mapper,
    map_inline,
)
from hdsumo.datatypes.scenario import recording_name, scenario_files
from hdsumo.eval.human import human_frames_per_action
from hdsumo.eval.metrics import HUMAN, summary_table
from hdsumo.eval.plan import EvalConfig, episode_seed, overlap_warnings, policy_specs, select_egos
from hdsumo.eval.results import (
    ERRORS_FILE,
    KEY,
    LOCK_FILE,
    MANIFEST,
    PARTS_DIR,
    PolicySpec,
    changed_files,
    done_keys,
    failure_summary,
    load_episodes,
    merge_manifest,
    read_manifest,
    results_lock,
    write_errors,
    write_json,
    write_part,
)
from hdsumo.eval.tasks import STATE, Preparation, Task, prepare_recording, run_task

__all__ = [  # with the results format's names that callers have long imported from here
    "ERRORS_FILE", "KEY", "LOCK_FILE", "MANIFEST", "EvalConfig", "EvalResult", "EvaluationError",
    "PolicySpec", "ResultsError", "episode_seed", "evaluate", "failure_summary", "human_frames_per_action",
    "load_episodes", "overlap_warnings", "policy_specs", "read_manifest", "scenario_files",
    "select_egos",
]  # fmt: skip


@dataclass(frozen=True)
class EvalResult:
    """What :func:`evaluate` did."""

    out_dir: Path
    episodes: pd.DataFrame  # every finished episode of the folder (also those of earlier runs)
    ran: int  # episodes run now
    skipped: int  # episodes already in the folder
    failed: int  # episodes that raised (recorded with status "error"; a rerun retries them)
    wall_s: float
    km: float  # simulated by the policies now
    failures: tuple[dict[str, Any], ...] = ()  # the failed episodes: policy, recording, ego_id, error
    retried: int = 0  # Ray tasks run again after their worker or node was lost


def _manifest(out_dir: Path, config: EvalConfig, specs: list[PolicySpec]) -> dict[str, Any]:
    """This run's manifest, merged with the folder's (:func:`hdsumo.eval.results.merge_manifest`)."""
    manifest = {
        "hdsumo_version": hdsumo.__version__,
        "seed": config.seed,
        "egos_per_recording": config.egos_per_recording,
        "traffic": config.traffic,
        "egos_at_once": config.egos_at_once,
        "rollouts": config.rollouts,  # of the latest run: a rerun may add rollouts, each seeded on its own
        "human_frames_per_action": human_frames_per_action(specs),
        "scenario_root": str(Path(config.scenario_root).resolve()),
        "policies": [asdict(s) for s in specs],
        "recordings": [recording_name(r) for r in config.recordings],
        "egos": {},
        "scenarios": {},
    }
    return merge_manifest(out_dir, manifest)


# ------------------------------------------------------------------------------------------ the run


def evaluate(
    config: EvalConfig,
    out_dir: Path | str,
    on_progress: Callable[[int, int], None] | None = None,
    warn: Callable[[str], None] | None = None,
    on_retry: Callable[[str], None] | None = None,
    on_inputs_shipped: Callable[[], None] | None = None,
) -> EvalResult:
    """Run (or resume) an evaluation into ``out_dir``. See the module docstring.

    Args:
        config: what to run.
        out_dir: the results folder (created; an existing one is resumed).
        on_progress: called as ``on_progress(episodes_done_now, episodes_to_run)`` after each task.
        warn: receives warnings (a policy evaluated on recordings it was trained or validated on); default
            :func:`warnings.warn`.
        on_retry: Ray: receives one line per task run again after its worker or node was lost.
        on_inputs_shipped: Ray: called once every policy and scenario file is in the object store, after
            which this process reads neither folder again (they may be moved, or unmounted).

    Raises:
        EvaluationError: a policy does not load, the folder holds other settings, a worker died.
    """
    t_start = time.perf_counter()
    out_dir = Path(out_dir)
    specs = policy_specs(config.policies, config.sampling)
    with results_lock(out_dir):
        manifest = _manifest(out_dir, config, specs)
        for line in overlap_warnings(specs, config.recordings):
            (warn or warnings.warn)(line)
        with _backend(config) as map_:
            if isinstance(map_, RayMapper):
                map_.on_retry = on_retry
            run = _Run(config, out_dir, specs, manifest, _ship_inputs(config, specs, map_, on_inputs_shipped))
            tasks, skipped = _tasks(run, _prepare(run, map_))
            ran, failed, km, failures = _run(tasks, out_dir, map_, on_progress)
            episodes = _summarise(out_dir)
            write_errors(out_dir, failures)
            retried = map_.retried if isinstance(map_, RayMapper) else 0
    wall = time.perf_counter() - t_start
    return EvalResult(out_dir, episodes, ran, skipped, failed, wall, km, tuple(failures), retried)


def _summarise(out_dir: Path) -> pd.DataFrame:
    """Every finished episode of the folder, its summaries written."""
    episodes = load_episodes(out_dir)
    first = episodes[episodes["rollout"] == 0]  # one episode per (policy, ego), as the tables count them
    if len(first):
        for name, by_recording in (("summary.csv", False), ("summary_by_recording.csv", True)):
            with replacing(out_dir / name) as tmp:
                summary_table(first, by_recording=by_recording).to_csv(tmp, index=False)
    return episodes


@contextmanager
def _backend(config: EvalConfig) -> Iterator[Mapper]:
    """The mapper of the configured backend; one worker on the local backend runs in this process."""
    with backend_mapper(config.backend, config.workers, config.ray_address) as map_:
        try:
            yield map_
        finally:
            if map_ is map_inline:
                STATE.close()  # one libsumo per process: leave none open in the caller's process
                PROGRESS.on_episode = None


def _env_key(spec: PolicySpec, config: EvalConfig) -> str:
    """JSON of the EnvConfig overrides a policy's episodes run with: its own plus the traffic mode."""
    return json.dumps({**spec.env_kwargs, "traffic": config.traffic}, sort_keys=True)


def _ship_inputs(
    config: EvalConfig, specs: list[PolicySpec], map_: Mapper, on_inputs_shipped: Callable[[], None] | None
) -> dict[str, Files]:
    """Ray: every scenario (converted here, where the data lives) and policy folder shipped once, by
    recording name or policy label; other backends read them where they are ({})."""
    if not isinstance(map_, RayMapper):
        return {}
    from hdsumo.data.builtin import ensure_scenarios

    shipped: dict[str, Files] = {}
    for rid in config.recordings:  # one at a time: a loaded scenario is tens of MB
        (sc,) = ensure_scenarios([rid], config.highd_dir, config.scenario_root)
        shipped[recording_name(rid)] = map_.ship(sc.folder, scenario_files(sc))
    for s in specs:
        shipped[s.label] = map_.ship(Path(s.folder), s.files)
    if on_inputs_shipped is not None:
        on_inputs_shipped()
    return shipped


@dataclass(frozen=True)
class _Run:
    """An evaluation under way: what it runs, where its results go, and (Ray) its shipped inputs."""

    config: EvalConfig
    out_dir: Path
    specs: list[PolicySpec]
    manifest: dict[str, Any]  # merged with the folder's; its egos and scenarios filled in by _prepare
    shipped: dict[str, Files]


def _prepare(run: _Run, map_: Mapper) -> dict[str, list[int]]:
    """Phase 1: scenarios converted and eligible egos listed, in the workers (conversion is slow); the
    selected egos of each recording, checked against and written into the manifest."""
    config, out_dir, specs, manifest, shipped = run.config, run.out_dir, run.specs, run.manifest, run.shipped
    first_group = _env_key(specs[0], config) if specs else "{}"
    prep = [
        Preparation(r, name, config.scenario_root, config.highd_dir, first_group, shipped.get(name))
        for r in config.recordings
        for name in [recording_name(r)]
    ]
    egos: dict[str, list[int]] = {}
    for prepared in map_(prepare_recording, prep):
        name = prepared.recording
        egos[name] = select_egos(np.array(prepared.eligible), config.egos_per_recording, config.seed, name)
        if name in manifest["egos"] and manifest["egos"][name] != egos[name]:
            raise EvaluationError(f"{out_dir}: the egos of {name} differ from the earlier run's")
        if changed := changed_files(manifest["scenarios"].get(name, prepared.files), prepared.files):
            raise EvaluationError(
                f"{out_dir} holds episodes of {name} made from other scenario files: {changed} under "
                f"{config.scenario_root} changed since; use another --out (or the earlier scenario)"
            )
        manifest["egos"][name] = egos[name]
        manifest["scenarios"][name] = prepared.files
    write_json(out_dir / MANIFEST, manifest)
    return egos


def _tasks(run: _Run, egos: dict[str, list[int]]) -> tuple[list[Task], int]:
    """Phase 2: the episodes not done yet, grouped by environment settings, recording and ego batches;
    and how many are done already."""
    config, out_dir, specs, manifest, shipped = run.config, run.out_dir, run.specs, run.manifest, run.shipped
    done = done_keys(out_dir)
    groups: dict[str, list[PolicySpec]] = {}
    for s in specs:
        groups.setdefault(_env_key(s, config), []).append(s)
    common = dict(
        scenario_root=config.scenario_root,
        egos_at_once=config.egos_at_once,
        human_frames_per_action=manifest["human_frames_per_action"],
        # Ray: inputs travel with the tasks, rows come back with their results
        out_dir="" if shipped else str(out_dir),
        registered=registered_here(),
        sys_path=tuple(sys.path),
        device=config.device,
    )

    def task(name: str, todo: list[tuple[str, int, int]], group: tuple[PolicySpec, ...], env_kwargs: str):
        seeds = tuple(episode_seed(config.seed, label, name, e, k) for label, e, k in todo)
        inputs: dict[str, Any] = {}
        if shipped:
            inputs = {"scenario": shipped[name], "policy_files": tuple(shipped[s.label] for s in group)}
        return Task(name, tuple(todo), seeds, group, env_kwargs, **common, **inputs)

    tasks: list[Task] = []
    skipped = 0
    for name in sorted(egos):
        todo = [(HUMAN, e, 0) for e in egos[name] if (HUMAN, name, e, 0) not in done]
        skipped += len(egos[name]) - len(todo)
        if todo:  # the recorded drivers of a recording are cheap: one task, one pass over its log
            tasks.append(task(name, todo, (), "{}"))
    for env_kwargs, group in groups.items():
        for name in sorted(egos):
            for i in range(0, len(egos[name]), config.batch_size):
                batch = egos[name][i : i + config.batch_size]
                # a deterministic policy's rollouts would all be the same episode: it runs once
                every = [(s.label, e, k) for e in batch for s in group
                         for k in range(1 if s.deterministic else config.rollouts)]  # fmt: skip
                todo = [ep for ep in every if (ep[0], name, *ep[1:]) not in done]
                skipped += len(every) - len(todo)
                if todo:
                    tasks.append(task(name, todo, tuple(group), env_kwargs))
    return tasks, skipped


def _run(
    tasks: list[Task], out_dir: Path, map_: Mapper, on_progress: Callable[[int, int], None] | None
) -> tuple[int, int, float, list[dict[str, Any]]]:
    """Phase 3: the tasks run; episodes run, failed, km driven by the policies and the failures."""
    total = sum(len(t.episodes) for t in tasks)
    ran = failed = 0
    km = 0.0
    failures: list[dict[str, Any]] = []
    shown = 0  # episodes the progress callback has been told of

    def show(n: int) -> None:
        nonlocal shown
        if on_progress is not None and n > 0:
            shown += n
            on_progress(n, total)

    if map_ is map_inline:  # tasks run here: count each episode as it ends
        PROGRESS.on_episode = lambda: show(1)
    for result in map_(run_task, tasks):
        if isinstance(result, Tick):  # episodes a pool worker has finished
            show(result.episodes)
            continue
        if result.part:  # a Ray task's rows, written here as a local worker writes its own
            (out_dir / PARTS_DIR).mkdir(parents=True, exist_ok=True)
            write_part(out_dir / PARTS_DIR / result.part, list(result.rows))
        ran += result.episodes
        failed += result.failed
        km += result.km
        failures += result.failures
        if not result.reported:  # Ray tasks report when they end
            show(result.episodes)
    show(ran - shown)  # ticks still queued when the last task returned
    return ran, failed, km, failures


def save_reference(directory: Path | str, policies: list[str]) -> Path:
    """Save the constant-velocity driver as ``directory/ConstantVelocity``, deciding at ``policies``' own
    interval (they share one: the Human baseline's), to be evaluated beside them."""
    from hdsumo.agents.constant import LABEL, ConstantVelocityPolicy

    k = human_frames_per_action(policy_specs(policies))
    return ConstantVelocityPolicy.create(k).save(Path(directory) / LABEL)


# Names that lived here until evaluate.py was split (0.2, 0.3), and their new modules; kept for one release
__getattr__ = moved_attributes(
    __name__,
    {
        "INPUTS_CACHE": "hdsumo.data.backends",
        "RAY_CONNECT_TIMEOUT_S": "hdsumo.data.backends",
        "RAY_RETRIES": "hdsumo.data.backends",
        "recorded_pairs": "hdsumo.eval.human",
        "REQUIRED": "hdsumo.eval.results",
        **dict.fromkeys(
            ("MAX_EGOS_PER_RECORDING", "MAX_ROLLOUTS", "MAX_WORKERS", "stable_seed"), "hdsumo.eval.plan"
        ),
    },
)
