"""Conditional GAN imitation, offline like BC: a generator G(s, z) -> a against a discriminator D(s, a).

Both train on the expert pairs only (no environment): D tells expert actions from generated ones for the
same states, G learns to fool it. Two variants:

- ``"gan"``: non-saturating GAN (Goodfellow et al. 2014), binary cross-entropy on D's logits.
- ``"wgan-gp"``: Wasserstein critic with gradient penalty (Gulrajani et al. 2017): a critic with no output
  activation and LayerNorm (no batch norm: the penalty is per sample), loss E[D(s, G(s, z))] - E[D(s, a)]
  + lambda (||grad_a D(s, a_hat)|| - 1)^2 at random interpolates a_hat of the expert and the generated
  action for the same s; ``n_critic`` = 5 critic steps per generator step, generator loss
  -E[D(s, G(s, z))], Adam betas (0, 0.9). The logged ``w_dist`` (E[D(s, a)] - E[D(s, G(s, z))]) is the
  critic's estimate of the Wasserstein distance: it rises while the critic learns, then shrinks as G
  catches up.

Both variants train the discriminator ten times faster than the generator (``disc_lr``, two time scales as
in Heusel et al. 2017): at equal rates the critic lags, and G runs away along its stale gradient (measured:
the generated actions leave the expert's range and the critic dies, ``d_loss`` stuck at lambda).

Both networks see actions standardised with the expert's statistics: recorded accelerations are small
(std about 0.05 in ``acc / max_acc`` units), and unscaled the two action inputs are drowned by the 46
normalised observation features, so that D learns nothing. Acting returns ``clip(mean + std * G(s, z))``;
``deterministic=True`` uses z = 0 (the prior's mode), ``deterministic=False`` draws z ~ N(0, I).
Action variants: continuous; discrete by snapping the generated acceleration to the nearest grid cell.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from hdsumo.agents.common import TorchPolicy
from hdsumo.agents.nets import ACTIVATIONS, check_hidden, mlp
from hdsumo.agents.offline import OfflineConfig, OfflineTrainer
from hdsumo.common.checks import check_count, check_number

VARIANT_DEFAULTS: dict[str, dict[str, Any]] = {
    # what each variant trains with where the config leaves the field None (Gulrajani et al.'s for wgan-gp)
    "gan": {"betas": (0.5, 0.9), "n_critic": 1},
    "wgan-gp": {"betas": (0.0, 0.9), "n_critic": 5},
}
VARIANTS = tuple(VARIANT_DEFAULTS)
MAX_NOISE_DIM = 1024  # z's dimension: a 2-D action needs few (default 8)
MAX_CRITIC_STEPS = 100  # n_critic: Gulrajani et al. use 5


@dataclass(frozen=True)
class GANConfig(OfflineConfig):
    """The config as it ran: ``betas`` and ``n_critic`` left None become the variant's
    (:data:`VARIANT_DEFAULTS`), so that a saved config holds the values used."""

    epochs: int = 10  # passes over the expert pairs (an epoch costs about 4 BC epochs: two networks)
    # one critic step per minibatch, a generator step every n_critic-th: wgan-gp takes 5x fewer G steps
    variant: str = "gan"  # "gan" | "wgan-gp"
    noise_dim: int = 8  # dimension of z
    hidden: tuple[int, ...] = (256, 256)  # generator
    disc_hidden: tuple[int, ...] = (256, 256)  # discriminator / critic
    lr: float = 1e-4  # generator
    disc_lr: float = 1e-3  # a faster critic: a lagging one lets G run away along its gradient
    betas: tuple[float, ...] | None = None  # Adam's (both networks); None: the variant's
    batch_size: int = 256
    n_critic: int | None = None  # discriminator steps per generator step; None: the variant's
    gp_weight: float = 10.0  # lambda of the gradient penalty (wgan-gp)
    max_grad_norm: float = 10.0  # gradient clipping (both networks)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.variant not in VARIANTS:
            raise ValueError(f"variant must be one of {VARIANTS}, got {self.variant!r}")
        for name, value in VARIANT_DEFAULTS[self.variant].items():
            if getattr(self, name) is None:
                object.__setattr__(self, name, value)
        object.__setattr__(self, "disc_hidden", check_hidden("disc_hidden", self.disc_hidden))
        object.__setattr__(self, "noise_dim", check_count("noise_dim", self.noise_dim, 1, MAX_NOISE_DIM))
        object.__setattr__(self, "n_critic", check_count("n_critic", self.n_critic, 1, MAX_CRITIC_STEPS))
        betas = tuple(float(b) for b in self.betas)
        if len(betas) != 2 or not all(0.0 <= b < 1.0 for b in betas):
            raise ValueError(f"betas must be two numbers in [0, 1), got {self.betas!r}")
        object.__setattr__(self, "betas", betas)
        if self.gp_weight < 0 or self.disc_lr <= 0:
            raise ValueError("gp_weight >= 0 and disc_lr > 0 are required")


class GANPolicy(TorchPolicy):
    """The generator; the discriminator stays with the trainer (it is not needed to act)."""

    algo = "gan"
    config_class = GANConfig

    def check_config(self) -> None:
        super().check_config()
        for key in ("action_mean", "action_std"):  # what acting de-standardises with: one per action axis
            value = self.config[key]
            if isinstance(value, (str, bytes)) or not isinstance(value, Sequence) or len(value) != 2:
                raise ValueError(f"config.{key} must be a list of 2 numbers, got {value!r}")
            for v in value:
                check_number(f"config.{key}", v, 0.0 if key == "action_std" else -np.inf)

    def build_net(self) -> nn.Module:
        c = self.config
        return mlp(c["obs_dim"] + c["noise_dim"], c["hidden"], 2, c["activation"])

    def generate(self, obs: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
        """Normalised obs (B, OBS_DIM), noise (B, noise_dim) -> standardised actions (B, 2)."""
        return self.net(torch.cat([obs, z], dim=1))

    @torch.no_grad()
    def _act(self, obs: np.ndarray, deterministic: bool) -> np.ndarray:
        shape = (len(obs), self.config["noise_dim"])
        # z drawn on the CPU with the policy's generator: the same draws on any device
        z = torch.zeros(shape) if deterministic else torch.randn(shape, generator=self.generator)
        y = self.generate(self.tensor(obs), z.to(self.device)).cpu().numpy()
        y = np.asarray(self.config["action_mean"]) + np.asarray(self.config["action_std"]) * y
        return self.action_spec.to_env(y * self.action_spec.scale)


def discriminator(in_dim: int, hidden: Sequence[int], activation: str, layer_norm: bool) -> nn.Sequential:
    """D(s, a) on the concatenated pair -> one logit (gan) or critic value (wgan-gp), no output activation.

    ``layer_norm`` puts a LayerNorm before each hidden activation: the WGAN-GP critic's normalisation (its
    penalty is per sample, which batch norm would break); without it the network is :func:`mlp`'s.
    """
    if not layer_norm:
        return mlp(in_dim, hidden, 1, activation)
    if activation not in ACTIVATIONS:
        raise ValueError(f"activation must be one of {sorted(ACTIVATIONS)}, got {activation!r}")
    layers: list[nn.Module] = []
    for width in hidden:
        layers += [nn.Linear(in_dim, int(width)), nn.LayerNorm(int(width)), ACTIVATIONS[activation]()]
        in_dim = int(width)
    return nn.Sequential(*layers, nn.Linear(in_dim, 1))


def _bce(d_real: torch.Tensor, d_fake: torch.Tensor) -> torch.Tensor:
    """The GAN discriminator's loss on its logits: expert pairs labelled 1, generated ones 0."""
    return F.binary_cross_entropy_with_logits(
        d_real, torch.ones_like(d_real)
    ) + F.binary_cross_entropy_with_logits(d_fake, torch.zeros_like(d_fake))


class GANTrainer(OfflineTrainer):
    algo = "gan"
    config_class = GANConfig
    policy_class = GANPolicy
    budget_cost = 3.8  # an epoch 28 s against BC's 7.4 s in the study of 2026-12-21: two networks

    def __init__(self, config: GANConfig, data, logger, seed: int = 0) -> None:
        super().__init__(config, data, logger, seed)
        self.discriminator = discriminator(
            self.obs.shape[1] + 2,
            config.disc_hidden,
            config.activation,
            layer_norm=config.variant == "wgan-gp",
        ).to(self.device)
        self.disc_optimizer = torch.optim.Adam(
            self.discriminator.parameters(), lr=config.disc_lr, betas=config.betas
        )
        self._batches = 0

    def make_optimizer(self) -> torch.optim.Optimizer:
        c = self.config  # the generator's, with the variant's betas
        return torch.optim.Adam(
            self.policy.net.parameters(), lr=c.lr, betas=c.betas, weight_decay=c.weight_decay
        )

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
        # drawn on the CPU, whose RNG state the checkpoint keeps, then moved to the batch's device
        return self.policy.generate(obs, torch.randn(len(obs), self.config.noise_dim).to(obs.device))

    def _gradient_penalty(self, obs: torch.Tensor, real: torch.Tensor, fake: torch.Tensor) -> torch.Tensor:
        """(||grad_a D(s, a_hat)|| - 1)^2 at random interpolates of real and fake actions."""
        eps = torch.rand(len(obs), 1).to(obs.device)  # the CPU's RNG, as _fake's
        a_hat = (eps * real + (1 - eps) * fake).requires_grad_(True)
        (grad,) = torch.autograd.grad(self._d(obs, a_hat).sum(), a_hat, create_graph=True)
        return ((grad.norm(dim=1) - 1.0) ** 2).mean()

    def _critic_loss(
        self, obs: torch.Tensor, real: torch.Tensor, fake: torch.Tensor
    ) -> tuple[torch.Tensor, dict[str, float]]:
        """The discriminator's loss on (s, expert) against (s, generated) pairs, and what to log."""
        d_real, d_fake = self._d(obs, real), self._d(obs, fake)
        if self.config.variant == "wgan-gp":
            w_dist = d_real.mean() - d_fake.mean()  # the critic's estimate of the Wasserstein-1 distance
            gp = self._gradient_penalty(obs, real, fake)
            loss = self.config.gp_weight * gp - w_dist
            return loss, {"d_loss": loss.item(), "w_dist": w_dist.item(), "gp": gp.item()}
        loss = _bce(d_real, d_fake)
        return loss, {"d_loss": loss.item()}

    def update(self, obs: torch.Tensor, target: torch.Tensor) -> dict[str, float]:
        """One critic step on this minibatch; every ``n_critic``-th call, a generator step too."""
        c = self.config
        with torch.no_grad():
            fake = self._fake(obs)
        d_loss, metrics = self._critic_loss(obs, target, fake)
        self.step(self.disc_optimizer, d_loss, self.discriminator.parameters())

        self._batches += 1
        if self._batches % c.n_critic == 0:
            self.discriminator.requires_grad_(False)  # gradients flow through D to G, not into D
            try:
                d_gen = self._d(obs, self._fake(obs))
            finally:
                self.discriminator.requires_grad_(True)
            if c.variant == "wgan-gp":
                g_loss = -d_gen.mean()
            else:
                g_loss = F.binary_cross_entropy_with_logits(d_gen, torch.ones_like(d_gen))
            self.step(self.optimizer, g_loss, self.policy.net.parameters())
            metrics["g_loss"] = g_loss.item()
        return metrics

    def losses(self, obs: torch.Tensor, target: torch.Tensor) -> dict[str, float]:
        """Held-out: the discriminator's loss terms (GP left out: it needs gradients), and the mean absolute
        error of G(s, 0) in continuous action units (``acc / max_acc``)."""
        noise = torch.Generator().manual_seed(self.seed)  # the same z every epoch; training's RNG untouched
        z = torch.randn(len(obs), self.config.noise_dim, generator=noise).to(obs.device)
        d_real, d_fake = self._d(obs, target), self._d(obs, self.policy.generate(obs, z))
        if self.config.variant == "wgan-gp":
            out = {"w_dist": float(d_real.mean() - d_fake.mean())}
        else:
            out = {"d_loss": float(_bce(d_real, d_fake))}
        mode = self.policy.generate(obs, torch.zeros(len(obs), self.config.noise_dim, device=obs.device))
        std = torch.tensor(self.policy.config["action_std"], dtype=mode.dtype, device=mode.device)
        return out | {"action_mae": float(((mode - target).abs() * std).mean())}
