"""AIR-GAIL: GAIL plus an environment failure penalty in the reward, and DAgger-like augmentation of the
discriminator's data with the pairs that led to failures.

Reward: GAIL's ``softplus(logit)`` minus ``collision_penalty`` on a step that ends in a collision (and
``off_road_penalty`` on one that leaves the road). Augmentation: when an episode ends in a collision (or,
with ``augment_off_road``, off the road), its last ``augment_horizon`` state-action pairs join a
collision buffer (at most ``max_negatives``, oldest dropped); every discriminator update then draws
``negative_fraction`` of its label-0 pairs from that buffer, weighted by ``negative_weight``, so that D
keeps scoring crash-bound behaviour as non-expert after the policy has stopped showing it.

Only GAIL's three hooks are overridden; everything else (PPO loop, workers, checkpoints) is GAIL's.
Action variants: both, as GAIL.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from hdsumo.agents.gail import GAILConfig, GAILPolicy, GAILTrainer
from hdsumo.common.checks import check_count

MAX_NEGATIVES = 1_000_000  # pairs in the collision buffer (default 50,000): 200 MB of 48 float32 each
MAX_AUGMENT_HORIZON = 250  # decisions before a failure kept as negatives: 50 s (default 5, 1 s)


@dataclass(frozen=True)
class AIRGAILConfig(GAILConfig):
    collision_penalty: float = 1.0  # subtracted from the reward of a step ending in a collision
    off_road_penalty: float = 1.0  # ... and of one ending off the road
    augment_horizon: int = 5  # decisions before a failure (1 s) whose pairs become negatives (0: none)
    augment_off_road: bool = True  # leaving the road counts as a failure for the augmentation
    max_negatives: int = 50_000  # size of the collision buffer
    negative_fraction: float = 0.25  # share of D's label-0 pairs drawn from the buffer
    negative_weight: float = 1.0  # loss weight of a buffer pair

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.collision_penalty < 0 or self.off_road_penalty < 0 or self.negative_weight < 0:
            raise ValueError("penalties and negative_weight must be >= 0")
        check_count("augment_horizon", self.augment_horizon, 0, MAX_AUGMENT_HORIZON)
        check_count("max_negatives", self.max_negatives, 1, MAX_NEGATIVES)
        if not 0 <= self.negative_fraction < 1:
            raise ValueError(f"negative_fraction must be in [0, 1), got {self.negative_fraction!r}")


class AIRGAILPolicy(GAILPolicy):
    algo = "air-gail"
    config_class = AIRGAILConfig


class AIRGAILTrainer(GAILTrainer):
    algo = "air-gail"
    config_class = AIRGAILConfig
    policy_class = AIRGAILPolicy

    def __init__(self, config: AIRGAILConfig, data, logger, seed: int = 0) -> None:
        super().__init__(config, data, logger, seed)
        self.collision_pairs: deque[np.ndarray] = deque(maxlen=config.max_negatives)
        self._recent: dict[int, deque[np.ndarray]] = {}
        self.failures = 0

    def _failed(self, info: dict) -> bool:
        return bool(info.get("collision")) or (self.config.augment_off_road and bool(info.get("off_road")))

    def reward(self, obs_n: np.ndarray, actions: np.ndarray, infos: list[dict]) -> np.ndarray:
        c = self.config
        penalty = np.array(
            [
                c.collision_penalty * bool(i.get("collision")) + c.off_road_penalty * bool(i.get("off_road"))
                for i in infos
            ]
        )
        return super().reward(obs_n, actions, infos) - penalty

    def observe_transitions(
        self, obs_n: np.ndarray, actions: np.ndarray, dones: np.ndarray, infos: list[dict]
    ) -> None:
        if self.config.augment_horizon == 0:
            return
        pairs = self.pairs(obs_n, actions)
        for i, pair in enumerate(pairs):
            recent = self._recent.setdefault(i, deque(maxlen=self.config.augment_horizon))
            recent.append(pair)
            if dones[i]:
                if self._failed(infos[i]):
                    self.collision_pairs.extend(recent)
                    self.failures += 1
                recent.clear()

    def negatives(self, policy_pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        neg, weight = super().negatives(policy_pairs)
        if not self.collision_pairs:
            return neg, weight
        c = self.config
        # as many buffer pairs as make them negative_fraction of the label-0 pairs
        n = int(round(len(neg) * c.negative_fraction / (1 - c.negative_fraction)))
        buffer = np.stack(self.collision_pairs)
        extra = buffer[self.rng.integers(len(buffer), size=n)]
        return (
            np.concatenate([neg, extra]),
            np.concatenate([weight, np.full(n, c.negative_weight, dtype=np.float32)]),
        )

    def state_dict(self) -> dict[str, Any]:
        state = super().state_dict()  # first: it hands a cut rollout's steps to observe_transitions
        pairs = (
            np.stack(self.collision_pairs) if self.collision_pairs else np.zeros((0, self.expert.shape[1]))
        )
        # a tensor, not an array: checkpoints load with torch.load(weights_only=True)
        pairs = torch.from_numpy(np.asarray(pairs, dtype=np.float32))
        return state | {"collision_pairs": pairs, "failures": self.failures}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        self.collision_pairs.extend(state["collision_pairs"].numpy().astype(np.float32))
        self.failures = int(state["failures"])
