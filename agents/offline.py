"""The offline learners' shared part: their config base and their epoch loop over the expert pairs.

bc, mdn-bc and gan subclass :class:`OfflineConfig` and :class:`OfflineTrainer`; GAIL, which learns in the
environment, is a :class:`~hdsumo.agents.train.Trainer` of its own.
"""

from __future__ import annotations

import copy
import time
from abc import abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from hdsumo.agents.common import MAX_BATCH_SIZE, MAX_EPOCHS, RunLogger, minibatches
from hdsumo.agents.nets import ACTIVATIONS, check_hidden
from hdsumo.agents.train import Trainer, TrainingData
from hdsumo.common.checks import check_count, check_number


@dataclass(frozen=True)
class OfflineConfig:
    """The knobs every offline (epoch) learner has; algorithms subclass it, adding fields or changing
    defaults."""

    epochs: int = 20  # passes over the expert pairs
    hidden: tuple[int, ...] = (256, 256)  # the policy network's hidden layers
    activation: str = "relu"
    lr: float = 1e-3  # the policy network's
    batch_size: int = 512
    weight_decay: float = 0.0
    max_grad_norm: float = 1.0  # gradient clipping

    def __post_init__(self) -> None:
        object.__setattr__(self, "hidden", check_hidden("hidden", self.hidden))
        object.__setattr__(self, "epochs", check_count("epochs", self.epochs, 0, MAX_EPOCHS))
        object.__setattr__(self, "batch_size", check_count("batch_size", self.batch_size, 1, MAX_BATCH_SIZE))
        if self.activation not in ACTIVATIONS:
            raise ValueError(f"activation must be one of {sorted(ACTIVATIONS)}, got {self.activation!r}")
        for name in ("lr", "max_grad_norm"):
            if not check_number(name, getattr(self, name)) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)!r}")
        check_number("weight_decay", self.weight_decay, 0.0)


class OfflineTrainer(Trainer):
    """Epoch loop over the expert pairs, shared by bc, mdn-bc and gan.

    Subclasses implement :meth:`update` (one minibatch step) and may change :meth:`targets` (what the
    network fits, default the continuous action ``clip(acc / scale, -1, 1)``), :meth:`losses` (held-out
    losses logged each epoch) and :meth:`make_optimizer` (the policy network's, ``self.optimizer``). The
    config is an :class:`OfflineConfig`.
    """

    budget_field = "epochs"

    def __init__(self, config: Any, data: TrainingData, logger: RunLogger, seed: int = 0) -> None:
        super().__init__(config, data, logger, seed)
        self.rng = np.random.default_rng(seed)
        self.optimizer = self.make_optimizer()
        self._epoch_end: tuple[dict[str, Any], dict[str, Any]] | None = None  # see rewind
        # on the device once: every minibatch is then an index into it there
        self.obs = self.policy.tensor(data.normaliser(data.train.obs))
        self.target = self.policy.tensor(self.targets(data.train.actions))
        self.val = None
        if data.val is not None and len(data.val):
            self.val = (
                self.policy.tensor(data.normaliser(data.val.obs)),
                self.policy.tensor(self.targets(data.val.actions)),
            )

    def make_optimizer(self) -> torch.optim.Optimizer:
        """The policy network's optimiser: Adam at ``config.lr`` with ``config.weight_decay``."""
        c = self.config
        return torch.optim.Adam(self.policy.net.parameters(), lr=c.lr, weight_decay=c.weight_decay)

    def targets(self, acc: np.ndarray) -> np.ndarray:
        """Expert accelerations (M, 2) [m/s^2] -> the network's targets, default (M, 2) in [-1, 1]."""
        return np.clip(acc / self.data.action_spec.scale, -1.0, 1.0).astype(np.float32)

    @abstractmethod
    def update(self, obs: torch.Tensor, target: torch.Tensor) -> dict[str, float]:
        """One gradient step on a minibatch (B, OBS_DIM) normalised, (B, ...) targets; returns losses."""

    def losses(self, obs: torch.Tensor, target: torch.Tensor) -> dict[str, float]:
        """Held-out losses, computed without gradients; none by default."""
        return {}

    def fit(self, checkpoint: Callable[[], None]) -> None:
        self._epoch_end = self._snapshot()
        while self.progress < self.budget:
            metrics = self.train_epoch()
            self.progress += 1
            self._epoch_end = self._snapshot()
            checkpoint()
            self.logger.log(self.progress, metrics)

    def train_epoch(self) -> dict[str, float]:
        """One pass over the expert pairs in shuffled minibatches of :meth:`update`; returns the epoch's mean
        training losses (``train/...``), its speed and, with held-out pairs, their losses (``val/...``)."""
        n, batch = len(self.obs), int(self.config.batch_size)
        t0 = time.perf_counter()
        self.policy.net.train()
        totals: dict[str, float] = {}
        counts: dict[str, int] = {}  # samples per loss: not every loss comes every step (gan: g_loss)
        for idx in minibatches(n, batch, self.rng):
            for k, v in self.update(self.obs[idx], self.target[idx]).items():
                totals[k] = totals.get(k, 0.0) + v * len(idx)
                counts[k] = counts.get(k, 0) + len(idx)
        self.policy.net.eval()
        seconds = time.perf_counter() - t0
        metrics = {f"train/{k}": v / counts[k] for k, v in totals.items()}
        metrics["time/samples_per_s"] = n / seconds
        if self.val is not None:
            with torch.no_grad():
                metrics |= {f"val/{k}": v for k, v in self.losses(*self.val).items()}
        return metrics

    def _snapshot(self) -> tuple[dict[str, Any], dict[str, Any]]:
        """Copies of the weights and the trainer state (state dicts hold live tensors)."""
        return copy.deepcopy((self.policy.net.state_dict(), self.state_dict()))

    def rewind(self) -> None:
        """Back to the end of the last finished epoch: a Ctrl-C mid-epoch must not save half an epoch's
        updates (and a shuffle already drawn) under the last finished epoch's progress, or ``--resume``
        would differ from an uninterrupted run."""
        if self._epoch_end is not None:
            weights, state = copy.deepcopy(self._epoch_end)
            self.policy.net.load_state_dict(weights)
            self.load_state_dict(state)

    def state_dict(self) -> dict[str, Any]:
        return super().state_dict() | {
            "rng": self.rng.bit_generator.state,
            "torch_rng": torch.get_rng_state(),
            "optimizers": {k: o.state_dict() for k, o in self.optimizers().items()},
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        self.rng.bit_generator.state = state["rng"]
        torch.set_rng_state(state["torch_rng"])
        for k, o in self.optimizers().items():
            o.load_state_dict(state["optimizers"][k])

    def optimizers(self) -> dict[str, torch.optim.Optimizer]:
        """The optimisers to checkpoint, by name."""
        return {"policy": self.optimizer}

    def step(self, optimizer: torch.optim.Optimizer, loss: torch.Tensor, params) -> None:
        """Backward, clip the gradient norm to ``config.max_grad_norm``, step."""
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(params, self.config.max_grad_norm)
        optimizer.step()
