"""Training runs: the :class:`Trainer` interface, validation, and the run folder.

A run folder (``runs/NAME``) holds::

    config.json            resolved run and algorithm config, hdsumo version
    policy.json, weights.pt the policy (:meth:`Policy.save`, normaliser inside): ``load_policy(run_dir)``
    trainer_state.pt       optimisers, progress and RNG state for ``--resume`` (GAIL: and PPO's), tensors only
    tb/                    TensorBoard event files
    validation.json        held-out summary: offline action errors, closed-loop episodes

Every algorithm module defines a frozen config dataclass, a :class:`~hdsumo.agents.common.Policy` and a
:class:`Trainer` (offline learners: those of :mod:`hdsumo.agents.offline`), named in
:data:`hdsumo.agents.registry.BUILTIN`. The checkpoint is rewritten after every epoch (offline learners) or
PPO iteration (GAIL), and on Ctrl-C, so that an interrupted run leaves a loadable policy.
"""

from __future__ import annotations

import json
import shutil
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any, ClassVar

import torch

import hdsumo
from hdsumo.agents.common import (
    POLICY_FILE,
    WEIGHTS_FILE,
    Normaliser,
    Policy,
    RunLogger,
    load_torch,
    resolve_device,
    save_torch,
)
from hdsumo.agents.nets import check_device, first_line
from hdsumo.agents.registry import TRAINERS
from hdsumo.agents.validation import action_errors, closed_loop
from hdsumo.common.atomic import write_text
from hdsumo.common.checks import check_count
from hdsumo.common.defaults import TRAIN_RECORDINGS, VAL_RECORDINGS, recording_spec
from hdsumo.common.paths import SCENARIO_ROOT, finite_json
from hdsumo.data.dataset import DatasetConfig, ExpertDataset, load_expert_data
from hdsumo.datatypes.scenario import check_recording_ids
from hdsumo.env.config import EnvConfig
from hdsumo.env.control import ControlConfig
from hdsumo.env.observation import OBS_DIM

# Bounds of the run fields (the algorithms' own are beside their configs and in agents.common)
MAX_VAL_EPISODES = 10_000  # closed-loop held-out episodes (default 10): hours of SUMO already
MAX_THREADS = 256  # torch intra-op threads

CONFIG_FILE = "config.json"
STATE_FILE = "trainer_state.pt"
VALIDATION_FILE = "validation.json"
TB_DIR = "tb"
BEFORE_CHECKPOINT = (CONFIG_FILE, TB_DIR, POLICY_FILE, WEIGHTS_FILE)
"""What a run folder holds until its first checkpoint (:data:`STATE_FILE`) is complete."""


@dataclass(frozen=True)
class TrainConfig:
    """What a run trains on; the algorithm's own knobs are in its config (``BCConfig``, ...)."""

    algo: str
    train_recordings: tuple[int, ...] = TRAIN_RECORDINGS  # highD recording ids
    val_recordings: tuple[int, ...] = VAL_RECORDINGS  # held out (disjoint from TEST_RECORDINGS); () skips
    highd_dir: str | None = None  # None: $HDSUMO_HIGHD_DIR, else the built-in recordings
    scenario_root: str = SCENARIO_ROOT
    action_type: str = ControlConfig.action_type  # "continuous" | "discrete" (the env's action variants)
    discrete_grid: str = "fitted"  # discrete: a grid "fitted" to the expert labels, or the env's "fixed" one
    expert_classes: tuple[str, ...] = ("Car",)  # whose state-action pairs are imitated (egos are cars)
    frames_per_action: int = ControlConfig.frames_per_action  # [frames] decision interval
    seed: int = 0
    val_episodes: int = 10  # closed-loop episodes on the held-out recordings (0: none)
    threads: int | None = None  # torch intra-op threads; None: the learner's own (Trainer.threads)
    # torch's device (resolve_device): "cpu", "cuda", "cuda:N" or "auto" (CUDA when torch sees one). Like the
    # folders, this machine's: --resume trains on the caller's. Bit-for-bit repeatable on the CPU only.
    device: str = "cpu"

    def __post_init__(self) -> None:
        for name in ("train_recordings", "val_recordings"):
            object.__setattr__(self, name, check_recording_ids(name, getattr(self, name)))
        object.__setattr__(self, "expert_classes", tuple(str(c) for c in self.expert_classes))
        object.__setattr__(self, "device", check_device(self.device))  # run_training checks it exists
        if self.discrete_grid not in ("fitted", "fixed"):
            raise ValueError(f"discrete_grid must be 'fitted' or 'fixed', got {self.discrete_grid!r}")
        if not self.train_recordings:
            raise ValueError("train_recordings must name at least one recording")
        if overlap := set(self.train_recordings) & set(self.val_recordings):
            raise ValueError(f"validation recordings {sorted(overlap)} are also training recordings")
        ControlConfig(self.action_type, frames_per_action=self.frames_per_action)  # validates both
        DatasetConfig(classes=self.expert_classes)  # validates the classes
        if self.threads is not None and (not isinstance(self.threads, int) or self.threads < 1):
            raise ValueError(f"threads must be >= 1, got {self.threads!r}")
        check_count("threads", self.threads or 1, 1, MAX_THREADS)
        check_count("val_episodes", self.val_episodes, 0, MAX_VAL_EPISODES)


@dataclass
class TrainingData:
    """What a trainer is given.

    Attributes:
        train: expert pairs of the training recordings.
        val: expert pairs of the held-out recordings, or None.
        normaliser: observation statistics of ``train``.
        action_spec: the environment actions the policy emits, and their interval.
        env_config: the environment over the training scenarios (for env-based learners).
        device: where the networks and batches live (a trainer of a plugin that ignores it trains on the
            CPU, as before devices existed).
    """

    train: ExpertDataset
    val: ExpertDataset | None
    normaliser: Normaliser
    action_spec: ControlConfig
    env_config: EnvConfig
    device: torch.device = torch.device("cpu")


class Trainer(ABC):
    """One algorithm's training procedure: the interface every trainer, built in or a plugin's
    (``docs/drivers.md``), provides. Subclasses set the class attributes and implement :meth:`fit`.

    ``run_training`` builds it as ``cls(config, data, logger, seed)``: ``config`` is a ``config_class``
    instance (the protocol's or ``--config``'s fields over its defaults), ``data`` the :class:`TrainingData`
    (expert pairs: ``obs`` (M, 46) float32 raw units, ``actions`` (M, 2) (a_lon, a_lat) [m/s^2]; the
    normaliser and the control the policy is built with). :meth:`make_policy` then builds ``self.policy``
    from :meth:`policy_config`, and :meth:`fit` trains it, calling ``checkpoint()`` (which saves the policy
    and :meth:`state_dict`) whenever it stands at a point ``--resume`` may continue from; ``--resume``
    loads the policy's weights (``_load_weights``) and :meth:`load_state_dict` into a fresh trainer.

    Attributes:
        algo: the ``--algo`` name (also the policy's).
        config_class: the algorithm's frozen config dataclass (JSON-serialisable fields, saved in
            ``config.json`` and the policy's config); it has the ``budget_field``.
        policy_class: the :class:`~hdsumo.agents.common.Policy` it trains.
        budget_field: the config field with the total budget, ``epochs`` (offline: ``hdsumo train --epochs``)
            or ``timesteps`` (environment decisions: ``--timesteps``); protocols' ``[quick]`` sets it.
        action_types: the env action variants the algorithm trains for.
        threads: torch intra-op threads it trains with by default.
        budget_cost: seconds of one budget unit relative to a BC epoch on the same pairs (measured; None:
            not known), so that a study starts its longest runs first (``hdsumo.study.local_training``).
            Read from the class itself: a subclass that does not set it counts as unknown.
        progress: budget spent so far (epochs or environment steps); :meth:`fit` stops at :attr:`budget`.
        device: the torch device it trains on (``data.device``); the policy is moved there.
    """

    algo: ClassVar[str] = ""
    config_class: ClassVar[type]
    policy_class: ClassVar[type[Policy]]
    budget_field: ClassVar[str] = "epochs"
    action_types: ClassVar[tuple[str, ...]] = ("continuous", "discrete")
    threads: ClassVar[int] = 2  # minibatches of hundreds of pairs: both cores of the target machine help
    budget_cost: ClassVar[float | None] = None

    def __init__(self, config: Any, data: TrainingData, logger: RunLogger, seed: int = 0) -> None:
        if data.action_spec.action_type not in self.action_types:
            raise ValueError(f"{self.algo} does not train for {data.action_spec.action_type!r} actions")
        self.config = config
        self.data = data
        self.logger = logger
        self.seed = seed
        self.progress = 0
        self.device = data.device
        torch.manual_seed(seed)
        self.policy: Any = self.make_policy().to(self.device)  # the policy_class's (offline: its .net)

    @property
    def budget(self) -> int:
        return int(getattr(self.config, self.budget_field))

    def policy_config(self) -> dict[str, Any]:
        """The policy's saved config: the algorithm's plus what acting needs."""
        return asdict(self.config) | {
            "obs_dim": OBS_DIM,
            "frames_per_action": self.data.action_spec.frames_per_action,  # where policy.json keeps it
            "seed": self.seed,
        }

    def make_policy(self) -> Policy:
        return self.policy_class(self.policy_config(), self.data.normaliser, self.data.action_spec)

    @abstractmethod
    def fit(self, checkpoint: Callable[[], None]) -> None:
        """Train until :attr:`progress` reaches :attr:`budget`, calling ``checkpoint()`` regularly."""

    def state_dict(self) -> dict[str, Any]:
        """Everything but the policy weights that ``--resume`` needs."""
        return {"progress": self.progress}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.progress = int(state["progress"])

    def save_state(self, directory: Path) -> None:
        save_torch(self.state_dict(), directory / STATE_FILE)

    def load_state(self, directory: Path) -> None:
        self.policy._load_weights(directory)
        try:
            self.load_state_dict(load_torch(directory / STATE_FILE))
        except (KeyError, TypeError, RuntimeError, AttributeError) as err:  # tensors, not this trainer's
            reason = f"not a {self.algo} trainer state ({first_line(err)})"
            raise ValueError(f"{directory / STATE_FILE}: {reason}") from None

    def validate(self, dataset: ExpertDataset) -> dict[str, float]:
        """Algorithm-specific held-out figures (e.g. the MDN's NLL); none by default."""
        return {}

    def rewind(self) -> None:  # noqa: B027 - optional hook: online learners checkpoint where they stand
        """Go back to the last consistent state before the Ctrl-C checkpoint (default: stay)."""

    def close(self) -> None:  # noqa: B027 - optional hook: offline learners hold nothing
        """Release environments and workers (idempotent)."""


def register_trainer(cls: type[Trainer]) -> type[Trainer]:
    """Class decorator adding a trainer that is not built in to :data:`TRAINERS` under its ``algo`` name
    (refusing duplicates)."""
    return TRAINERS.register(cls)


def get_trainer(algo: str) -> type[Trainer]:
    """The trainer of ``algo``; raises ValueError naming the known ones."""
    return TRAINERS.resolve(algo)


def make_config(config_class: type, overrides: dict[str, Any]) -> Any:
    """``config_class(**overrides)``, refusing unknown fields by name."""
    known = {f.name for f in fields(config_class)}
    if unknown := sorted(set(overrides) - known):
        raise ValueError(f"unknown {config_class.__name__} field(s) {unknown} (known: {sorted(known)})")
    try:
        return config_class(**overrides)
    except TypeError as err:  # a value of the wrong type compared with a bound (a --config JSON's string)
        raise ValueError(f"{config_class.__name__}: {err}") from None


# ---------------------------------------------------------------------------------------- runs


def env_config_for(
    cfg: TrainConfig, recordings: Sequence[int], action_spec: ControlConfig | None = None
) -> EnvConfig:
    """The environment over the given recordings' scenarios, controlled by ``action_spec`` (None: the
    run's action variant with the default ranges and grid)."""
    from hdsumo.datatypes.scenario import scenario_dir

    control = action_spec or ControlConfig(cfg.action_type, frames_per_action=cfg.frames_per_action)
    return EnvConfig(
        scenarios=tuple(scenario_dir(Path(cfg.scenario_root), r).name for r in recordings),
        scenario_root=str(cfg.scenario_root),
        control=control,
    )


def expert_data(
    cfg: TrainConfig, workers: int = 1, backend: str = "local", ray_address: str | None = None
) -> tuple[ExpertDataset, ExpertDataset | None]:
    """The run's (training, held-out) expert pairs, converting missing scenarios; each recording's pairs
    computed by a worker of ``backend`` when ``workers`` > 1 or on Ray (the same arrays)."""

    def build(ids: Sequence[int]) -> ExpertDataset:
        args = (ids, cfg.highd_dir, cfg.scenario_root, cfg.frames_per_action, cfg.expert_classes)
        return load_expert_data(
            *args, workers=min(workers, len(ids)), backend=backend, ray_address=ray_address
        )

    return build(cfg.train_recordings), build(cfg.val_recordings) if cfg.val_recordings else None


def action_spec_for(cfg: TrainConfig, train: ExpertDataset) -> ControlConfig:
    """The run's control: continuous, the env's fixed grid, or a grid fitted to ``train``'s labels; at the
    run's interval."""
    if cfg.action_type == "discrete" and cfg.discrete_grid == "fitted":
        return ControlConfig.fitted(train.actions, frames_per_action=cfg.frames_per_action)
    return ControlConfig(cfg.action_type, frames_per_action=cfg.frames_per_action)


def read_run_config(out: Path) -> tuple[TrainConfig, dict[str, Any]]:
    """The run config and the algorithm config fields saved in ``out/config.json``."""
    path = out / CONFIG_FILE
    try:
        saved = finite_json(path.read_text())
        return TrainConfig(**saved["run"]), dict(saved["algo"])
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise ValueError(f"{path}: not a run config ({type(err).__name__}: {err})") from None


def never_checkpointed(out: Path) -> bool:
    """Whether ``out`` holds a run that stopped before its first checkpoint (killed, a full disk): a run's
    config.json and nothing but what a run writes before that checkpoint (and the temporaries of those
    writes). Nothing in it is worth keeping; anything else (a checkpoint, a finished run, a folder that is
    not a run's) is."""
    try:
        saved = json.loads((out / CONFIG_FILE).read_text())
    except (OSError, ValueError):
        return False
    if not isinstance(saved, dict) or not {"run", "algo"} <= set(saved):
        return False  # someone else's config.json
    return all(
        p.name in BEFORE_CHECKPOINT or (p.name.startswith(".") and ".tmp" in p.name) for p in out.iterdir()
    )


def run_training(
    cfg: TrainConfig,
    algo_overrides: dict[str, Any],
    out: Path | str,
    resume: bool = False,
    listener: Callable[[int, dict[str, float]], None] | None = None,
    status: Callable[[str], None] = print,
    expert: tuple[ExpertDataset, ExpertDataset | None] | None = None,
    on_checkpoint: Callable[[], None] | None = None,
) -> dict[str, Any]:
    """Train ``cfg.algo`` into the run folder ``out`` and validate it; returns the validation summary.

    Args:
        cfg: the run config; with ``resume`` only its machine-local paths (``highd_dir``,
            ``scenario_root``) are used, never those the run folder's config.json names.
        algo_overrides: algorithm config fields; with ``resume`` they update the saved ones (e.g. a larger
            ``epochs`` budget, which counts from the run's start).
        out: the run folder.
        resume: continue the run saved in ``out`` from its last checkpoint.
        listener: receives every logged ``(step, metrics)`` (the CLI's progress display).
        status: receives one-line status messages.
        expert: the (training, held-out) expert pairs, already built as ``cfg`` says (a study builds them
            once for all its runs); None builds them here.
        on_checkpoint: called after each checkpoint is written to ``out`` (a Ray training job sends it to
            the driver from there, see :mod:`hdsumo.study.ray_training`).

    Raises:
        FileExistsError: ``out`` holds a run and ``resume`` is False (a run that stopped before its first
            checkpoint is removed and started over).
        FileNotFoundError: ``resume`` without a run in ``out``.
        ValueError: bad configuration.
        KeyboardInterrupt: after writing a checkpoint.
    """
    out = Path(out)
    algo_fields: dict[str, Any] = {}
    if resume:
        if not (out / STATE_FILE).is_file():
            raise FileNotFoundError(
                f"{out}: no checkpoint to resume (no {STATE_FILE}); run it again without --resume to start it"
            )
        saved, algo_fields = read_run_config(out)
        # a run folder may come from elsewhere: the folders it reads and writes, and the device, are this
        # caller's
        cfg = replace(saved, highd_dir=cfg.highd_dir, scenario_root=cfg.scenario_root, device=cfg.device)
    elif never_checkpointed(out):
        shutil.rmtree(out)  # nothing in it to keep: start over
    elif (out / CONFIG_FILE).exists():
        raise FileExistsError(f"{out} already holds a run: pass --resume, or choose another --out")
    trainer_cls = get_trainer(cfg.algo)
    if cfg.action_type not in trainer_cls.action_types:  # before minutes of expert data (catk-bc: discrete)
        raise ValueError(
            f"action_type: {cfg.algo} trains for {' or '.join(trainer_cls.action_types)} actions, "
            f"got {cfg.action_type!r} (--action-type)"
        )
    algo_cfg = make_config(trainer_cls.config_class, algo_fields | algo_overrides)
    device = resolve_device(cfg.device)  # before the expert data: no CUDA here fails at once
    torch.set_num_threads(cfg.threads or trainer_cls.threads)

    t0 = time.perf_counter()
    if expert is None:
        status(f"building expert data from recordings {recording_spec(cfg.train_recordings)} ...")
        train, val = expert_data(cfg)
    else:
        train, val = expert
    data_seconds = time.perf_counter() - t0
    status(f"{len(train)} training pairs, {len(val) if val else 0} held-out pairs ({data_seconds:.1f} s)")
    data = TrainingData(
        train=train,
        val=val,
        normaliser=Normaliser.from_dataset(train),
        action_spec=(spec := action_spec_for(cfg, train)),
        env_config=env_config_for(cfg, cfg.train_recordings, spec),
        device=device,
    )

    out.mkdir(parents=True, exist_ok=True)
    config_json = {"run": asdict(cfg), "algo": asdict(algo_cfg), "hdsumo_version": hdsumo.__version__}
    logger = RunLogger(out / TB_DIR, listener)
    trainer = trainer_cls(algo_cfg, data, logger, cfg.seed)
    try:
        if resume:
            trainer.load_state(out)
            status(f"resuming at {trainer.progress}/{trainer.budget} {trainer.budget_field}")
        write_text(out / CONFIG_FILE, json.dumps(config_json, indent=2))

        def checkpoint() -> None:
            trainer.policy.save(out)
            trainer.save_state(out)
            if on_checkpoint is not None:
                on_checkpoint()

        t1 = time.perf_counter()
        try:
            trainer.fit(checkpoint)
        except KeyboardInterrupt:
            trainer.rewind()
            checkpoint()
            status(f"interrupted: checkpoint at {trainer.progress} {trainer.budget_field} in {out}")
            raise
        checkpoint()
        train_seconds = time.perf_counter() - t1
    finally:
        trainer.close()
        logger.close()

    summary: dict[str, Any] = {
        "algo": cfg.algo,
        "progress": {trainer.budget_field: trainer.progress},
        "data_seconds": data_seconds,
        "train_seconds": train_seconds,
        "device": str(device),
        "hdsumo_version": hdsumo.__version__,
    }
    if val is not None and len(val):
        summary["offline"] = action_errors(
            trainer.policy, val, train.actions.mean(axis=0)
        ) | trainer.validate(val)
        if cfg.val_episodes:
            status(f"driving {cfg.val_episodes} held-out episodes ...")
            summary["closed_loop"] = closed_loop(
                trainer.policy, env_config_for(cfg, cfg.val_recordings, spec), cfg.val_episodes, cfg.seed
            )
    write_text(out / VALIDATION_FILE, json.dumps(summary, indent=2))
    return summary
