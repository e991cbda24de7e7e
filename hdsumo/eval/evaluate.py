"""Headless closed-loop batch evaluation: every selected ego of every recording, driven by every policy in
the replayed traffic, plus the recorded (human) drivers of the same egos.

This module plans an evaluation (which egos, seeds and tasks) and runs it. Each task is one recording and
a few egos of one group of policies that share an environment configuration (:mod:`hdsumo.eval.tasks`), run
here, on a local process pool or on Ray (:mod:`hdsumo.data.backends`); each finished episode goes at once into
the results folder (:mod:`hdsumo.eval.results`), so that a crashed worker loses only the episode it was
driving and a rerun skips every finished (policy, recording, ego, rollout) key. With ``rollouts`` R a
stochastic policy drives each ego R times (the realism score's distributions, :mod:`hdsumo.eval.realism`); a
deterministic one, and the recorded driver (:mod:`hdsumo.eval.human`), once (rollout 0).

Every episode's result depends only on (policy, recording, ego, rollout, seed): ego selection and environment
seeds are derived from them with a stable hash (:func:`episode_seed`), never from the order in which
workers pick up tasks. A rerun refuses a policy or scenario whose files changed since, so that one label
never mixes two policies.
"""

from __future__ import annotations

import json
import sys
import time
import warnings
import zlib
from collections.abc import Callable, Collection, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

import hdsumo
from hdsumo.agents.registry import registered_here
from hdsumo.common.atomic import replacing
from hdsumo.common.checks import check_count
from hdsumo.common.defaults import EGOS_PER_RECORDING
from hdsumo.common.deprecation import moved, no_attribute
from hdsumo.common.errors import EvaluationError, ResultsError
from hdsumo.common.paths import SCENARIO_ROOT, fingerprint, finite_json
from hdsumo.data.backends import (
    BACKENDS,
    PROGRESS,
    Files,
    Mapper,
    RayMapper,
    Tick,
    backend_mapper,
    map_inline,
)
from hdsumo.datatypes.scenario import check_recording_ids, recording_name, scenario_files
from hdsumo.env.config import EnvConfig, check_traffic
from hdsumo.env.ego import MAX_EGOS_AT_ONCE
from hdsumo.eval.human import human_frames_per_action
from hdsumo.eval.metrics import HUMAN, summary_table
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
    "select_egos", "stable_seed",
]  # fmt: skip


# Bounds of an evaluation's sizes, checked when the config is made (CLI, Python, protocols), before any work.
# A 60-recording study with every ego passes: a 20-minute recording holds a few thousand vehicles.
MAX_EGOS_PER_RECORDING = 50_000  # egos drawn per recording (more than exist: all of them)
MAX_ROLLOUTS = 100  # episodes per (stochastic policy, ego): the realism score uses 8; the plan lists them all
MAX_WORKERS = 1024  # worker processes (Ray: a cluster's CPUs)


@dataclass(frozen=True)
class EvalConfig:
    """What to evaluate and how."""

    policies: tuple[str, ...] = ()  # policy folders (written by Policy.save); labelled by folder name
    recordings: tuple[int, ...] = ()  # recording ids
    egos_per_recording: int | None = EGOS_PER_RECORDING  # egos drawn per recording; None: every eligible ego
    seed: int = 0  # ego selection and environment seeds derive from it
    workers: int = 1  # parallel worker processes (Ray: the CPUs of a Ray it starts; a cluster: all of its)
    backend: str = "local"  # "local" (process pool) | "ray"
    ray_address: str | None = None  # ray.init(address=...); None starts a local Ray
    scenario_root: str = SCENARIO_ROOT  # scenario folders; missing built-in recordings are converted here
    highd_dir: str | None = None  # highD data for conversions (None: $HDSUMO_HIGHD_DIR, else built-in)
    batch_size: int = 8  # [egos] per task: what a crashed worker can lose
    deterministic: bool = True  # policies act on their mode / mean (default for every policy)
    stochastic: tuple[str, ...] = ()  # policy folders that sample their actions whatever `deterministic` says
    traffic: str = EnvConfig.traffic  # one of TRAFFIC_MODES (reactive: followers in the ego's way to IDM)
    egos_at_once: int = 1  # each evaluated ego drives with up to K - 1 other policy-driven cars of its window
    rollouts: int = 1  # episodes per (stochastic policy, ego), each with its own seed; a deterministic one: 1
    # where the policies act (hdsumo.agents.common.resolve_device), resolved by each worker: "auto" is CUDA
    # on a worker that sees a GPU. cpu by default: the results of any machine, bit for bit.
    device: str = "cpu"

    def __post_init__(self) -> None:
        object.__setattr__(self, "policies", tuple(str(p) for p in self.policies))
        object.__setattr__(self, "stochastic", tuple(str(p) for p in self.stochastic))
        if unknown := {str(Path(p).resolve()) for p in self.stochastic} - {
            str(Path(p).resolve()) for p in self.policies
        }:
            raise ValueError(f"stochastic names folders that are not among the policies: {sorted(unknown)}")
        recordings = check_recording_ids("recordings", self.recordings)
        object.__setattr__(self, "recordings", tuple(sorted(set(recordings))))
        if not self.recordings:
            raise ValueError("recordings must name at least one recording")
        if self.egos_per_recording is not None:
            check_count("egos_per_recording", self.egos_per_recording, 1, MAX_EGOS_PER_RECORDING)
        check_count("workers", self.workers, 1, MAX_WORKERS)
        if self.backend not in BACKENDS:
            raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {self.backend!r}")
        check_count("batch_size", self.batch_size, 1, MAX_EGOS_PER_RECORDING)
        check_traffic(self.traffic)
        check_count("egos_at_once", self.egos_at_once, 1, MAX_EGOS_AT_ONCE)
        check_count("rollouts", self.rollouts, 1, MAX_ROLLOUTS)
        from hdsumo.agents.common import check_device  # torch: only once a config is made

        object.__setattr__(self, "device", check_device(self.device))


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


# ------------------------------------------------------------------------------------------ the plan


def stable_seed(*parts: object) -> int:
    """A 31-bit seed from the parts' text (Python's ``hash`` differs between processes)."""
    return zlib.crc32(":".join(str(p) for p in parts).encode()) & 0x7FFFFFFF


def episode_seed(seed: int, label: str, recording: str, ego: int, rollout: int) -> int:
    """The seed of one rollout of one (policy, ego): rollout 0 keeps the seed of an episode before rollouts
    existed, so that older results folders resume with the same episodes."""
    if rollout == 0:
        return stable_seed(seed, label, recording, ego)
    return stable_seed(seed, label, recording, ego, rollout)


def select_egos(eligible: np.ndarray, n: int | None, seed: int, recording: str) -> list[int]:
    """``n`` of a recording's eligible egos drawn without replacement (all if None), ascending."""
    eligible = np.asarray(sorted(int(e) for e in eligible), dtype=np.int64)
    if n is None or n >= len(eligible):
        return eligible.tolist()
    rng = np.random.default_rng(stable_seed(seed, recording, "egos"))
    return sorted(int(e) for e in rng.choice(eligible, size=n, replace=False))


def _trained_on(folder: Path) -> tuple[int, ...]:
    """The recordings a run folder's ``config.json`` trained and validated on; () without one."""
    path = folder / "config.json"
    try:
        run = finite_json(path.read_text()).get("run", {})
        return tuple(sorted({int(r) for k in ("train_recordings", "val_recordings") for r in run.get(k, ())}))
    except (OSError, ValueError, TypeError, AttributeError):
        return ()


def overlap_warnings(specs: Iterable[PolicySpec], recordings: Iterable[int]) -> list[str]:
    """One line per policy evaluated on recordings its run trained or validated on."""
    test = {int(r) for r in recordings}
    lines = []
    for s in specs:
        if both := sorted(test & set(s.trained_on)):
            names = ", ".join(recording_name(r) for r in both)
            lines.append(f"policy {s.label!r} is evaluated on {names}, which its run trained or validated on")
    return lines


def policy_specs(folders: Iterable[str], stochastic: Collection[str] = ()) -> list[PolicySpec]:
    """Load every policy once (through :func:`hdsumo.agents.common.load_policy`), to check it and learn
    its environment settings before any worker starts; those in ``stochastic`` (folders) sample, where they
    can (:attr:`~hdsumo.agents.common.Policy.samples`)."""
    from hdsumo.agents.common import load_policy

    sampled = {str(Path(p).resolve()) for p in stochastic}
    specs: list[PolicySpec] = []
    for folder in folders:
        path = Path(folder).resolve()
        label = path.name
        if label == HUMAN or label in {s.label for s in specs}:
            raise EvaluationError(f"{folder}: policy label {label!r} is taken (labels are folder names)")
        try:
            policy = load_policy(path)
        except (FileNotFoundError, ValueError) as e:
            raise EvaluationError(str(e)) from None
        kwargs = {k: list(v) if isinstance(v, tuple) else v for k, v in policy.env_kwargs.items()}
        specs.append(
            PolicySpec(
                label, str(path), policy.algo, kwargs,
                deterministic=str(path) not in sampled or not policy.samples, trained_on=_trained_on(path),
                files=fingerprint(path, policy.saved_files(path)),
            )
        )  # fmt: skip
    return specs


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
    specs = policy_specs(config.policies, config.stochastic if config.deterministic else config.policies)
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


# Names that lived here until evaluate.py was split in 0.2, and their new modules; kept for one release
def save_reference(directory: Path | str, policies: list[str]) -> Path:
    """Save the constant-velocity driver as ``directory/ConstantVelocity``, deciding at ``policies``' own
    interval (they share one: the Human baseline's), to be evaluated beside them."""
    from hdsumo.agents.constant import LABEL, ConstantVelocityPolicy

    k = human_frames_per_action(policy_specs(policies))
    return ConstantVelocityPolicy.create(k).save(Path(directory) / LABEL)


_MOVED = {
    "INPUTS_CACHE": "hdsumo.data.backends",
    "RAY_CONNECT_TIMEOUT_S": "hdsumo.data.backends",
    "RAY_RETRIES": "hdsumo.data.backends",
    "recorded_pairs": "hdsumo.eval.human",
    "REQUIRED": "hdsumo.eval.results",
}


def __getattr__(name: str) -> object:
    from hdsumo.data import backends
    from hdsumo.eval import human, results  # imported above already: no cost

    if name in _MOVED:
        home = {m.__name__: m for m in (backends, human, results)}[_MOVED[name]]
        return moved(f"{__name__}.{name}", f"{home.__name__}.{name}", getattr(home, name))
    raise no_attribute(__name__, name)
