"""What an evaluation (:func:`hdsumo.eval.evaluate.evaluate`) evaluates, before any worker starts: its
configuration (:class:`EvalConfig`, checked against the bounds of its sizes), the policies' specs (each loaded
once, checked and fingerprinted), and the plan's seeds and egos.

Every episode's result depends only on (policy, recording, ego, rollout, seed): ego selection and environment
seeds are derived from them with a stable hash (:func:`episode_seed`), never from the order in which
workers pick up tasks.
"""

from __future__ import annotations

import zlib
from collections.abc import Collection, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hdsumo.common.checks import check_count
from hdsumo.common.defaults import EGOS_PER_RECORDING
from hdsumo.common.errors import EvaluationError
from hdsumo.common.paths import SCENARIO_ROOT, fingerprint, finite_json
from hdsumo.data.backends import BACKENDS
from hdsumo.datatypes.scenario import check_recording_ids, recording_name
from hdsumo.env.config import EnvConfig, check_traffic
from hdsumo.env.ego import MAX_EGOS_AT_ONCE
from hdsumo.eval.metrics import HUMAN
from hdsumo.eval.results import PolicySpec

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
    # where the policies act (hdsumo.agents.nets.resolve_device), resolved by each worker: "auto" is CUDA
    # on a worker that sees a GPU. cpu by default: the results of any machine, bit for bit.
    device: str = "cpu"

    @property
    def sampling(self) -> tuple[str, ...]:
        """The policy folders that sample their actions: all of them unless ``deterministic``, else those in
        ``stochastic``."""
        return self.stochastic if self.deterministic else self.policies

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
        from hdsumo.agents.nets import check_device  # torch: only once a config is made

        object.__setattr__(self, "device", check_device(self.device))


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
