"""What every hdsumo driver shares: the :class:`Policy` interface, observation normalisation, the action
mapping to the environment, checkpoint I/O and the ``--algo`` registry.

A policy acts on raw environment observations (shape (OBS_DIM,) or (B, OBS_DIM)); it normalises them with
the statistics saved beside its weights and returns actions the environment it was trained for accepts:
``(2,)``/``(B, 2)`` float32 in [-1, 1] for the continuous variant, ``int``/``(B,)`` int64 grid indices for the
discrete one. :attr:`Policy.env_kwargs` are the :class:`hdsumo.env.EnvConfig` fields to build that env.
"""

from __future__ import annotations

import json
from abc import ABC, abstractmethod
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

import hdsumo

POLICY_FILE = "policy.json"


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


@dataclass(frozen=True)
class ActionSpec:
    """How accelerations [m/s^2] become environment actions (mirrors the env's action fields)."""

    action_type: str = "continuous"  # "continuous" | "discrete"
    max_acc_lon: float = 4.0  # [m/s^2]
    max_acc_lat: float = 1.5  # [m/s^2]
    discrete_acc_lon: tuple[float, ...] = (-4.0, -2.0, -1.0, 0.0, 1.0, 2.0)  # [m/s^2]
    discrete_acc_lat: tuple[float, ...] = (-1.0, 0.0, 1.0)  # [m/s^2]

    def __post_init__(self) -> None:
        if self.action_type not in ("continuous", "discrete"):
            raise ValueError(f"action_type must be 'continuous' or 'discrete', got {self.action_type!r}")
        object.__setattr__(self, "discrete_acc_lon", tuple(float(v) for v in self.discrete_acc_lon))
        object.__setattr__(self, "discrete_acc_lat", tuple(float(v) for v in self.discrete_acc_lat))

    @property
    def env_kwargs(self) -> dict[str, Any]:
        return asdict(self)

    def to_env(self, acc: np.ndarray) -> np.ndarray:
        """Accelerations (B, 2) [m/s^2] -> continuous actions (B, 2) in [-1, 1] or grid indices (B,)."""
        acc = np.asarray(acc, dtype=np.float64).reshape(-1, 2)
        if self.action_type == "continuous":
            scale = np.array([self.max_acc_lon, self.max_acc_lat])
            return np.clip(acc / scale, -1.0, 1.0).astype(np.float32)
        i = np.abs(acc[:, :1] - np.array(self.discrete_acc_lon)[None]).argmin(axis=1)
        j = np.abs(acc[:, 1:] - np.array(self.discrete_acc_lat)[None]).argmin(axis=1)
        return (i * len(self.discrete_acc_lat) + j).astype(np.int64)

    def grid(self) -> np.ndarray:
        """Accelerations of the discrete actions, shape (n, 2), in index order."""
        lon, lat = np.meshgrid(self.discrete_acc_lon, self.discrete_acc_lat, indexing="ij")
        return np.stack([lon.ravel(), lat.ravel()], axis=1)


class Policy(ABC):
    """A trained driver. Subclasses set :attr:`algo` and implement :meth:`_act`, :meth:`_save_weights`
    and :meth:`_load_weights`.

    Args:
        config: the algorithm's resolved configuration (JSON-serialisable), saved with the weights.
        normaliser: observation statistics of the training data.
        action_spec: the environment actions the policy emits.
    """

    algo: ClassVar[str] = ""

    def __init__(self, config: dict[str, Any], normaliser: Normaliser, action_spec: ActionSpec) -> None:
        self.config = dict(config)
        self.normaliser = normaliser
        self.action_spec = action_spec

    @property
    def env_kwargs(self) -> dict[str, Any]:
        """:class:`hdsumo.env.EnvConfig` overrides for the environment this policy acts in."""
        return self.action_spec.env_kwargs

    @abstractmethod
    def _act(self, obs: np.ndarray, deterministic: bool) -> np.ndarray:
        """Normalised observations (B, OBS_DIM) -> environment actions, (B, 2) float32 or (B,) int64."""

    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        """Actions for raw observations of shape (OBS_DIM,) or (B, OBS_DIM)."""
        obs = np.asarray(obs, dtype=np.float32)
        single = obs.ndim == 1
        actions = self._act(self.normaliser(obs.reshape(1, -1) if single else obs), deterministic)
        return actions[0] if single else actions

    @abstractmethod
    def _save_weights(self, directory: Path) -> None: ...

    @abstractmethod
    def _load_weights(self, directory: Path) -> None: ...

    def save(self, directory: Path | str) -> Path:
        """Write ``policy.json`` (algo, config, normaliser, action spec, version) and the weights."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        self._save_weights(directory)
        meta = {
            "algo": self.algo,
            "config": self.config,
            "normaliser": self.normaliser.to_dict(),
            "action_spec": asdict(self.action_spec),
            "hdsumo_version": hdsumo.__version__,
        }
        tmp = directory / (POLICY_FILE + ".tmp")
        tmp.write_text(json.dumps(meta, indent=2))
        tmp.replace(directory / POLICY_FILE)
        return directory

    @classmethod
    def load(cls, directory: Path | str) -> Policy:
        directory = Path(directory)
        meta = json.loads((directory / POLICY_FILE).read_text())
        policy = cls(
            meta["config"], Normaliser.from_dict(meta["normaliser"]), ActionSpec(**meta["action_spec"])
        )
        policy._load_weights(directory)
        return policy


POLICIES: dict[str, type[Policy]] = {}
"""``--algo`` name -> Policy class, filled by :func:`register_policy`."""


def register_policy(cls: type[Policy]) -> type[Policy]:
    """Class decorator adding a policy to :data:`POLICIES` under its ``algo`` name (refusing duplicates)."""
    if not cls.algo or cls.algo in POLICIES:
        raise ValueError(f"policy algo name {cls.algo!r} is empty or registered twice")
    POLICIES[cls.algo] = cls
    return cls


def load_policy(directory: Path | str) -> Policy:
    """Load any saved policy (its ``policy.json`` names the algorithm).

    Raises:
        FileNotFoundError: no ``policy.json`` in ``directory``.
        ValueError: the algorithm is unknown.
    """
    directory = Path(directory)
    meta_file = directory / POLICY_FILE
    if not meta_file.is_file():
        raise FileNotFoundError(f"{meta_file}: no saved policy here (train one with `hdsumo train`)")
    algo = json.loads(meta_file.read_text()).get("algo", "")
    import hdsumo.agents  # noqa: F401 - registers the algorithms

    if algo not in POLICIES:
        raise ValueError(f"{meta_file}: unknown algo {algo!r} (known: {', '.join(sorted(POLICIES))})")
    return POLICIES[algo].load(directory)
