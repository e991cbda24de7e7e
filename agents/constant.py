"""The constant-velocity driver: the realism score's floor (:mod:`hdsumo.eval.realism`), evaluated like any
policy.

It holds the speed and the lateral position the ego starts with: no longitudinal acceleration, and a lateral
one that cancels its lateral speed (clipped to the action range), so that it keeps to its lane instead of
drifting across the road with the lateral speed its first recorded state had. It neither brakes for the
vehicle ahead nor changes lanes: the simplest driver whose statistics a learned one should beat.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hdsumo.agents.common import Normaliser, Policy
from hdsumo.common.deprecation import moved_attributes
from hdsumo.env.control import FRAME_S, ControlConfig
from hdsumo.env.observation import OBS_DIM
from hdsumo.env.trace import V_LAT

LABEL = "ConstantVelocity"
"""Its label (results folder name) in evaluations and reports."""


class ConstantVelocityPolicy(Policy):
    """a_lon = 0; a_lat = -v_lat / (decision interval): the ego's speed and lane, held."""

    algo = "constant-velocity"

    @classmethod
    def create(cls, frames_per_action: int = ControlConfig.frames_per_action) -> ConstantVelocityPolicy:
        """One deciding every ``frames_per_action`` frames (the other policies' interval), on raw
        observations."""
        identity = Normaliser(np.zeros(OBS_DIM, np.float32), np.ones(OBS_DIM, np.float32))
        return cls({"frames_per_action": int(frames_per_action)}, identity, ControlConfig())

    @property
    def samples(self) -> bool:
        return False

    def _act(self, obs: np.ndarray, deterministic: bool) -> np.ndarray:
        dt = self.action_spec.frames_per_action * FRAME_S
        acc = np.zeros((len(obs), 2), dtype=np.float64)
        acc[:, 1] = -obs[:, V_LAT] / dt  # the identity normaliser: raw lateral speed
        return self.action_spec.to_env(acc)

    def _save_weights(self, directory: Path) -> None:
        pass  # nothing learned

    def _load_weights(self, directory: Path) -> None:
        pass


# save_reference moved to the evaluation layer in 0.3 (it reads the policies' specs there)
__getattr__ = moved_attributes(__name__, {"save_reference": "hdsumo.eval.evaluate"})
