"""MDN-BC: behaviour cloning with a mixture density network (Bishop 1994) over the 2-D action.

The network maps a normalised observation to K diagonal Gaussians over the continuous action
``y = clip(acc / max_acc, -1, 1)``: mixture logits (K), means (K, 2) and scales (K, 2). The loss is the
negative log-likelihood computed in log space only — log-softmax weights and ``logsumexp`` over components —
with a floor on sigma (recorded accelerations can be exactly constant, which would let sigma collapse and
the NLL run to -inf) and gradient clipping.

Acting never uses the mixture mean, which falls between modes (a half lane change): ``deterministic=True``
takes the most likely component's mean (``"mode"``); ``deterministic=False`` draws ``config.stochastic_mode``:
``"sample"`` (a full draw) or ``"low_noise"`` (a component drawn by weight, its mean plus
``low_noise_scale`` x sigma noise). :meth:`MDNPolicy.act` also takes ``mode=`` to choose explicitly.

Action variants: continuous; discrete by snapping the chosen acceleration to the nearest grid cell.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from hdsumo.agents.common import TorchPolicy
from hdsumo.agents.nets import mlp
from hdsumo.agents.offline import OfflineConfig, OfflineTrainer
from hdsumo.common.checks import check_count

MODES = ("mode", "sample", "low_noise")
MAX_COMPONENTS = 64  # K: a 2-D action over a few manoeuvres needs a handful (default 5); 5K outputs


@dataclass(frozen=True)
class MDNConfig(OfflineConfig):
    epochs: int = 12  # passes over the expert pairs (time per epoch: benchmarks/README.md)
    components: int = 5  # K
    # [action units, acc / max_acc]: 0.08 m/s^2 along, 0.03 m/s^2 across, about highD's velocity
    # quantisation (0.01 m/s over 0.2 s = 0.05 m/s^2): finer spikes would only model rounding.
    sigma_floor: float = 0.02
    stochastic_mode: str = "low_noise"  # act(deterministic=False): "sample" | "low_noise"
    low_noise_scale: float = 0.1  # sigma multiplier of "low_noise"

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "components", check_count("components", self.components, 1, MAX_COMPONENTS))
        if not self.sigma_floor > 0 or not self.low_noise_scale >= 0:
            raise ValueError("sigma_floor > 0 and low_noise_scale >= 0 are required")
        if self.stochastic_mode not in MODES[1:]:
            raise ValueError(f"stochastic_mode must be 'sample' or 'low_noise', got {self.stochastic_mode!r}")


def mixture_params(out: torch.Tensor, k: int, sigma_floor: float):
    """Network output (B, 5K) -> log weights (B, K), means (B, K, 2), sigmas (B, K, 2) >= sigma_floor."""
    assert out.shape[-1] == 5 * k, f"expected {5 * k} outputs, got {out.shape[-1]}"
    log_w = F.log_softmax(out[:, :k], dim=1)
    mu = out[:, k : 3 * k].reshape(-1, k, 2)
    sigma = sigma_floor + F.softplus(out[:, 3 * k :].reshape(-1, k, 2))
    return log_w, mu, sigma


def mixture_nll(log_w: torch.Tensor, mu: torch.Tensor, sigma: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Per-sample negative log-likelihood (B,) of targets y (B, 2) under the diagonal Gaussian mixture."""
    assert y.shape == (mu.shape[0], 2) and mu.shape == sigma.shape, (y.shape, mu.shape, sigma.shape)
    z = (y[:, None, :] - mu) / sigma
    log_n = (-0.5 * z**2 - torch.log(sigma) - 0.5 * math.log(2 * math.pi)).sum(dim=2)  # (B, K)
    return -torch.logsumexp(log_w + log_n, dim=1)


class MDNPolicy(TorchPolicy):
    algo = "mdn-bc"
    config_class = MDNConfig

    def build_net(self) -> nn.Module:
        k = self.config["components"]
        return mlp(self.config["obs_dim"], self.config["hidden"], 5 * k, self.config["activation"])

    def mixture(self, obs: torch.Tensor):
        """Normalised obs (B, OBS_DIM) -> (log weights, means, sigmas) as :func:`mixture_params`."""
        return mixture_params(self.net(obs), self.config["components"], self.config["sigma_floor"])

    def act(self, obs: np.ndarray, deterministic: bool = True, mode: str | None = None) -> np.ndarray:
        """As :meth:`Policy.act`; ``mode`` ("mode", "sample", "low_noise") overrides ``deterministic``."""
        if mode is None:
            return super().act(obs, deterministic)
        obs = np.asarray(obs, dtype=np.float32)
        actions = self._choose(self.normaliser(obs.reshape(-1, obs.shape[-1])), mode)
        return actions[0] if obs.ndim == 1 else actions

    def _act(self, obs: np.ndarray, deterministic: bool) -> np.ndarray:
        return self._choose(obs, "mode" if deterministic else self.config["stochastic_mode"])

    @torch.no_grad()
    def _choose(self, obs: np.ndarray, mode: str) -> np.ndarray:
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        # the mixture computed on the policy's device, the choice made on the CPU with its generator
        log_w, mu, sigma = (t.cpu() for t in self.mixture(self.tensor(obs)))
        rows = torch.arange(len(obs))
        if mode == "mode":
            k = log_w.argmax(dim=1)
            y = mu[rows, k]
        else:
            k = self.draw(log_w.exp())
            noise = torch.randn(mu[rows, k].shape, generator=self.generator)
            scale = 1.0 if mode == "sample" else self.config["low_noise_scale"]
            y = mu[rows, k] + scale * sigma[rows, k] * noise
        return self.action_spec.to_env(y.numpy() * self.action_spec.scale)


class MDNTrainer(OfflineTrainer):
    algo = "mdn-bc"
    config_class = MDNConfig
    policy_class = MDNPolicy
    budget_cost = 1.16  # an epoch 8.6 s against BC's 7.4 s in the study of 2026-12-21

    def update(self, obs: torch.Tensor, target: torch.Tensor) -> dict[str, float]:
        loss = mixture_nll(*self.policy.mixture(obs), target).mean()
        self.step(self.optimizer, loss, self.policy.net.parameters())
        return {"nll": loss.item()}

    def losses(self, obs: torch.Tensor, target: torch.Tensor) -> dict[str, float]:
        return {"nll": float(mixture_nll(*self.policy.mixture(obs), target).mean())}

    def validate(self, dataset) -> dict[str, float]:
        obs = self.policy.tensor(self.data.normaliser(dataset.obs))
        with torch.no_grad():
            return self.losses(obs, self.policy.tensor(self.targets(dataset.actions)))
