"""One closed-loop episode (:func:`hdsumo.env.rollout.rollout`), as evaluation and training's validation drive
it, its trace timed by the environment's decision interval (that interval: test_env.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conftest import HardBrake, _identity
from hdsumo.agents.common import ActionSpec
from hdsumo.agents.train import closed_loop
from hdsumo.env import EnvConfig, HighDEnv
from hdsumo.env.rollout import rollout
from hdsumo.eval.metrics import AGGREGATES, HEADLINE, TABLE_ROWS
from helpers import highd_lane_ids


def test_rollout_of_a_braking_ego(nets: Path) -> None:
    policy = HardBrake({}, _identity(), ActionSpec())
    env = HighDEnv(scenarios=("track_07",), scenario_root=str(nets), frames_per_action=3)
    try:
        ego = int(env.eligible_egos("track_07")[0])
        trace, events = rollout(env, policy, 0, "track_07", ego)
        assert trace.dt == env.decision_dt and events["steps"] == len(trace.obs) == len(trace.actions)
        assert events["end"] in ("collision", "off_road", "end")
        assert (trace.actions[:, 0] <= 1e-6).all()  # realised accelerations of a braking ego
        again, _ = rollout(env, policy, 0, "track_07", ego)  # the same seed, the same episode
        np.testing.assert_array_equal(again.obs, trace.obs)
    finally:
        env.close()


def test_validation_counts_the_rollouts(nets: Path) -> None:
    policy = HardBrake({}, _identity(), ActionSpec())
    config = EnvConfig(scenarios=("track_07",), scenario_root=str(nets))
    summary = closed_loop(policy, config, episodes=2, seed=5)
    env = HighDEnv(config)
    try:
        runs = [rollout(env, policy, 5 + ep) for ep in range(2)]
    finally:
        env.close()
    assert summary["episodes"] == 2
    assert summary["collision_rate"] == np.mean([t.collision_with != 0 for t, _ in runs])
    assert summary["mean_steps"] == np.mean([e["steps"] for _, e in runs])
    assert summary["mean_distance_m"] == pytest.approx(np.mean([t.distance for t, _ in runs]))


@pytest.mark.parametrize("k", [5, 3])
def test_human_and_a_replay_of_the_log_count_alike(nets: Path, highd_dir: Path, k: int) -> None:
    # the recorded driver scored as the Human baseline, and an episode of the environment's ego held on its
    # log (a policy replaying it exactly): the same lane changes and distance, for egos that change lanes
    from hdsumo.datatypes.scenario import load_scenario
    from hdsumo.env.trace import lane_changes
    from hdsumo.eval.human import RecordedDrivers

    traj = load_scenario("track_07", nets).trajectories
    traj = traj.assign(lane_id=highd_lane_ids(highd_dir, 7, traj)).sort_values("frame")  # highD's own
    env = HighDEnv(scenarios=("track_07",), scenario_root=str(nets), frames_per_action=k)
    try:
        eligible = [int(e) for e in env.eligible_egos("track_07")]
        changing = [e for e in eligible if lane_changes(traj.loc[traj["id"] == e, "lane_id"].to_numpy())]
        egos = changing[:3] + [e for e in eligible if e not in changing][:1]
        assert len(changing) >= 2, "the recording's egos change lanes"
        human = RecordedDrivers()
        for ego in egos:
            trace, events = human.episode("track_07", ego, str(nets), k)
            _, info = env.reset(options={"recording": "track_07", "ego_id": ego, "hold_on_log": True})
            steps, done = 0, False
            while not done:
                _, _, terminated, truncated, info = env.step(np.zeros(2, dtype=np.float32))
                steps, done = steps + 1, terminated or truncated
            assert not info["collision"] and not info["off_road"]
            assert (trace.lane_changes, trace.distance) == (info["lane_changes"], info["distance"]), ego
            assert events["steps"] == steps
        assert sum(human.episode("track_07", e, str(nets), k)[0].lane_changes for e in egos) >= 2
    finally:
        env.close()


def test_table_metrics_are_registered() -> None:
    assert set(TABLE_ROWS) <= set(AGGREGATES) and len(set(TABLE_ROWS)) == len(TABLE_ROWS)
    assert [n for n in TABLE_ROWS if n in HEADLINE] == list(HEADLINE)  # the headline keeps the table's order
