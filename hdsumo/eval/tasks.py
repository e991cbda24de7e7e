"""The evaluation's work items and what a worker process does with them: prepare a recording (convert it,
list its eligible egos), and run a task (a few egos of one recording, driven by one group of policies that
share an environment configuration, or by their recorded drivers), journalling each episode as it ends.

A worker keeps one environment (one libsumo), its loaded policies and the recorded drivers between tasks
(:data:`STATE`), so that it rarely restarts SUMO.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from hdsumo.data.backends import PROGRESS, Files, materialise, prepare_worker
from hdsumo.datatypes.scenario import scenario_files
from hdsumo.env.rollout import rollout
from hdsumo.env.trace import Trace
from hdsumo.eval.episodes import episode_row, failed_row
from hdsumo.eval.human import RecordedDrivers
from hdsumo.eval.metrics import HUMAN
from hdsumo.eval.results import PolicySpec, append_row, open_journal, part_path, write_part


@dataclass(frozen=True)
class Task:
    """Episodes of one recording, all run by one worker with one environment configuration."""

    recording: str
    episodes: tuple[tuple[str, int, int], ...]  # (policy label, ego id, rollout); HUMAN: the recorded driver
    seeds: tuple[int, ...]  # of each episode (hdsumo.eval.plan.episode_seed)
    policies: tuple[PolicySpec, ...]  # the specs of the labels above (none for a HUMAN task)
    env_kwargs: str  # JSON of the group's EnvConfig overrides
    scenario_root: str
    egos_at_once: int
    human_frames_per_action: int  # the recorded drivers decide at the policies' interval
    out_dir: str  # where its journal and part go; "" (Ray): its rows go back with its result
    registered: tuple[str, ...]  # hdsumo.agents.registry.registered_here() of the process that made it
    sys_path: tuple[str, ...]
    scenario: Files | None = None  # Ray: the recording's scenario folder, shipped (scenario_root unused)
    policy_files: tuple[Files, ...] = ()  # Ray: the folders of `policies`, shipped, in the same order
    device: str = "cpu"  # where its policies act (EvalConfig.device), resolved in the worker

    def describe(self) -> str:
        eps = ", ".join(
            f"{label} ego {ego}" + (f" rollout {k}" if k else "") for label, ego, k in self.episodes
        )
        return f"{self.recording}: {eps}"


@dataclass(frozen=True)
class TaskResult:
    episodes: int
    failed: int
    km: float
    failures: tuple[dict[str, Any], ...] = ()  # policy, recording, ego_id, error of each failed episode
    reported: bool = False  # its episodes were already counted one by one (hdsumo.data.backends.PROGRESS)
    worker: int = field(default_factory=os.getpid)  # the process that ran it
    rows: tuple[dict[str, Any], ...] = ()  # Ray: its episode rows, for the driver to write
    part: str = ""  # Ray: the file name of its part


@dataclass(frozen=True)
class Preparation:
    """A recording to convert if needed and list the eligible egos of, with the environment of the first
    policy group (which then keeps the scenario loaded for its episodes)."""

    rid: int
    recording: str
    scenario_root: str
    highd_dir: str | None
    env_kwargs: str
    scenario: Files | None = None  # Ray: shipped, converted by the driver already

    def describe(self) -> str:
        return f"the preparation of {self.recording}"


@dataclass(frozen=True)
class Prepared:
    recording: str
    eligible: list[int]  # its eligible egos
    files: dict[str, str]  # sha256 of its scenario files (see fingerprint)
    worker: int = field(default_factory=os.getpid)  # the process that loaded it


class _WorkerState:
    """What a worker process keeps between tasks: one environment (one libsumo), loaded policies and the
    recorded drivers per recording."""

    def __init__(self) -> None:
        self.env: Any = None
        self.env_key: str | None = None
        self.policies: dict[str, Any] = {}
        self.human = RecordedDrivers()

    def close(self) -> None:
        if self.env is not None:
            self.env.close()
        self.__init__()


STATE = _WorkerState()
"""This process's (a worker's; with one local worker, the caller's: closed after the evaluation)."""


def _env(scenario_root: str, env_kwargs: str, egos_at_once: int = 1):
    """The worker's environment with these settings, replacing (closing) one with other settings."""
    from hdsumo.env.envs import HighDEnv, HighDMultiEnv

    key = f"{scenario_root}|{env_kwargs}|{egos_at_once}"
    if STATE.env is None or STATE.env_key != key:
        if STATE.env is not None:
            STATE.env.close()
        kwargs = {k: tuple(v) if isinstance(v, list) else v for k, v in json.loads(env_kwargs).items()}
        if egos_at_once > 1:
            STATE.env = HighDMultiEnv(scenario_root=scenario_root, num_egos=egos_at_once, **kwargs)
        else:
            STATE.env = HighDEnv(scenario_root=scenario_root, **kwargs)
        STATE.env_key = key
    return STATE.env


def prepare_recording(item: Preparation) -> Prepared:
    """Convert a recording if needed and list its eligible egos (no SUMO started); a shipped scenario is
    read from this node's cache."""
    from hdsumo.data.builtin import ensure_scenarios

    root = item.scenario_root if item.scenario is None else str(materialise(item.scenario).parent)
    (scenario,) = ensure_scenarios([item.rid], item.highd_dir, root)
    files = scenario_files(scenario)
    eligible = _env(root, item.env_kwargs).eligible_egos(item.recording)
    return Prepared(item.recording, [int(e) for e in eligible], files)


def policy_episode(
    env: Any, policy: Any, seed: int, recording: str, ego: int, deterministic: bool
) -> tuple[Trace, dict[str, Any]]:
    """One episode of a policy as the evaluation drives it (its videos too): a policy that can be seeded
    (stochastic acting) is seeded with the episode's seed, so that each episode repeats, and the episode
    rolled out with that seed (:func:`hdsumo.env.rollout.rollout`)."""
    if callable(getattr(policy, "seed", None)):
        policy.seed(seed)
    return rollout(env, policy, seed, recording, ego, deterministic)


def _localised(task: Task) -> Task:
    """A task whose inputs were shipped (Ray), reading them from this node's cache instead."""
    if task.scenario is None:
        return task
    policies = tuple(
        replace(spec, folder=str(materialise(files)))
        for spec, files in zip(task.policies, task.policy_files, strict=True)
    )
    return replace(task, scenario_root=str(materialise(task.scenario).parent), policies=policies)


def _policy(spec: PolicySpec, device: str = "cpu") -> Any:
    """The worker's loaded policy of ``spec`` acting on ``device``, by folder (Ray's are named by their
    content) and device."""
    from hdsumo.agents.common import load_policy

    key = f"{spec.folder}|{device}"
    if key not in STATE.policies:
        STATE.policies[key] = load_policy(spec.folder, device=device)
    return STATE.policies[key]


def run_task(task: Task) -> TaskResult:
    """Run one task's episodes and write them as one part file (Ray: return them)."""
    prepare_worker(task.registered, task.sys_path)
    task = _localised(task)
    specs = {s.label: s for s in task.policies}
    env = _env(task.scenario_root, task.env_kwargs, task.egos_at_once) if specs else None
    humans = [ego for label, ego, _ in task.episodes if label == HUMAN]
    k_human = task.human_frames_per_action
    if humans:  # all at once: egos deciding at the same frame share its snapshot
        STATE.human.load(task.recording, task.scenario_root, humans, k_human)
    rows, failed, km, failures, reported = [], 0, 0.0, [], True
    out_dir = Path(task.out_dir)
    journal = part_path(out_dir, task.recording, task.episodes, "journal-", ".jsonl")
    # Ray tasks keep their rows: the driver writes them (and retries a lost task)
    log = open_journal(journal) if task.out_dir else None
    for (label, ego, k), seed in zip(task.episodes, task.seeds, strict=True):
        t0 = time.perf_counter()
        try:
            if label == HUMAN:
                trace, events = STATE.human.episode(task.recording, ego, task.scenario_root, k_human)
                algo = "human"
            else:
                spec = specs[label]
                policy = _policy(spec, task.device)
                trace, events = policy_episode(env, policy, seed, task.recording, ego, spec.deterministic)
                algo = spec.algo
                km += trace.distance / 1000.0
            wall = time.perf_counter() - t0
            rows.append(episode_row(label, algo, task.recording, ego, seed, k, trace, events, wall))
        except Exception as e:  # noqa: BLE001 - one failed episode must not lose the others
            failed += 1
            error = f"{type(e).__name__}: {e}"
            key = {"policy": label, "recording": task.recording, "ego_id": int(ego), "rollout": k}
            failures.append(key | {"error": error})
            rows.append(failed_row(label, task.recording, ego, k, seed, error))
        if log is None:
            continue
        append_row(log, rows[-1])  # on disk before it is counted: a crash from here on loses only later ones
        reported = PROGRESS.tick() and reported
    part = part_path(out_dir, task.recording, task.episodes, "part-", ".parquet")
    if log is None:
        return TaskResult(len(rows), failed, km, tuple(failures), False, rows=tuple(rows), part=part.name)
    log.close()
    write_part(part, rows)
    journal.unlink()
    return TaskResult(len(rows), failed, km, tuple(failures), reported)
