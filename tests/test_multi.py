"""Several egos at once (`hdsumo/HighDMulti-v0`): a parallel, parameter-sharing API."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from hdsumo.datatypes.scenario import load_scenario
from hdsumo.env import HighDMultiEnv
from hdsumo.env.observation import NEIGHBOURS, OBS_DIM


@pytest.fixture
def multi(nets):
    env = HighDMultiEnv(scenarios=("track_07",), scenario_root=str(nets), num_egos=3)
    yield env
    env.close()


def test_parallel_api_until_every_ego_is_done(multi) -> None:
    obs, infos = multi.reset(seed=2)
    assert 2 <= len(obs) <= 3 and set(obs) == set(multi.agents) == set(infos)
    ids_by_agent = {a: infos[a]["ego_id"] for a in obs}
    assert len(set(ids_by_agent.values())) == len(obs) and len({infos[a]["frame"] for a in obs}) == 1
    for a in obs:
        assert obs[a].shape == (OBS_DIM,) and multi.observation_space(a).contains(obs[a])
    finished = set()
    for _ in range(500):
        actions = {a: np.zeros(2, dtype=np.float32) for a in multi.agents}
        obs, rewards, terms, truncs, infos = multi.step(actions)
        assert set(obs) == set(actions)
        finished |= {a for a in obs if terms[a] or truncs[a]}
        assert not finished & set(multi.agents)
        if not multi.agents:
            break
    assert finished == set(ids_by_agent) and not multi.agents
    with pytest.raises(RuntimeError, match="reset"):
        multi.step({})


def test_egos_see_and_hit_each_other(multi, nets) -> None:
    env = multi
    traj = load_scenario("track_07", nets).trajectories
    # two cars in the same lane at the same frame, one 15-60 m behind the other (s: along their travel)
    cars = traj[traj["class"] == "Car"]
    cars = cars.assign(s=np.where(cars["direction"] == 2, cars["x"], -cars["x"]))
    cars = cars.sort_values(["frame", "direction", "lane", "s"])
    same = (cars[["frame", "direction", "lane"]].diff() == 0).all(axis=1).to_numpy()
    gap = cars["s"].diff().to_numpy()
    pairs = np.flatnonzero(same & (gap > 15) & (gap < 60))
    if not len(pairs):
        pytest.fail("no two cars following each other in the built-in recording")
    i = pairs[0]
    frame = int(cars["frame"].iloc[i])
    behind, ahead = int(cars["id"].iloc[i - 1]), int(cars["id"].iloc[i])
    obs, infos = env.reset(options={"ego_ids": [behind, ahead], "frame": int(frame)})
    follower = next(a for a in obs if infos[a]["ego_id"] == behind)
    k = NEIGHBOURS.index("preceding")
    assert obs[follower][6 + 5 * k] == 1  # the other ego is its preceding vehicle
    for _ in range(200):
        actions = {a: np.array([1.0 if a == follower else -1.0, 0.0], dtype=np.float32) for a in env.agents}
        obs, _, terms, truncs, infos = env.step(actions)
        if follower in obs and (terms[follower] or truncs[follower]):
            break
    assert terms[follower] and infos[follower]["collision_with"] == ahead
    assert infos[follower]["collision_at_fault"] is True


def test_decision_dt(multi) -> None:
    multi.reset(seed=0)
    assert multi.decision_dt == pytest.approx(multi.config.control.frames_per_action / 25)


def test_bad_multi_input(multi) -> None:
    obs, _ = multi.reset(seed=0)
    with pytest.raises(ValueError, match="no action"):
        multi.step({})
    with pytest.raises(ValueError, match="not driving"):
        multi.step({**{a: np.zeros(2) for a in obs}, "ego9": np.zeros(2)})
    with pytest.raises(ValueError, match="not recorded at frame"):
        multi.reset(options={"ego_ids": [int(multi.eligible_egos("track_07")[0])], "frame": 10**6})
    with pytest.raises(ValueError, match="no recorded vehicle with id 999999"):
        multi.reset(options={"ego_ids": [999999]})


def test_impossible_ego_lists_are_refused(multi) -> None:
    """Each ego is one of possible_agents (num_egos = 3) and one recorded vehicle."""
    obs, infos = multi.reset(seed=0)
    ids = [infos[a]["ego_id"] for a in sorted(obs)]
    assert len(ids) >= 2  # the fixture's window has company for the anchor
    with pytest.raises(ValueError, match=rf"ego_ids names vehicle\(s\) \[{ids[1]}\] more than once"):
        multi.reset(options={"ego_ids": [ids[0], ids[1], ids[1]]})
    for bad in (["x", "y"], "16,13", [True, ids[0]], [float(ids[0])]):  # ids are whole numbers, listed
        with pytest.raises(ValueError, match="ego_ids must list recorded vehicle ids"):
            multi.reset(options={"ego_ids": bad})
    many = [*ids, *(v for v in multi.eligible_egos("track_07") if v not in ids)][:4]
    with pytest.raises(
        ValueError, match=r"ego_ids names 4 vehicles .* more than num_egos = 3 \(agents ego0 to ego2\)"
    ):
        multi.reset(options={"ego_ids": many})
    obs, _ = multi.reset(options={"ego_ids": ids[:2]})  # a possible list still goes
    assert sorted(obs) == ["ego0", "ego1"]


def test_num_egos_is_bounded(nets) -> None:
    from hdsumo.env.ego import MAX_EGOS_AT_ONCE

    for n in (0, MAX_EGOS_AT_ONCE + 1, 10**9):
        with pytest.raises(ValueError, match=f"num_egos must be a whole number from 1 to {MAX_EGOS_AT_ONCE}"):
            HighDMultiEnv(scenarios=("track_07",), scenario_root=str(nets), num_egos=n)


def test_registered(nets) -> None:
    env = gym.make("hdsumo/HighDMulti-v0", scenarios=("track_07",), scenario_root=str(nets), num_egos=2)
    try:
        obs, _ = env.unwrapped.reset(seed=0)
        assert 1 <= len(obs) <= 2
    finally:
        env.close()
