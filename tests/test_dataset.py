"""Expert data: env and dataset see the same observations; recorded actions reproduce the log."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hdsumo.data.dataset import DatasetConfig, ExpertDataset, build_dataset
from hdsumo.datatypes.scenario import load_scenario
from hdsumo.env import HighDEnv

DRIFT_BOUND = 0.5  # [m] documented bound on an ego replaying its recorded actions for 10 s


@pytest.fixture(scope="module")
def dataset(nets: Path) -> ExpertDataset:
    return build_dataset(["track_07"], root=nets)


def test_dataset_shapes_and_boundaries(dataset: ExpertDataset, nets: Path) -> None:
    sc = load_scenario("track_07", nets)
    assert dataset.obs.shape == (len(dataset), 46) and dataset.actions.shape == (len(dataset), 2)
    assert np.isfinite(dataset.obs).all() and np.isfinite(dataset.actions).all()
    # one episode per car (the default experts) long enough for one decision interval
    traj = sc.trajectories
    frames = traj[traj["class"] == "Car"].groupby("id")["frame"].agg(["min", "max"])
    long_enough = int(((frames["max"] - frames["min"]) >= dataset.config.frames_per_action).sum())
    assert dataset.episode_starts.sum() == long_enough == len(np.unique(dataset.vehicle))
    assert long_enough < traj["id"].nunique()  # the recording has trucks, which are not experts
    # decision steps are frames_per_action apart within an episode
    same = ~dataset.episode_starts[1:]
    assert np.all(np.diff(dataset.frame)[same] == dataset.config.frames_per_action)
    # recorded accelerations are highD-like
    assert np.percentile(np.abs(dataset.actions[:, 0]), 99) < 4.0
    assert np.percentile(np.abs(dataset.actions[:, 1]), 99) < 1.5


def test_expert_classes_choose_whose_pairs(dataset: ExpertDataset, nets: Path) -> None:
    sc = load_scenario("track_07", nets)
    both = build_dataset([sc], DatasetConfig(classes=("Car", "Truck")))
    trucks = build_dataset([sc], DatasetConfig(classes=("Truck",)))
    assert len(both) == len(dataset) + len(trucks) and len(trucks) > 0
    classes = sc.trajectories.groupby("id")["class"].first().astype(str)
    assert set(classes[np.unique(trucks.vehicle)]) == {"Truck"}
    with pytest.raises(ValueError, match="classes"):
        DatasetConfig(classes=("Bus",))


def test_save_and_load_roundtrip(dataset: ExpertDataset, tmp_path: Path) -> None:
    path = dataset.save(tmp_path / "expert.npz")
    back = ExpertDataset.load(path)
    np.testing.assert_array_equal(back.obs, dataset.obs)
    np.testing.assert_array_equal(back.obs_std, dataset.obs_std)
    assert back.config == dataset.config and path.with_suffix(".json").is_file()


@pytest.mark.parametrize(
    "damage",
    [
        lambda p: p.write_bytes(p.read_bytes()[: len(p.read_bytes()) // 2]),  # cut: a full disk, a kill
        lambda p: p.write_bytes(p.read_bytes()[:10]),
        lambda p: p.write_bytes(b""),
        lambda p: p.unlink(),
        lambda p: p.with_suffix(".json").write_text("{"),
        lambda p: p.with_suffix(".json").unlink(),
        lambda p: np.savez(p, obs=np.zeros((3, 46))),  # a valid archive, but not of an expert dataset
    ],
    ids=["half", "ten-bytes", "empty", "missing", "bad-json", "no-json", "other-arrays"],
)
def test_damaged_expert_data_is_named(dataset: ExpertDataset, tmp_path: Path, damage) -> None:
    path = dataset.save(tmp_path / "expert" / "train.npz")
    damage(path)
    with pytest.raises(ValueError, match="train.(npz|json): .*delete it") as info:
        ExpertDataset.load(path)
    assert "\n" not in str(info.value)


def _egos(dataset: ExpertDataset, n: int) -> list[int]:
    ids, counts = np.unique(dataset.vehicle, return_counts=True)
    return [int(v) for v in ids[np.argsort(-counts)][:n]]


def test_env_held_on_log_sees_the_dataset_observations(dataset: ExpertDataset, nets: Path) -> None:
    env = HighDEnv(scenarios=("track_07",), scenario_root=str(nets))
    try:
        for ego in _egos(dataset, 4):
            expected = dataset.obs[dataset.vehicle == ego]
            obs, _ = env.reset(options={"ego_id": ego, "hold_on_log": True})
            seen = [obs]
            while len(seen) < len(expected):
                obs, _, term, trunc, _ = env.step(np.zeros(2, dtype=np.float32))
                assert not term
                seen.append(obs)
            # 0.5 mm(/s): at the reset a replayed neighbour's speed is SUMO's (up to 0.2 mm/s off the log's)
            np.testing.assert_allclose(np.array(seen), expected, rtol=0, atol=5e-4)
    finally:
        env.close()


def test_recorded_actions_reproduce_the_log(dataset: ExpertDataset, nets: Path) -> None:
    cfg = DatasetConfig()
    env = HighDEnv(scenarios=("track_07",), scenario_root=str(nets), max_acc_lon=10.0, max_acc_lat=10.0)
    horizon = int(10.0 / (cfg.frames_per_action * 0.04))  # decision steps in 10 s
    try:
        for ego in _egos(dataset, 4):
            actions = dataset.actions[dataset.vehicle == ego][:horizon]
            _, info = env.reset(options={"ego_id": ego})
            worst = 0.0
            for a in actions:
                _, _, term, trunc, info = env.step(np.array([a[0] / 10.0, a[1] / 10.0], dtype=np.float32))
                gap = np.subtract(info["xy"], info["recorded_xy"])
                worst = max(worst, float(np.hypot(*gap)))
                assert not term, info
                if trunc:
                    break
            assert worst < DRIFT_BOUND, (ego, worst)
    finally:
        env.close()
