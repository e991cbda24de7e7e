"""CAT-K (``--algo catk-bc``): the pick among the top K, closed-loop fine-tuning that brings the ego nearer
its log than its BC start, a saved policy that loads and acts, and ``--resume`` bit for bit."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from hdsumo.agents.catk import CATKConfig, CATKPolicy, CATKTrainer, closest_among_top_k, lookahead, pick
from hdsumo.agents.common import Normaliser, RunLogger, load_policy
from hdsumo.agents.train import TrainingData, get_trainer
from hdsumo.data.dataset import ExpertDataset, build_dataset
from hdsumo.env import EnvConfig
from hdsumo.env.control import ControlConfig
from hdsumo.env.rollout import rollout

TINY = {"hidden": (64, 64), "bc_epochs": 3, "egos_per_round": 6, "batch_size": 256}


@pytest.fixture(scope="module")
def expert(nets: Path) -> ExpertDataset:
    """track_07's pairs; torch on one thread, as the tests beside SUMO run (the other core is SUMO's)."""
    torch.set_num_threads(1)
    return build_dataset(["track_07"], root=nets)


def _data(ds: ExpertDataset, nets: Path) -> TrainingData:
    spec = ControlConfig.fitted(ds.actions)
    return TrainingData(
        train=ds,
        val=None,
        normaliser=Normaliser.from_dataset(ds),
        action_spec=spec,
        env_config=EnvConfig(scenarios=("track_07",), scenario_root=str(nets), control=spec),
    )


def _trainer(data: TrainingData, **fields) -> CATKTrainer:
    return CATKTrainer(CATKConfig(**(TINY | fields)), data, RunLogger(), seed=0)


# ------------------------------------------------------------------------------------------ the pick


def test_the_pick_is_the_closest_to_the_log_among_the_top_k() -> None:  # a pure function: no SUMO
    probs = np.array([0.05, 0.40, 0.30, 0.20, 0.05])
    target = np.array([10.0, 2.0, 30.0, 0.0])  # s, d [m], v_lon, v_lat [m/s]
    predicted = np.array(
        [
            [10.0, 2.0, 30.0, 0.0],  # cell 0: exactly the log, but the policy finds it unlikely
            [12.0, 2.0, 30.0, 0.0],  # cell 1: the most likely, 2 m off
            [10.5, 2.0, 30.0, 0.0],  # cell 2: 0.5 m off
            [10.0, 2.0, 31.0, 0.0],  # cell 3: on position, 1 m/s off
            [10.0, 2.1, 30.0, 0.0],
        ]
    )
    asked = []

    def predict(cells: np.ndarray) -> np.ndarray:
        asked.append(cells.tolist())
        return predicted[cells]

    assert closest_among_top_k(probs, 2, predict, target, 1.0, 0.5) == 2
    assert asked == [[1, 2]]  # only the top K are looked ahead, most likely first
    assert closest_among_top_k(probs, 3, predict, target, 1.0, 0.5) == 2  # 0.5 m against 0.5 x 1 m/s: tie
    assert closest_among_top_k(probs, 3, predict, target, 1.0, 0.4) == 3  # speed errors count less
    assert closest_among_top_k(probs, 5, predict, target, 1.0, 0.5) == 0
    assert closest_among_top_k(probs, 99, predict, target, 1.0, 0.5) == 0  # K beyond the grid: all of it
    assert closest_among_top_k(probs, 1, predict, target, 1.0, 0.5) == 1  # K = 1 is the argmax

    # the label: the executed cell, or the whole grid's closest from the same state (CAT-K's target)
    assert pick(probs, predict, target, CATKConfig(top_k=2)) == (2, 2)
    assert pick(probs, predict, target, CATKConfig(top_k=2, label="closest")) == (2, 0)
    assert pick(probs, predict, target, CATKConfig(top_k=1, label="closest")) == (1, 0)

    # rollout "sample": the executed cell is a draw from the softmax, whatever K; the label the closest
    sample = CATKConfig(rollout="sample", label="closest", top_k=1)
    rng = np.random.default_rng(0)
    draws = np.array([pick(probs, predict, target, sample, rng) for _ in range(4000)])
    assert (draws[:, 1] == 0).all()
    freq = np.bincount(draws[:, 0], minlength=len(probs)) / len(draws)
    np.testing.assert_allclose(freq, probs, atol=0.025)  # 4000 draws: a standard error below 0.008
    one_hot = np.array([0.0, 0.0, 0.0, 1.0, 0.0], dtype=np.float32)
    assert pick(one_hot, predict, target, sample, rng) == (3, 0)
    with pytest.raises(ValueError, match="rng"):
        pick(probs, predict, target, sample)


def test_lookahead_is_the_point_mass_frame_by_frame() -> None:
    accs = np.array([[0.0, 0.0], [1.0, -0.5], [-100.0, 0.0]])
    out = lookahead(np.array([0.0, 5.0, 10.0, 0.2]), accs, 0.04, 5)
    np.testing.assert_allclose(out[0], [2.0, 5.04, 10.0, 0.2])
    t = 0.2
    np.testing.assert_allclose(out[1], [10 * t + 0.5 * t * t, 5.0 + 0.2 * t - 0.25 * t * t, 10.2, 0.1])
    assert out[2, 2] == 0.0  # braking holds the speed at 0 rather than reversing, as the env does


def test_config_refuses_bad_values_by_name(expert: ExpertDataset, nets: Path) -> None:
    for fields, pattern in [
        ({"top_k": 0}, "top_k must be a whole number"),
        ({"egos_per_round": 10**9}, "egos_per_round must be a whole number"),
        ({"expert_weight": 1.0}, "expert_weight must be below 1"),
        ({"speed_weight": -1.0}, "speed_weight must be from 0"),
        ({"position_weight": 0.0, "speed_weight": 0.0}, "both 0"),
        ({"fine_tune_lr": 0.0}, "fine_tune_lr must be positive"),
        ({"bc_epochs": True}, "bc_epochs must be a whole number"),
        ({"label": "nearest"}, "label must be one of executed, closest, got 'nearest'"),
        ({"label": ["closest"]}, "label must be one of"),
        ({"label": None}, "label must be one of"),
        ({"horizon": 0}, "horizon must be a whole number"),
        ({"horizon": 51}, "horizon must be a whole number"),
        ({"rollout": "greedy", "label": "closest"}, "rollout must be one of top_k, sample, got 'greedy'"),
        ({"rollout": "sample"}, 'rollout "sample" needs label "closest"'),
    ]:
        with pytest.raises(ValueError, match=pattern):
            CATKConfig(**fields)
    data = _data(expert, nets)
    with pytest.raises(ValueError, match=f"top_k must be at most the grid's {data.action_spec.n_discrete}"):
        _trainer(data, top_k=data.action_spec.n_discrete + 1)
    continuous = replace(data, action_spec=ControlConfig("continuous"))
    with pytest.raises(ValueError, match="does not train for 'continuous'"):
        _trainer(continuous)


# ------------------------------------------------------------------------------------------ training


def _divergence(trainer: CATKTrainer, egos: list[tuple[str, int]]) -> float:
    """Mean closed-loop distance [m] of the ego's front bumper to the log's (traces' log_error), argmax."""
    env = trainer.environment()
    errors = [rollout(env, trainer.policy, 0, name, ego)[0].log_error for name, ego in egos]
    return float(np.nanmean(np.concatenate(errors)))


def test_fine_tuning_brings_the_ego_nearer_its_log_than_its_bc_start(expert: ExpertDataset, nets: Path):
    # every training ego in each round (31 on the fixture), and measured on all of them: on 8, one ego's
    # drift outweighs the rest and the comparison is noise
    trainer = _trainer(_data(expert, nets), epochs=0, bc_epochs=10, egos_per_round=100)
    try:
        trainer.fit(lambda: None)  # the BC start only
        assert (trainer.bc_epochs_done, trainer.progress) == (10, 0)
        egos = trainer.egos()
        before = _divergence(trainer, egos)

        # the look-ahead is the env's own step: predicted for the executed cell, reached to the float
        env = trainer.environment()
        obs, info = env.reset(options={"recording": egos[0][0], "ego_id": egos[0][1]})
        cell = int(trainer.policy.act(obs))
        ahead = lookahead(env.ego_state(), trainer.grid[[cell]], env.frame_dt, 5)[0]
        env.step(cell)
        np.testing.assert_array_equal(env.ego_state(), ahead)

        trainer.config = replace(trainer.config, epochs=4)
        metrics: list[dict] = []
        trainer.logger = RunLogger(listener=lambda step, m: metrics.append(m))
        trainer.fit(lambda: None)
        after = _divergence(trainer, egos)
    finally:
        trainer.close()
    assert trainer.progress == 4 and all(m["rollout/decisions"] > 0 for m in metrics)
    print(f"closed-loop log error on the training egos: BC start {before:.3f} m, CAT-K {after:.3f} m")
    assert after < 0.85 * before, (before, after)  # measured: 2.49 m -> 1.62 m


def test_a_saved_policy_loads_and_acts_like_the_others(expert: ExpertDataset, nets: Path, tmp_path: Path):
    trainer = _trainer(_data(expert, nets), epochs=1, bc_epochs=1, egos_per_round=2)
    try:
        trainer.fit(lambda: None)
    finally:
        trainer.close()
    assert get_trainer("catk-bc") is CATKTrainer
    trainer.policy.save(tmp_path)
    back = load_policy(tmp_path)
    assert type(back) is CATKPolicy and back.env_kwargs["action_type"] == "discrete"
    obs = expert.obs[:64]
    a = back.act(obs)
    np.testing.assert_array_equal(a, trainer.policy.act(obs))
    assert a.shape == (64,) and a.dtype == np.int64 and a.max() < back.action_spec.n_discrete
    assert back.act(obs[0]).shape == () and back.samples
    back.seed(3)
    trainer.policy.seed(3)
    np.testing.assert_array_equal(back.act(obs, deterministic=False), trainer.policy.act(obs, False))


def test_resume_equals_an_uninterrupted_run(expert: ExpertDataset, nets: Path, tmp_path: Path) -> None:
    data = _data(expert, nets)
    budget = {"epochs": 2, "bc_epochs": 2, "egos_per_round": 3}

    def trained(trainer: CATKTrainer, until: Path | None = None) -> CATKTrainer:
        try:
            if until is not None:
                trainer.load_state(until)
            trainer.fit(lambda: None)
        finally:
            trainer.close()
        return trainer

    whole = trained(_trainer(data, **budget))
    for stop in ({"epochs": 0, "bc_epochs": 1}, {"epochs": 1}):  # within the BC start, between rounds
        first = trained(_trainer(data, **(budget | stop)))
        folder = tmp_path / str(stop)
        first.policy.save(folder)
        first.save_state(folder)
        resumed = trained(_trainer(data, **budget), until=folder)
        assert (resumed.progress, resumed.bc_epochs_done) == (2, 2)
        for name, w in whole.policy.net.state_dict().items():
            assert torch.equal(w, resumed.policy.net.state_dict()[name]), (stop, name)


def test_closest_labels_lead_back_to_the_log_from_where_the_rollout_is(expert: ExpertDataset, nets: Path):
    # K = 1: both rollouts execute the policy's argmax, so they visit the same states; "executed" labels them
    # with that argmax, "closest" with the whole grid's cell nearest the log, which often differs
    data, rounds = _data(expert, nets), {"epochs": 0, "bc_epochs": 1, "egos_per_round": 3, "top_k": 1}
    visits = {}
    for label in ("executed", "closest"):
        trainer = _trainer(data, label=label, **rounds)
        try:
            trainer.fit(lambda: None)  # the same BC start for both
            obs, labels, _ = trainer.collect()
            visits[label] = obs, labels, trainer.policy.act(obs)
        finally:
            trainer.close()
    (obs_e, executed, argmax), (obs_c, closest, _) = visits["executed"], visits["closest"]
    np.testing.assert_array_equal(obs_e, obs_c)
    np.testing.assert_array_equal(executed, argmax)
    assert 0.05 < np.mean(closest != executed) < 1.0, np.mean(closest != executed)


def test_the_horizon_compares_with_the_log_that_many_decisions_ahead(expert: ExpertDataset, nets: Path):
    data = _data(expert, nets)
    trainer = _trainer(
        data, epochs=1, bc_epochs=1, egos_per_round=2, horizon=4, rollout="sample", label="closest"
    )
    try:
        env = trainer.environment()
        name, ego = trainer.egos()[0]
        _, info = env.reset(options={"recording": name, "ego_id": ego})
        frame, frames = int(info["frame"]), env.config.control.frames_per_action
        target, held = trainer.log_target(env, frame, frames)
        assert held == 4 * frames
        np.testing.assert_array_equal(target, env.log_state(frame + 4 * frames))
        last = frame
        while env.log_state(last + 1) is not None:
            last += 1
        for before_end, expected in ((4 * frames, 4), (2 * frames + 1, 2), (frames, 1), (frames - 1, 0)):
            target, held = trainer.log_target(env, last - before_end, frames)
            assert held == expected * frames, (before_end, held)
            if expected:
                np.testing.assert_array_equal(target, env.log_state(last - before_end + held))
            else:
                assert target is None

        # a round with the horizon and sampled cells: its labels are the grid's closest, it fine-tunes
        trainer.fit(lambda: None)
        assert trainer.progress == 1
        obs, labels, metrics = trainer.collect()
        assert len(obs) == len(labels) > 0 and metrics["rollout/decisions"] == len(labels)
        assert labels.max() < data.action_spec.n_discrete and np.isfinite(metrics["rollout/log_error_m"])
    finally:
        trainer.close()
