"""Behaviour cloning: an MLP regresses the expert action (MSE), or classifies it on the discrete grid
(cross-entropy against the grid cell nearest the expert's acceleration).

Action variants: continuous (outputs (a_lon, a_lat) / max_acc in [-1, 1]) and discrete (logits over the grid).
``act(deterministic=False)`` samples the grid cell from the softmax; continuous BC has no noise to sample.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from hdsumo.agents.common import TorchPolicy
from hdsumo.agents.nets import mlp
from hdsumo.agents.offline import OfflineConfig, OfflineTrainer


@dataclass(frozen=True)
class BCConfig(OfflineConfig):
    """:class:`~hdsumo.agents.offline.OfflineConfig`'s knobs and defaults."""


class BCPolicy(TorchPolicy):
    algo = "bc"
    config_class = BCConfig

    def build_net(self) -> nn.Module:
        discrete = self.action_spec.action_type == "discrete"
        out = self.action_spec.n_discrete if discrete else 2
        return mlp(self.config["obs_dim"], self.config["hidden"], out, self.config["activation"])

    @property
    def samples(self) -> bool:
        return self.action_spec.action_type == "discrete"  # a regression has nothing to sample from

    @torch.no_grad()
    def _act(self, obs: np.ndarray, deterministic: bool) -> np.ndarray:
        out = self.net(self.tensor(obs)).cpu()  # sampled on the CPU, with the policy's generator
        if self.action_spec.action_type == "continuous":
            return out.clamp(-1.0, 1.0).numpy().astype(np.float32)
        if deterministic:
            return out.argmax(dim=1).numpy().astype(np.int64)
        return self.draw(out.softmax(dim=1)).numpy().astype(np.int64)


class BCTrainer(OfflineTrainer):
    algo = "bc"
    config_class = BCConfig
    policy_class = BCPolicy
    budget_cost = 1.0  # the unit

    def targets(self, acc: np.ndarray) -> np.ndarray:
        if self.data.action_spec.action_type == "discrete":
            return self.data.action_spec.to_env(acc)  # (M,) grid indices
        return super().targets(acc)

    def _loss(self, obs: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        out = self.policy.net(obs)
        if self.data.action_spec.action_type == "discrete":
            return F.cross_entropy(out, target)
        return F.mse_loss(out, target)

    def update(self, obs: torch.Tensor, target: torch.Tensor) -> dict[str, float]:
        loss = self._loss(obs, target)
        self.step(self.optimizer, loss, self.policy.net.parameters())
        return {"loss": loss.item()}

    def losses(self, obs: torch.Tensor, target: torch.Tensor) -> dict[str, float]:
        return {"loss": float(self._loss(obs, target))}
