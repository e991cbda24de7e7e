"""What every hdsumo driver shares: the :class:`Policy` interface, observation normalisation, checkpoint
I/O and loading a saved policy by its ``algo`` (:mod:`hdsumo.agents.registry`).

A policy acts on raw environment observations (shape (OBS_DIM,) or (B, OBS_DIM)); it normalises them with
the statistics saved beside its weights and returns actions the environment it was trained for accepts:
``(2,)``/``(B, 2)`` float32 in [-1, 1] for the continuous variant, ``int``/``(B,)`` int64 grid indices for the
discrete one, every ``frames_per_action`` frames: its :class:`~hdsumo.env.control.ControlConfig` (saved as
``action_spec``). :attr:`Policy.env_kwargs` are the :class:`hdsumo.env.EnvConfig` fields to build that env.

The torch helpers the drivers build on (devices, networks, saving tensors) are :mod:`hdsumo.agents.nets`.
"""

from __future__ import annotations

import json
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import torch
from torch import nn

import hdsumo
from hdsumo.agents.nets import WEIGHTS_FILE, load_torch, resolve_device, save_torch
from hdsumo.agents.registry import POLICIES
from hdsumo.common.atomic import write_text
from hdsumo.common.checks import check_count
from hdsumo.common.deprecation import moved_attributes
from hdsumo.common.paths import file_inside, finite_json
from hdsumo.env.control import ControlConfig
from hdsumo.env.observation import OBS_DIM

if TYPE_CHECKING:
    from hdsumo.data.dataset import ExpertDataset

POLICY_FILE = "policy.json"

# Bounds of the training sizes that a config (--config JSON, a protocol) sets: checked before any work
# starts, so that a typo is refused by name. Generous: the defaults are batches of 256 to 512 pairs. The
# networks' bounds are hdsumo.agents.nets's.
MAX_BATCH_SIZE = 65_536  # pairs per minibatch: 128x the largest default
MAX_EPOCHS = 10_000  # passes over the expert pairs (or PPO's per iteration, BC warm start's): defaults 5-20


@dataclass(frozen=True)
class Normaliser:
    """Per-feature standardisation, ``(obs - mean) / std``; arrays of shape (OBS_DIM,)."""

    mean: np.ndarray
    std: np.ndarray

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return ((np.asarray(obs, dtype=np.float32) - self.mean) / self.std).astype(np.float32)

    def to_dict(self) -> dict[str, list[float]]:
        return {"mean": np.asarray(self.mean).tolist(), "std": np.asarray(self.std).tolist()}

    @classmethod
    def from_dict(cls, d: dict[str, list[float]]) -> Normaliser:
        return cls(np.asarray(d["mean"], dtype=np.float32), np.asarray(d["std"], dtype=np.float32))

    @classmethod
    def from_dataset(cls, dataset: ExpertDataset) -> Normaliser:
        return cls(dataset.obs_mean.astype(np.float32), dataset.obs_std.astype(np.float32))


ActionSpec = ControlConfig
"""The name policies, tests and saved folders (``policy.json``'s ``action_spec``) know the control by."""


class Policy(ABC):
    """A trained driver: the interface every driver, built in or a plugin's (``docs/drivers.md``), provides.

    A subclass provides:

    * ``algo`` (class attribute): its name, as ``policy.json``, ``--algo`` and protocols write it; a
      plugin's is its entry point's name in the ``hdsumo.drivers`` group.
    * :meth:`_act`: normalised observations (B, OBS_DIM = 46) float32 -> environment actions, (B, 2)
      float32 in [-1, 1] (acceleration / ``action_spec.scale``, (a_lon, a_lat)) for continuous control or
      (B,) int64 indices into ``action_spec.grid`` for discrete control; ``action_spec.to_env`` turns
      accelerations (B, 2) [m/s^2] into either.
    * :meth:`_save_weights` / :meth:`_load_weights`: its learned state, in files of its own beside
      ``policy.json`` (which :meth:`save` writes); ``_load_weights`` runs on a fresh instance built from the
      saved config, reads only files inside ``directory`` and nothing that executes code (no pickle: run
      folders travel between people).
    * optionally :attr:`samples` (False for a driver that acts the same either way), :meth:`seed` (the
      evaluation seeds every episode) and :meth:`saved_files` (the files evaluations fingerprint).

    :meth:`act` is what callers use: raw observations (OBS_DIM,) or (B, OBS_DIM), normalised here with
    :attr:`normaliser`, one decision every ``action_spec.frames_per_action`` frames.

    Args:
        config: the algorithm's resolved configuration (JSON-serialisable), saved with the weights.
        normaliser: observation statistics of the training data.
        action_spec: the environment actions the policy emits and their interval. ``policy.json`` keeps the
            interval in ``config["frames_per_action"]`` (where hdsumo always saved it): given there, it
            replaces the control's; otherwise a control's other than the default is written there.
    """

    algo: ClassVar[str] = ""
    device: torch.device = torch.device("cpu")  # where it acts (:meth:`to`); built and loaded on the CPU

    def __init__(self, config: dict[str, Any], normaliser: Normaliser, action_spec: ControlConfig) -> None:
        self.config = dict(config)
        self.normaliser = normaliser
        if "frames_per_action" in self.config:
            action_spec = replace(action_spec, frames_per_action=self.config["frames_per_action"])
        elif action_spec.frames_per_action != ControlConfig.frames_per_action:
            self.config["frames_per_action"] = action_spec.frames_per_action
        self.action_spec = action_spec

    @property
    def env_kwargs(self) -> dict[str, Any]:
        """:class:`hdsumo.env.EnvConfig` overrides for the environment this policy acts in."""
        return self.action_spec.env_kwargs

    @abstractmethod
    def _act(self, obs: np.ndarray, deterministic: bool) -> np.ndarray:
        """Normalised observations (B, OBS_DIM) -> environment actions, (B, 2) float32 or (B,) int64."""

    @property
    def samples(self) -> bool:
        """Whether ``act(deterministic=False)`` draws from a distribution; a policy that acts the same either
        way is evaluated as deterministic (one rollout per ego, its distribution a point)."""
        return True

    def to(self, device: str | torch.device) -> Policy:
        """Act on ``device`` ("auto", "cpu", "cuda", "cuda:N" or a :class:`torch.device`); returns the policy.
        Observations still come in and actions go out as numpy arrays. A policy without a network acts in
        numpy whatever it is told, after checking the name."""
        self.device = resolve_device(device)
        return self

    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        """Actions for raw observations of shape (OBS_DIM,) or (B, OBS_DIM)."""
        obs = np.asarray(obs, dtype=np.float32)
        single = obs.ndim == 1
        actions = self._act(self.normaliser(obs.reshape(1, -1) if single else obs), deterministic)
        return actions[0] if single else actions

    def saved_files(self, directory: Path) -> list[str]:
        """Names of the files in ``directory`` that :meth:`load` reads (evaluations fingerprint them); by
        default every file there, as :meth:`_load_weights` may read any."""
        return sorted(p.name for p in Path(directory).iterdir() if p.is_file())

    def seed(self, seed: int) -> None:  # noqa: B027 - optional hook: a deterministic driver has no RNG
        """Reseed the policy's own random draws (called at every episode start by the evaluation)."""

    @abstractmethod
    def _save_weights(self, directory: Path) -> None:
        """Write the learned state into ``directory`` (it exists); ``policy.json`` is :meth:`save`'s."""

    @abstractmethod
    def _load_weights(self, directory: Path) -> None:
        """Read what :meth:`_save_weights` wrote; raise ValueError naming a file that does not fit."""

    def save(self, directory: Path | str) -> Path:
        """Write ``policy.json`` (algo, config, normaliser, control as ``action_spec``, version) and the
        weights."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        self._save_weights(directory)
        meta = {
            "algo": self.algo,
            "config": self.config,
            "normaliser": self.normaliser.to_dict(),
            # without the interval, which config holds: a policy saves the bytes it always saved (results
            # folders fingerprint policy.json)
            "action_spec": {k: v for k, v in asdict(self.action_spec).items() if k != "frames_per_action"},
            "hdsumo_version": hdsumo.__version__,
        }
        write_text(directory / POLICY_FILE, json.dumps(meta, indent=2))
        return directory

    @classmethod
    def load(cls, directory: Path | str) -> Policy:
        """Raises ValueError naming the file that is unreadable or disagrees with the other."""
        directory = Path(directory)
        meta_file = directory / POLICY_FILE
        meta = read_policy_json(meta_file)
        try:
            normaliser = Normaliser.from_dict(meta["normaliser"])
            if normaliser.mean.shape != (OBS_DIM,) or normaliser.std.shape != (OBS_DIM,):
                raise ValueError(
                    f"normaliser: mean and std must hold {OBS_DIM} numbers each (the observation's "
                    f"features), got shapes {normaliser.mean.shape} and {normaliser.std.shape}"
                )
            if not np.isfinite(normaliser.mean).all() or not (normaliser.std > 0).all():
                # a std of 0 or below divides every observation into NaN or flips it: no driver
                raise ValueError("normaliser: mean must be finite and every std a positive number")
            policy = cls(meta["config"], normaliser, ControlConfig(**meta["action_spec"]))
        except KeyError as err:
            raise ValueError(f"{meta_file}: missing key {err}") from None
        except (TypeError, ValueError) as err:
            raise ValueError(f"{meta_file}: {err}") from None
        policy._load_weights(directory)
        return policy


def register_policy(cls: type[Policy]) -> type[Policy]:
    """Class decorator adding a policy that is not built in to :data:`POLICIES` under its ``algo`` name
    (refusing duplicates)."""
    return POLICIES.register(cls)


def load_policy(directory: Path | str, device: str | torch.device = "cpu") -> Policy:
    """Load any saved policy (its ``policy.json`` names the algorithm), to act on ``device``
    (:func:`hdsumo.agents.nets.resolve_device`; the weights load on the CPU, then move).

    Raises:
        FileNotFoundError: no ``policy.json`` in ``directory``.
        ValueError: the algorithm is unknown, or the device is not one torch has here.
    """
    device = resolve_device(device)  # before any file is read: a bad name fails alone
    directory = Path(directory)
    meta_file = directory / POLICY_FILE
    if not meta_file.is_file():
        raise FileNotFoundError(f"{meta_file}: no saved policy here (train one with `hdsumo train`)")
    algo = read_policy_json(meta_file).get("algo", "")
    try:
        policy_class = POLICIES.resolve(algo)
    except ValueError as err:
        raise ValueError(f"{meta_file}: {err}") from None
    return policy_class.load(directory).to(device)


def read_policy_json(path: Path) -> dict[str, Any]:
    """A ``policy.json`` as a dict; raises ValueError naming the file when it is not a JSON object."""
    try:
        meta = finite_json(path.read_text())
    except ValueError as err:  # also bytes that are not UTF-8
        raise ValueError(f"{path}: not valid JSON ({err})") from None
    if not isinstance(meta, dict):
        raise ValueError(f"{path}: expected a JSON object")
    return meta


class TorchPolicy(Policy):
    """A :class:`Policy` whose weights are one torch module built from its config by :meth:`build_net`.

    Stochastic acting draws from the policy's own generator (:meth:`seed`), so that runs are repeatable.
    """

    config_class: ClassVar[type | None] = None  # the algorithm's config dataclass, whose checks config passes

    def __init__(self, config: dict[str, Any], normaliser: Normaliser, action_spec: ControlConfig) -> None:
        super().__init__(config, normaliser, action_spec)
        self.check_config()
        self.net = self.build_net()
        self.net.eval()
        # on the CPU whatever the device: draws (made there, then moved) repeat across devices
        self.generator = torch.Generator().manual_seed(int(self.config.get("seed", 0)))

    def check_config(self) -> None:
        """Raise ValueError naming the ``config`` key whose type or size builds no usable network, before
        any is built: a policy.json travels between people, and a crafted one must not ask torch for
        gigabytes. Checks the observation size, the seed and the fields of :attr:`config_class` present
        (with that dataclass's own checks and bounds); subclasses add the keys they read besides."""
        c = self.config
        if "obs_dim" in c and (isinstance(c["obs_dim"], bool) or c["obs_dim"] != OBS_DIM):
            raise ValueError(
                f"config.obs_dim must be {OBS_DIM} (the observation's size), got {c['obs_dim']!r}"
            )
        if "seed" in c:
            check_count("config.seed", c["seed"], -(2**63), 2**63 - 1)  # what torch.Generator takes
        if self.config_class is not None:
            known = {f.name for f in fields(self.config_class)}
            try:
                self.config_class(**{k: v for k, v in c.items() if k in known})
            except (TypeError, ValueError) as err:
                raise ValueError(f"config.{err}") from None

    @abstractmethod
    def build_net(self) -> nn.Module:
        """The policy's network(s), freshly initialised on the CPU, shaped by :attr:`config`."""

    def to(self, device: str | torch.device) -> TorchPolicy:
        super().to(device)
        self.net.to(self.device)
        return self

    def tensor(self, array: np.ndarray) -> torch.Tensor:
        """A numpy array (normalised observations, noise) as a tensor on the policy's device."""
        return torch.from_numpy(array).to(self.device)

    def seed(self, seed: int) -> None:
        self.generator.manual_seed(int(seed))

    def draw(self, probs: torch.Tensor) -> torch.Tensor:
        """One index per row of ``probs`` (B, N), drawn on the CPU with the policy's generator: (B,) int64."""
        return torch.multinomial(probs.cpu(), 1, generator=self.generator)[:, 0]

    def saved_files(self, directory: Path) -> list[str]:
        return [POLICY_FILE, WEIGHTS_FILE]

    def _save_weights(self, directory: Path) -> None:
        save_torch(self.net.state_dict(), directory / WEIGHTS_FILE)

    def _load_weights(self, directory: Path) -> None:
        weights = file_inside(directory, WEIGHTS_FILE, directory)
        try:
            self.net.load_state_dict(load_torch(weights))
        except (RuntimeError, TypeError, KeyError) as err:  # other layer names or sizes than policy.json's
            lines = str(err).strip().splitlines()  # torch: a heading line, then one line per mismatch
            detail = lines[min(1, len(lines) - 1)].strip() if lines else type(err).__name__
            raise ValueError(
                f"{weights}: does not fit the network {POLICY_FILE} describes ({detail})"
            ) from None
        self.net.eval()


# ---------------------------------------------------------------------------------------- expert data


def split_by_vehicle(
    dataset: ExpertDataset, fraction: float, seed: int = 0
) -> tuple[ExpertDataset, ExpertDataset]:
    """Split into (rest, held-out) by whole vehicles, about ``fraction`` of them held out.

    Both keep the input's normalisation statistics, so that a model fitted on ``rest`` sees ``held-out``
    as it would at test time.
    """
    from dataclasses import replace

    keys = dataset.recording.astype(np.int64) * 1_000_000 + dataset.vehicle
    vehicles = np.unique(keys)
    rng = np.random.default_rng(seed)
    held = rng.choice(vehicles, size=max(1, int(round(fraction * len(vehicles)))), replace=False)
    mask = np.isin(keys, held)

    def part(m: np.ndarray) -> ExpertDataset:
        rows = {
            k: getattr(dataset, k)[m]
            for k in ("obs", "actions", "episode_starts", "recording", "vehicle", "frame")
        }
        return replace(dataset, **rows)

    return part(~mask), part(mask)


def minibatches(n: int, batch_size: int, rng: np.random.Generator) -> Iterator[np.ndarray]:
    """Shuffled index batches covering ``range(n)`` once; the last one may be smaller."""
    order = rng.permutation(n)
    for start in range(0, n, batch_size):
        yield order[start : start + batch_size]


# ---------------------------------------------------------------------------------------- logging


class RunLogger:
    """Scalars to TensorBoard and to an optional listener (the CLI's progress line).

    Args:
        tb_dir: TensorBoard log folder; None logs nowhere but the listener.
        listener: called as ``listener(step, metrics)`` after every :meth:`log`.
    """

    def __init__(
        self, tb_dir: Path | None = None, listener: Callable[[int, dict[str, float]], None] | None = None
    ) -> None:
        self.tb_dir = tb_dir
        self.listener = listener
        self._writer = None
        if tb_dir is not None:
            from torch.utils.tensorboard import SummaryWriter

            self._writer = SummaryWriter(str(tb_dir))

    def log(self, step: int, metrics: dict[str, float]) -> None:
        """Record ``metrics`` (names like ``train/loss``) at ``step`` (epoch or environment step)."""
        if self._writer is not None:
            for name, value in metrics.items():
                self._writer.add_scalar(name, float(value), step)
            self._writer.flush()
        if self.listener is not None:
            self.listener(step, metrics)

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None


# the torch helpers (devices, networks, saving tensors) moved to hdsumo.agents.nets in 0.3
__getattr__ = moved_attributes(
    __name__,
    dict.fromkeys(
        (
            "MAX_HIDDEN_LAYERS",
            "MAX_LAYER_WIDTH",
            "check_hidden",
            "DEVICE_NAMES",
            "check_device",
            "on_cpu",
            "ACTIVATIONS",
            "mlp",
            "first_line",
        ),
        "hdsumo.agents.nets",
    ),
)
