"""The Human baseline: each evaluated ego's recorded driver, scored like a policy's episode (the same
observations and decision steps, from :func:`hdsumo.data.dataset.scenario_pairs`, the one builder)."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np

from hdsumo.common.errors import EvaluationError
from hdsumo.env.control import ControlConfig
from hdsumo.env.trace import Trace, episode_events, recorded_counts
from hdsumo.eval.results import PolicySpec


def human_frames_per_action(specs: Iterable[PolicySpec]) -> int:
    """The decision interval [frames] the Human baseline is scored at: the policies' own (one for all)."""
    default = ControlConfig.frames_per_action
    ks = {int(s.env_kwargs.get("frames_per_action", default)) for s in specs}
    if len(ks) > 1:
        raise EvaluationError(
            f"the policies decide at different intervals ({sorted(ks)} frames), and the Human baseline is "
            "scored at one: evaluate each interval into its own --out"
        )
    return ks.pop() if ks else default


def recorded_pairs(
    scenario: Any, egos: Iterable[int], frames_per_action: int
) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Per ego, its expert pairs as training sees them (:func:`hdsumo.data.dataset.scenario_pairs`, the one
    builder): observations (T, OBS_DIM) and recorded actions (T, 2) [m/s^2] at its decision steps."""
    from hdsumo.data.dataset import DatasetConfig, scenario_pairs

    egos = [int(e) for e in egos]
    pairs = scenario_pairs(scenario, DatasetConfig(frames_per_action=frames_per_action), vehicles=egos)
    order = np.lexsort((pairs["frame"], pairs["vehicle"]))
    vehicle = pairs["vehicle"][order]
    out = {}
    for ego in egos:
        rows = order[vehicle == ego]
        out[ego] = (pairs["obs"][rows], pairs["actions"][rows])
    return out


class RecordedDrivers:
    """The recorded drivers of the recordings read so far, as the environment's ego would see them: loaded
    scenarios and expert pairs, kept for later egos of the same recording."""

    def __init__(self) -> None:
        self._loaded: dict[str, dict[str, Any]] = {}

    def load(self, recording: str, scenario_root: str, egos: Iterable[int], k: int) -> dict[str, Any]:
        """The recording's data with the pairs of ``egos`` deciding every ``k`` frames (the policies' own
        interval); egos loaded at once share each frame's snapshot."""
        from hdsumo.datatypes.scenario import load_scenario

        # a Ray worker outlives an evaluation: the same name, other files
        key = f"{scenario_root}|{recording}"
        if key not in self._loaded:
            sc = load_scenario(recording, scenario_root)
            self._loaded[key] = {
                "scenario": sc,
                "pairs": {},
                "frames": sc.trajectories.groupby("id", sort=False).indices,
            }
        h = self._loaded[key]
        pairs = h["pairs"].setdefault(k, {})
        missing = [int(e) for e in egos if int(e) not in pairs]
        if missing:
            pairs.update(recorded_pairs(h["scenario"], missing, k))
        return h

    def episode(self, recording: str, ego: int, scenario_root: str, k: int) -> tuple[Trace, dict[str, Any]]:
        """The recorded driver of ``ego`` as a :class:`Trace` (same decision steps as a policy's episode)
        and its events."""
        h = self.load(recording, scenario_root, [ego], k)
        sc = h["scenario"]
        order = np.sort(h["frames"][ego])  # all of its frames, in order
        rows = sc.trajectories.iloc[order]
        obs, actions = h["pairs"][k][ego]
        log = sc.road_log.take(order)
        road = sc.road(int(rows["direction"].iloc[0]))
        # counted as a policy's episode on this ego is: the same frames, the same definitions
        distance, lane_changes = recorded_counts(rows["frame"].to_numpy(), log.s, road.lane_of(log.d), k)
        trace = Trace(
            obs=obs,
            actions=actions,
            dt=k * sc.step_length,
            log_error=np.zeros(len(obs)),
            distance=distance,
            lane_changes=lane_changes,
        )
        events = episode_events(len(trace.obs))
        return trace, events
