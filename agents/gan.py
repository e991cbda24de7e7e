"""Conditional GAN imitation, offline like BC: a generator G(s, z) -> a against a discriminator D(s, a).

Both train on the expert pairs only (no environment): D tells expert actions from generated ones for the
same states, G learns to fool it. Two variants:

- ``"gan"``: non-saturating GAN (Goodfellow et al. 2014), binary cross-entropy on D's logits.
- ``"wgan-gp"``: Wasserstein critic with gradient penalty (Gulrajani et al. 2017), ``n_critic`` critic
  steps per generator step; steadier on these low-dimensional actions.

Both networks see actions standardised with the expert's statistics: recorded accelerations are small
(std about 0.05 in ``acc / max_acc`` units), and unscaled the two action inputs are drowned by the 46
normalised observation features, so that D learns nothing. Acting returns ``clip(mean + std * G(s, z))``;
``deterministic=True`` uses z = 0 (the prior's mode), ``deterministic=False`` draws z ~ N(0, I).
Action variants: continuous; discrete by snapping the generated acceleration to the nearest grid cell.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from hdsumo.agents.common import TorchPolicy, mlp, register_policy
from hdsumo.agents.train import OfflineTrainer, register_trainer

VARIANTS = ("gan", "wgan-gp")


@dataclass(frozen=True)
class GANConfig:
    epochs: int = 10  # passes over the expert pairs (an epoch costs about 4 BC epochs: two networks)
    variant: str = "gan"  # "gan" | "wgan-gp"
    noise_dim: int = 8  # dimension of z
    hidden: tuple[int, ...] = (256, 256)  # generator
    disc_hidden: tuple[int, ...] = (256, 256)  # discriminator / critic
    activation: str = "relu"
    lr: float = 1e-4  # generator
    disc_lr: float = 1e-3  # a faster critic: a lagging one lets G run away along its gradient
    betas: tuple[float, float] = (0.5, 0.9)  # Adam's, as in the WGAN-GP paper
    batch_size: int = 256
    n_critic: int = 0  # discriminator steps per generator step; 0: 5 for wgan-gp, 1 for gan
    gp_weight: float = 10.0  # lambda of the gradient penalty (wgan-gp)
    max_grad_norm: float = 10.0  # gradient clipping (both networks)

    def __post_init__(self) -> None:
        if self.variant not in VARIANTS:
            raise ValueError(f"variant must be one of {VARIANTS}, got {self.variant!r}")
        object.__setattr__(self, "hidden", tuple(int(h) for h in self.hidden))
        object.__setattr__(self, "disc_hidden", tuple(int(h) for h in self.disc_hidden))
        object.__setattr__(self, "betas", tuple(float(b) for b in self.betas))
        if self.n_critic == 0:
            object.__setattr__(self, "n_critic", 5 if self.variant == "wgan-gp" else 1)
        if self.noise_dim < 1 or self.n_critic < 1 or self.gp_weight < 0:
            raise ValueError("noise_dim >= 1, n_critic >= 1 and gp_weight >= 0 are required")
        if (
            self.epochs < 0
            or self.batch_size < 1
            or min(self.lr, self.disc_lr) <= 0
            or self.max_grad_norm <= 0
        ):
            raise ValueError("epochs >= 0, batch_size >= 1, lr > 0 and max_grad_norm > 0 are required")


@register_policy
class GANPolicy(TorchPolicy):
    """The generator; the discriminator stays with the trainer (it is not needed to act)."""

    algo = "gan"

    def build_net(self) -> nn.Module:
        c = self.config
        return mlp(c["obs_dim"] + c["noise_dim"], c["hidden"], 2, c["activation"])

    def generate(self, obs: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
        """Normalised obs (B, OBS_DIM), noise (B, noise_dim) -> standardised actions (B, 2)."""
        return self.net(torch.cat([obs, z], dim=1))

    @torch.no_grad()
    def _act(self, obs: np.ndarray, deterministic: bool) -> np.ndarray:
        shape = (len(obs), self.config["noise_dim"])
        z = torch.zeros(shape) if deterministic else torch.randn(shape, generator=self.generator)
        y = self.generate(torch.from_numpy(obs), z).numpy()
        y = np.asarray(self.config["action_mean"]) + np.asarray(self.config["action_std"]) * y
        return self.action_spec.to_env(y * self.action_spec.scale)


@register_trainer
class GANTrainer(OfflineTrainer):
    algo = "gan"
    config_class = GANConfig
    policy_class = GANPolicy

    def __init__(self, config: GANConfig, data, logger, seed: int = 0) -> None:
        super().__init__(config, data, logger, seed)
        self.discriminator = mlp(self.obs.shape[1] + 2, config.disc_hidden, 1, config.activation)
        self.optimizer = torch.optim.Adam(self.policy.net.parameters(), lr=config.lr, betas=config.betas)
        self.disc_optimizer = torch.optim.Adam(
            self.discriminator.parameters(), lr=config.lr, betas=config.betas
        )
        self._batches = 0

    def policy_config(self) -> dict[str, Any]:
        y = super().targets(self.data.train.actions)
        return super().policy_config() | {
            "action_mean": y.mean(axis=0).tolist(),
            "action_std": np.maximum(y.std(axis=0), 1e-3).tolist(),
        }

    def targets(self, acc: np.ndarray) -> np.ndarray:
        """Standardised continuous actions (M, 2)."""
        c = self.policy.config
        return ((super().targets(acc) - np.array(c["action_mean"])) / np.array(c["action_std"])).astype(
            np.float32
        )

    def optimizers(self) -> dict[str, torch.optim.Optimizer]:
        return {"generator": self.optimizer, "discriminator": self.disc_optimizer}

    def state_dict(self) -> dict[str, Any]:
        return super().state_dict() | {
            "discriminator": self.discriminator.state_dict(),
            "batches": self._batches,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        self.discriminator.load_state_dict(state["discriminator"])
        self._batches = int(state["batches"])

    def _d(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.discriminator(torch.cat([obs, action], dim=1))[:, 0]

    def _fake(self, obs: torch.Tensor) -> torch.Tensor:
        return self.policy.generate(obs, torch.randn(len(obs), self.config.noise_dim))

    def _gradient_penalty(self, obs: torch.Tensor, real: torch.Tensor, fake: torch.Tensor) -> torch.Tensor:
        """(||grad_a D(s, a_hat)|| - 1)^2 at random interpolates of real and fake actions."""
        eps = torch.rand(len(obs), 1)
        a_hat = (eps * real + (1 - eps) * fake).requires_grad_(True)
        (grad,) = torch.autograd.grad(self._d(obs, a_hat).sum(), a_hat, create_graph=True)
        return ((grad.norm(dim=1) - 1.0) ** 2).mean()

    def update(self, obs: torch.Tensor, target: torch.Tensor) -> dict[str, float]:
        c = self.config
        with torch.no_grad():
            fake = self._fake(obs)
        d_real, d_fake = self._d(obs, target), self._d(obs, fake)
        if c.variant == "wgan-gp":
            d_loss = d_fake.mean() - d_real.mean() + c.gp_weight * self._gradient_penalty(obs, target, fake)
        else:
            d_loss = F.binary_cross_entropy_with_logits(
                d_real, torch.ones_like(d_real)
            ) + F.binary_cross_entropy_with_logits(d_fake, torch.zeros_like(d_fake))
        self.step(self.disc_optimizer, d_loss, self.discriminator.parameters())
        metrics = {"d_loss": d_loss.item()}

        self._batches += 1
        if self._batches % c.n_critic == 0:
            d_gen = self._d(obs, self._fake(obs))
            if c.variant == "wgan-gp":
                g_loss = -d_gen.mean()
            else:
                g_loss = F.binary_cross_entropy_with_logits(d_gen, torch.ones_like(d_gen))
            self.step(self.optimizer, g_loss, self.policy.net.parameters())
            metrics["g_loss"] = g_loss.item()
        return metrics
