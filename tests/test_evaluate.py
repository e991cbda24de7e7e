"""Batch evaluation: the Human baseline matches the CSVs, replayed actions stay on the log, hard braking is
counted as collisions, and parallel, resumed and Ray runs give the same episodes as one plain run.

The test policies and the plain reference run are shared fixtures (``conftest.py``).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import EGOS, CrashingBrake, _config, _identity, _stable
from hdsumo.agents.common import ActionSpec
from hdsumo.converters.highd import load_recording
from hdsumo.data.dataset import build_dataset
from hdsumo.env.observation import OBS_DIM
from hdsumo.eval.evaluate import EvaluationError, evaluate
from hdsumo.eval.metrics import HUMAN, summary_table
from hdsumo.eval.results import load_episodes

DRIFT_BOUND = 0.5  # [m] as tests/test_dataset.py: an ego replaying its recorded actions stays this close


def test_human_reproduces_the_csvs(reference: pd.DataFrame, highd_dir: Path) -> None:
    rec = load_recording(highd_dir, 7)
    tracks, meta = rec.tracks, rec.tracks_meta.set_index("id")
    human = reference[reference["policy"] == HUMAN]
    assert len(human) == EGOS
    k = 5  # decision interval [frames] of the default environment
    for _, ep in human.iterrows():
        t = tracks[tracks["id"] == ep["ego_id"]].sort_values("frame")
        speed = 3.6 * np.hypot(t["xVelocity"], t["yVelocity"]).to_numpy()
        steps = int(ep["steps"])
        # the trace samples every k-th frame from the first: exactly the CSV's speeds there
        np.testing.assert_allclose(ep["samples_speed"], speed[: steps * k : k], atol=0.02)
        assert ep["speed_mean"] == pytest.approx(speed.mean(), abs=0.5)
        # along the direction of travel; the trace's accelerations are means over each interval
        acc = (t["xAcceleration"] * np.sign(t["xVelocity"])).to_numpy()
        assert ep["acc_lon_mean"] == pytest.approx(acc[: steps * k].mean(), abs=0.05)
        assert ep["lane_changes"] == meta.loc[ep["ego_id"], "numLaneChanges"]
        # over the frames a policy's episode on it drives: until a whole interval no longer remains (the
        # environment truncates at the log's last frame but k - 1)
        assert ep["distance"] == pytest.approx(abs(t["x"].iloc[len(t) - k] - t["x"].iloc[0]), abs=0.5)
        assert ep["collision"] == 0 and ep["log_div_mean"] == 0
    # the table's Human column is the pooled CSV speeds of those decision steps
    summary = summary_table(reference).set_index("policy")
    pooled = np.concatenate(list(human["samples_speed"]))
    assert summary.loc[HUMAN, "speed_mean"] == pytest.approx(pooled.mean(), rel=1e-6)
    assert summary.loc[HUMAN, "kl_speed"] == pytest.approx(0.0, abs=1e-12)


def test_replayed_log_actions_stay_on_the_log(reference: pd.DataFrame) -> None:
    replay = reference[reference["policy"] == "replay"].set_index("ego_id")
    human = reference[reference["policy"] == HUMAN].set_index("ego_id")
    assert len(replay) == EGOS and (replay["collision"] == 0).all() and (replay["off_road"] == 0).all()
    assert (replay["log_div_mean"] < DRIFT_BOUND).all(), replay["log_div_mean"]
    assert (replay["log_div_final"] < 2 * DRIFT_BOUND).all(), replay["log_div_final"]
    np.testing.assert_allclose(replay["speed_mean"], human.loc[replay.index, "speed_mean"], atol=0.5)
    np.testing.assert_allclose(replay["acc_lon_mean"], human.loc[replay.index, "acc_lon_mean"], atol=0.05)


def test_hard_braking_collisions_are_counted(nets: Path, policies: dict[str, Path], tmp_path: Path) -> None:
    # every eligible ego: some have a follower close enough to hit them before their log ends
    result = evaluate(_config(nets, [policies["brake"]], egos_per_recording=None), tmp_path / "brake")
    brake = result.episodes[result.episodes["policy"] == "brake"]
    hits = brake[brake["collision"] == 1]
    assert len(hits) >= 1
    assert (hits["end"] == "collision").all() and (hits["collision_with"] > 0).all()
    assert (hits["collision_time"] > 0).all() and hits[
        ["collision_x", "collision_y", "collision_s"]
    ].notna().all().all()
    assert np.isnan(brake.loc[brake["collision"] == 0, "collision_time"]).all()
    # braking at -4 m/s^2 (the action's full range) until standstill; the recorded acceleration is the
    # realised one (from the speeds), so it is 0 once the ego stands, not the commanded -4
    acc = np.concatenate(list(brake["samples_acc_lon"]))
    speed = np.concatenate(list(brake["samples_speed"])) / 3.6  # [m/s] at the start of each step
    dv = 4.0 * 0.2  # [m/s] one decision step (5 frames of 0.04 s) of full braking
    assert np.allclose(acc[speed > dv + 0.01], -4.0, atol=1e-3)
    assert np.allclose(acc[speed < 1e-6], 0.0) and (speed < 1e-6).any()
    assert (acc >= -4.0 - 1e-3).all() and (acc <= 1e-6).all()
    summary = summary_table(result.episodes).set_index("policy")
    assert summary.loc["brake", "collisions"] == len(hits)
    assert summary.loc["brake", "collision_rate"] == pytest.approx(len(hits) / len(brake))
    km = brake["distance"].sum() / 1000
    assert summary.loc["brake", "collisions_per_1000km"] == pytest.approx(len(hits) / km * 1000)
    assert summary.loc[HUMAN, "collisions"] == 0


def test_two_workers_give_the_same_episodes(
    nets: Path, policies: dict[str, Path], reference: pd.DataFrame, tmp_path: Path
) -> None:
    config = _config(nets, [policies["replay"], policies["brake"]], workers=2, batch_size=1)
    result = evaluate(config, tmp_path / "two")
    pd.testing.assert_frame_equal(_stable(result.episodes), _stable(reference))


def test_an_interrupted_run_resumes(
    nets: Path, policies: dict[str, Path], reference: pd.DataFrame, tmp_path: Path
) -> None:
    config = _config(nets, [policies["replay"], policies["brake"]])  # tasks of 8 episodes: 4 egos x 2
    out = tmp_path / "resumed"
    done = []

    def interrupt(n: int, total: int) -> None:
        done.append(n)
        if len(done) == 7:  # the Human task's 4 episodes, then 3 of the first policy task
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        evaluate(config, out, on_progress=interrupt)
    first = len(load_episodes(out))
    assert done == [1] * 7 and first == 7, "every finished episode is on disk, none of the task's others"
    result = evaluate(config, out)
    assert result.skipped == first and result.ran == 3 * EGOS - first
    pd.testing.assert_frame_equal(_stable(result.episodes), _stable(reference))
    # and nothing is left to do
    again = evaluate(config, out)
    assert again.ran == 0 and again.skipped == 3 * EGOS


def test_a_crashed_worker_loses_only_its_episode(nets: Path, tmp_path: Path) -> None:
    marker = tmp_path / "crash-armed"
    marker.touch()
    crash = CrashingBrake({"marker": str(marker)}, _identity(), ActionSpec()).save(tmp_path / "crash")
    config = _config(nets, [crash], egos_per_recording=8, workers=2)  # one task of 8 episodes
    out = tmp_path / "crashed"
    with pytest.raises(EvaluationError, match="worker process died"):
        evaluate(config, out)
    assert not marker.exists()
    saved = load_episodes(out)
    assert (saved["policy"] == "crash").sum() == CrashingBrake.crash_at - 1
    result = evaluate(config, out)  # the rerun skips what was saved and finishes the rest
    assert result.ran == 8 - (CrashingBrake.crash_at - 1) + (8 - (saved["policy"] == HUMAN).sum())
    clean = evaluate(config, tmp_path / "clean")  # marker gone: an uninterrupted run
    pd.testing.assert_frame_equal(_stable(result.episodes), _stable(clean.episodes))


def test_resume_refuses_other_settings(nets: Path, policies: dict[str, Path], tmp_path: Path) -> None:
    evaluate(_config(nets, [], egos_per_recording=1), tmp_path / "r")
    with pytest.raises(EvaluationError, match="seed"):
        evaluate(_config(nets, [], egos_per_recording=1, seed=1), tmp_path / "r")
    with pytest.raises(EvaluationError, match="no saved policy"):
        evaluate(_config(nets, [tmp_path / "nowhere"]), tmp_path / "r2")


def test_ray_backend_gives_the_same_episodes(
    nets: Path, policies: dict[str, Path], reference: pd.DataFrame, tmp_path: Path
) -> None:
    pytest.importorskip("ray")
    config = _config(nets, [policies["replay"], policies["brake"]], workers=2, backend="ray")
    result = evaluate(config, tmp_path / "ray")
    pd.testing.assert_frame_equal(_stable(result.episodes), _stable(reference))


def test_results_folder_layout(reference: pd.DataFrame, nets: Path, policies, tmp_path: Path) -> None:
    out = tmp_path / "layout"
    shutil.rmtree(out, ignore_errors=True)
    evaluate(_config(nets, [policies["brake"]], egos_per_recording=2), out)
    import json

    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["seed"] == 0 and manifest["recordings"] == ["track_07"]
    assert [p["label"] for p in manifest["policies"]] == ["brake"] and manifest["hdsumo_version"]
    assert len(manifest["egos"]["track_07"]) == 2
    assert list((out / "episodes").glob("*.parquet")) and not list((out / "episodes").glob(".*tmp"))
    summary = pd.read_csv(out / "summary.csv")
    assert set(summary["policy"]) == {HUMAN, "brake"}


def test_recorded_pairs_are_the_datasets(nets: Path) -> None:
    from hdsumo.data.dataset import DatasetConfig, scenario_pairs
    from hdsumo.datatypes.scenario import load_scenario
    from hdsumo.eval.human import recorded_pairs

    sc = load_scenario("track_07", nets)
    full = scenario_pairs(sc, DatasetConfig())
    egos = [int(v) for v in np.unique(full["vehicle"])[::7]]
    mine = recorded_pairs(sc, egos, DatasetConfig().frames_per_action)
    for ego in egos:
        rows = np.flatnonzero(full["vehicle"] == ego)
        rows = rows[np.argsort(full["frame"][rows])]
        np.testing.assert_allclose(mine[ego][0], full["obs"][rows], rtol=0, atol=1e-9)
        np.testing.assert_allclose(mine[ego][1], full["actions"][rows], rtol=0, atol=1e-9)


def test_reactive_traffic_and_fault_split(nets: Path, policies: dict[str, Path], tmp_path: Path) -> None:
    runs = {}
    for traffic in ("replay", "reactive"):
        config = _config(nets, [policies["brake"]], egos_per_recording=None, traffic=traffic)
        runs[traffic] = evaluate(config, tmp_path / traffic).episodes
        runs[traffic] = runs[traffic][runs[traffic]["policy"] == "brake"]
    replay, reactive = runs["replay"], runs["reactive"]
    hits = replay[replay["collision"] == 1]
    # a braking ego is mostly run into from behind by followers that follow their logs: not its fault (it
    # keeps its initial lateral speed, so now and then it drifts into a neighbour: its fault)
    assert len(hits) >= 1 and hits["collision_at_fault"].isin([0.0, 1.0]).all()
    assert (hits["collision_at_fault"] == 0).mean() >= 0.5
    assert (replay["handed_over"] == 0).all()
    # with reactive followers those collisions go away, and vehicles were handed over to SUMO
    assert reactive["collision"].sum() < len(hits) and reactive["handed_over"].sum() > 0
    summary = summary_table(pd.concat([replay, reactive.assign(policy="brake-reactive")])).set_index("policy")
    assert summary.loc["brake", "collisions_not_at_fault"] == (hits["collision_at_fault"] == 0).sum()
    assert summary.loc["brake", "collisions_at_fault"] + summary.loc[
        "brake", "collisions_not_at_fault"
    ] == len(hits)
    with pytest.raises(EvaluationError, match="traffic"):
        evaluate(
            _config(nets, [policies["brake"]], egos_per_recording=None, traffic="reactive"),
            tmp_path / "replay",
        )


def test_several_egos_at_once(nets: Path, policies: dict[str, Path], tmp_path: Path) -> None:
    result = evaluate(_config(nets, [policies["replay"]], egos_at_once=3), tmp_path / "multi")
    eps = result.episodes[result.episodes["policy"] == "replay"]
    assert result.failed == 0 and len(eps) == EGOS
    assert (eps["steps"] > 0).all() and np.isfinite(eps["speed_mean"]).all()


def test_human_decides_at_the_policys_interval_and_overlap_is_warned(
    nets: Path, highd_dir: Path, tmp_path: Path
) -> None:
    from typer.testing import CliRunner

    from hdsumo.agents.train import TrainConfig, run_training
    from hdsumo.cli import app
    from hdsumo.data.dataset import DatasetConfig

    k = 3  # not the environment's default 5
    run = tmp_path / "bc3"
    cfg = TrainConfig(algo="bc", train_recordings=(7,), val_recordings=(), scenario_root=str(nets),
                      highd_dir=str(highd_dir), frames_per_action=k, val_episodes=0)  # fmt: skip
    run_training(cfg, {"epochs": 1, "batch_size": 512}, run, status=lambda m: None)
    warned: list[str] = []
    result = evaluate(_config(nets, [run]), tmp_path / "out", warn=warned.append)
    assert warned == ["policy 'bc3' is evaluated on track_07, which its run trained or validated on"]
    manifest = pd.read_json(tmp_path / "out" / "manifest.json", typ="series")
    assert manifest["human_frames_per_action"] == k
    # the Human rows are the expert pairs at interval k, from the dataset's own builder
    data = build_dataset(["track_07"], DatasetConfig(frames_per_action=k), root=nets)
    tracks = load_recording(highd_dir, 7).tracks
    human = result.episodes[result.episodes["policy"] == HUMAN]
    assert len(human) == EGOS
    for _, ep in human.iterrows():
        pairs = np.flatnonzero(data.vehicle == ep["ego_id"])
        np.testing.assert_allclose(ep["samples_acc_lon"], data.actions[pairs, 0], atol=1e-5)
        t = tracks[tracks["id"] == ep["ego_id"]].sort_values("frame")
        speed = 3.6 * np.hypot(t["xVelocity"], t["yVelocity"]).to_numpy()
        np.testing.assert_allclose(ep["samples_speed"], speed[: int(ep["steps"]) * k : k], atol=0.02)
    policy = result.episodes[result.episodes["policy"] == "bc3"]
    assert (
        policy["duration"] <= human.set_index("ego_id").loc[policy["ego_id"], "duration"].to_numpy() + 0.2
    ).all()
    # the command line says it too
    out = CliRunner().invoke(app, ["evaluate", "-p", str(run), "-r", "7", "--scenario-root", str(nets),
                                   "-n", "1", "--out", str(tmp_path / "cli")])  # fmt: skip
    assert out.exit_code == 0, out.output
    assert "warning:" in out.output and "trained or validated on" in out.output


def test_policies_at_different_intervals_are_refused(nets: Path, tmp_path: Path) -> None:
    from hdsumo.agents.bc import BCPolicy

    folders = []
    for k in (3, 5):
        config = {"obs_dim": OBS_DIM, "hidden": [8], "activation": "relu", "frames_per_action": k}
        policy = BCPolicy(config, _identity(), ActionSpec())
        folders.append(policy.save(tmp_path / f"k{k}"))
    with pytest.raises(EvaluationError, match=r"different intervals \(\[3, 5\] frames\)"):
        evaluate(_config(nets, folders), tmp_path / "out")


@pytest.mark.parametrize(
    ("fields", "named"),
    [
        ({"rollouts": 10**9}, "rollouts"),  # the plan would list every episode
        ({"egos_at_once": 10**6}, "egos_at_once"),
        ({"egos_per_recording": 10**9}, "egos_per_recording"),
        ({"workers": 10**6}, "workers"),
        ({"batch_size": 10**9}, "batch_size"),
        ({"rollouts": 2.5}, "rollouts"),
        ({"recordings": (7, 1000)}, "recordings: not a recording id"),
    ],
)
def test_eval_config_is_bounded(fields: dict, named: str) -> None:
    """The Python API, the CLI and protocols share these checks: they are EvalConfig's."""
    from hdsumo.eval.evaluate import EvalConfig

    with pytest.raises(ValueError, match=f"^{named}"):
        EvalConfig(**({"recordings": (7,)} | fields))
