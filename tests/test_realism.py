"""The realism score (WOSAC's meta-metric on highways): its estimators against hand-computed values, the
logs' own score as the upper bound, and real evaluations with rollouts: a driver replaying the logs scores
above one that always brakes, stochastic drivers run R times (resumably), deterministic ones once.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from conftest import LogReplay, _config
from hdsumo.agents.common import register_policy
from hdsumo.agents.constant import LABEL as FLOOR
from hdsumo.cli import app
from hdsumo.eval.evaluate import episode_seed, evaluate, save_reference
from hdsumo.eval.metrics import HUMAN
from hdsumo.eval.plan import stable_seed
from hdsumo.eval.realism import (
    BY_NAME,
    COLUMN,
    FEATURES,
    REALISM,
    Feature,
    bernoulli_log_likelihood,
    driver_table,
    ego_log_likelihoods,
    histogram_log_likelihood,
    histogram_probabilities,
    log_self_scores,
    meta_metric,
    score_table,
)
from hdsumo.eval.results import load_episodes
from hdsumo.study.pairwise import PAIRWISE_FILE
from hdsumo.study.report import write_report

EGOS = 3
ROLLOUTS = 3
NOISE = 1.0  # [m/s^2] of the noisy replay's sampled actions


@register_policy
class NoisyReplay(LogReplay):
    """:class:`LogReplay` plus Gaussian noise on its accelerations when it samples (seeded per episode)."""

    algo = "test-noisy-replay"
    rng = np.random.default_rng(0)

    def seed(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def _act(self, obs: np.ndarray, deterministic: bool) -> np.ndarray:
        acc = self.action_spec.from_env(super()._act(obs, deterministic))
        if not deterministic:
            acc = acc + self.rng.normal(0.0, NOISE, acc.shape)
        return self.action_spec.to_env(acc)


# ---------------------------------------------------------------------------------------------- estimators

TOY = Feature("toy", "m", "kinematic", 1.0, low=0.0, high=4.0, bins=4, pseudocount=0.5)


def test_histogram_against_hand_computed_values() -> None:
    # 0.5 -> bin 0; 1.5, 1.7 -> bin 1; 9 clipped into bin 3; NaN left out: counts (1, 2, 0, 1) + 0.5 each
    sims = np.array([0.5, 1.5, 1.7, 9.0, np.nan])
    np.testing.assert_allclose(histogram_probabilities(sims, TOY), np.array([1.5, 2.5, 0.5, 1.5]) / 6.0)
    # the upper edge belongs to the last bin, an inner edge to the bin above it, below the range to bin 0
    ll = histogram_log_likelihood(np.array([1.2, np.nan, -3.0, 4.0, 2.0]), sims, TOY)
    expected = np.log(np.array([2.5, np.nan, 1.5, 1.5, 0.5]) / 6.0)
    np.testing.assert_allclose(ll, expected)
    # nothing simulated: the smoothing alone, a uniform 1 / K
    np.testing.assert_allclose(histogram_log_likelihood(np.array([3.0]), np.zeros(0), TOY), [math.log(0.25)])


def test_bernoulli_against_hand_computed_values() -> None:
    sims = np.array([False, False, True, False])
    p_true = (1 + 0.001) / (4 + 0.002)
    assert bernoulli_log_likelihood(True, sims, 0.001) == pytest.approx(math.log(p_true))
    assert bernoulli_log_likelihood(False, sims, 0.001) == pytest.approx(math.log(1 - p_true))
    # a log that never collides under a driver that always does: nearly impossible, but finite
    assert bernoulli_log_likelihood(False, np.ones(8, bool), 0.001) == pytest.approx(math.log(0.001 / 8.002))


def _row(ego: int, speeds: list[float], policy: str = "p", collision: float = 0.0) -> dict:
    row = {"policy": policy, "recording": "track_07", "ego_id": ego, "collision": collision, "off_road": 0.0}
    for f in FEATURES:
        if not f.bernoulli:
            row[f"{COLUMN}{f.name}"] = np.full(len(speeds), np.nan)
    row[f"{COLUMN}speed"] = np.array(speeds)
    return row


def test_only_steps_both_have_are_scored() -> None:
    log = pd.Series(_row(1, [20.0, 20.0, 30.0, 30.0, 30.0], HUMAN))
    crashed = pd.DataFrame([_row(1, [20.0, 20.0, 21.0], collision=1.0)])  # ended after 3 of the log's 5
    ll = ego_log_likelihoods(log, crashed)
    speed = BY_NAME["speed"]  # 2.5 m/s bins: 20 and 21 share bin 8, 30 is bin 12
    p = histogram_probabilities(np.array([20.0, 20.0, 21.0]), speed)
    np.testing.assert_allclose(ll["speed"], np.log(p[[8, 8, 12]]))
    assert len(ll["acc_lon"]) == 0  # undefined everywhere: skipped
    assert ll["collision"] == pytest.approx([math.log(1 - 1.001 / 1.002)])


def test_the_logs_against_themselves_are_the_documented_upper_bound() -> None:
    logs = pd.DataFrame([_row(1, [20.0, 20.0, 30.0], HUMAN), _row(2, [10.0], HUMAN)])
    scores = log_self_scores(logs)
    # per ego one "rollout", its own log: a value in a bin holding n_b of its n values has (n_b + a) /
    # (n + K a); the recording's likelihood is exp of the mean over every scored step of both egos
    a, k = 0.1, 20
    steps = [(2 + a) / (3 + k * a)] * 2 + [(1 + a) / (3 + k * a)] + [(1 + a) / (1 + k * a)]
    assert scores["speed"] == pytest.approx(math.exp(np.mean(np.log(steps))))
    never = (1 + 0.001) / (1 + 0.002)  # a log that does not collide, scored under itself
    assert scores["collision"] == pytest.approx(never) and scores["off_road"] == pytest.approx(never)
    defined = {n: scores[n] for n in ("speed", "collision", "off_road")}
    assert scores[REALISM] == pytest.approx(meta_metric(defined)) and scores[REALISM] < 1.0
    # a driver whose rollouts are the logs scores exactly that
    twin = score_table(pd.concat([logs, logs.assign(policy="twin")], ignore_index=True))
    twin = twin.set_index("policy")
    assert twin.loc["twin", REALISM] == pytest.approx(scores[REALISM])
    assert twin.loc[HUMAN, REALISM] == pytest.approx(scores[REALISM])
    # seeds NAME-sK are one driver, its score the mean over seeds of each seed's mean over recordings
    seeds = pd.concat([logs, logs.assign(policy="X-s0"), logs.assign(policy="X-s1", collision=1.0)])
    table = driver_table(seeds.reset_index(drop=True), [HUMAN, "X-s0", "X-s1"]).set_index("driver")
    assert list(table.index) == [HUMAN, "X"] and table.loc["X", "seeds"] == 2
    crashing = score_table(seeds.reset_index(drop=True)).set_index("policy").loc["X-s1", REALISM]
    assert table.loc["X", REALISM] == pytest.approx((scores[REALISM] + crashing) / 2)


BUCKETS = ("kinematic", "interactive", "map")


def test_the_weights_are_one_table_summing_to_one() -> None:
    assert sum(f.weight for f in FEATURES) == pytest.approx(1.0)
    buckets = {b: sum(f.weight for f in FEATURES if f.bucket == b) for b in BUCKETS}
    assert buckets == pytest.approx({"kinematic": 0.2, "interactive": 0.45, "map": 0.35})  # WOSAC 2024's
    assert all(f.source for f in FEATURES)


# ---------------------------------------------------------------------------------------------- real runs


@pytest.fixture(scope="module")
def rollouts(nets: Path, policies: dict[str, Path], tmp_path_factory: pytest.TempPathFactory):  # noqa: F811
    """The replaying, the braking, the noisy (R rollouts) and the constant-velocity drivers on 3 egos."""
    root = tmp_path_factory.mktemp("realism")
    noisy = NoisyReplay.load(policies["replay"])
    noisy_dir = noisy.save(root / "noisy")
    cv = save_reference(root / "reference", [str(policies["replay"])])
    folders = [policies["replay"], policies["brake"], noisy_dir, cv]
    out = root / "out"
    config = _config(nets, folders, egos_per_recording=EGOS, stochastic=(str(noisy_dir),), rollouts=ROLLOUTS)
    result = evaluate(config, out)
    assert result.failed == 0
    return out, config, result.episodes


def test_stochastic_drivers_run_r_times_deterministic_once(rollouts) -> None:
    out, config, episodes = rollouts
    counts = episodes.groupby("policy").size()
    assert counts["noisy"] == EGOS * ROLLOUTS
    assert counts["replay"] == counts["brake"] == counts[FLOOR] == counts[HUMAN] == EGOS
    noisy = episodes[episodes["policy"] == "noisy"]
    assert sorted(noisy["rollout"].unique()) == list(range(ROLLOUTS))
    for _, ep in noisy.iterrows():
        assert ep["seed"] == episode_seed(0, "noisy", "track_07", ep["ego_id"], ep["rollout"])
    # different seeds, different episodes; rollout 0 keeps the seed episodes had before rollouts existed
    for _, ego in noisy.groupby("ego_id"):
        assert ego["seed"].nunique() == ROLLOUTS
        assert len({tuple(np.round(v, 4)) for v in ego["samples_acc_lon"]}) == ROLLOUTS
    first = episodes[episodes["rollout"] == 0]
    for _, ep in first.iterrows():
        assert ep["seed"] == stable_seed(0, ep["policy"], ep["recording"], ep["ego_id"])
    # the step-aligned features travel with every row, one value per decision step
    for _, ep in episodes.iterrows():
        assert len(ep[f"{COLUMN}speed"]) == ep["steps"] == len(ep[f"{COLUMN}thw"])
    # a rerun skips every rollout; one more rollout runs only that one per ego of the sampling driver
    assert evaluate(config, out).ran == 0
    from dataclasses import replace

    more = evaluate(replace(config, rollouts=ROLLOUTS + 1), out)
    assert more.ran == EGOS and more.skipped == len(episodes)
    assert len(load_episodes(out)) == len(episodes) + EGOS


def test_following_the_logs_scores_above_braking_and_the_brackets_hold(rollouts, tmp_path: Path) -> None:
    out = rollouts[0]
    episodes = load_episodes(out)  # with the rollout another test may have added
    table = driver_table(episodes, [HUMAN, "replay", "noisy", "brake", FLOOR]).set_index("driver")
    realism = table[REALISM]
    assert ((realism > 0) & (realism < 1)).all(), realism
    assert realism["replay"] > realism["brake"], realism
    assert realism[HUMAN] >= realism["replay"] > realism[FLOOR], realism
    assert (table["low"] <= realism).all() and (realism <= table["high"]).all()
    # braking is unlike the human's acceleration; collisions cost it where its followers hit it
    assert table.loc["replay", "acc_lon"] > table.loc["brake", "acc_lon"]
    # the report: the section, its CSV; every other table counts one episode per (policy, ego)
    files = write_report([out], tmp_path / "report")
    text = (tmp_path / "report" / "report.md").read_text()
    assert "## Realism" in text and "Human (upper bound)" in text and f"{FLOOR} (floor)" in text
    assert tmp_path / "report" / "realism.csv" in files
    csv = pd.read_csv(tmp_path / "report" / "realism.csv").set_index("driver")
    assert csv.loc["noisy", REALISM] == pytest.approx(realism["noisy"])
    assert csv.loc["noisy", "rollouts"] == ROLLOUTS + 1 and csv.loc["brake", "rollouts"] == 1
    comparison = pd.read_csv(tmp_path / "report" / "comparison.csv", index_col="metric")
    assert comparison.loc["episodes", "noisy"] == EGOS
    # each driver against the others: the same realism figures, their differences, collisions at fault
    assert "## Each driver against the others" in text
    compared = json.loads((tmp_path / "report" / PAIRWISE_FILE).read_text())
    scores = compared["realism"]
    assert scores["drivers"]["noisy"][0] == pytest.approx(realism["noisy"])
    diff, low, high = scores["differences"]["replay - brake"]
    assert diff == pytest.approx(realism["replay"] - realism["brake"])
    # one recording and one seed: nothing to resample, so no interval (not a [v, v] that claims certainty)
    assert low is None and high is None
    first = episodes[episodes["rollout"] == 0]
    for driver, (value, low, high) in compared["collisions at fault per episode"]["drivers"].items():
        mine = first[first["policy"] == driver]
        assert value == pytest.approx((mine["collision_at_fault"] == 1.0).mean()), driver
        assert low is None and high is None


def test_cli_rollouts_and_the_constant_velocity_reference(nets: Path, policies, tmp_path: Path) -> None:  # noqa: F811
    bad = CliRunner().invoke(app, ["evaluate", "-p", str(policies["brake"]), "-r", "7",
                                   "--scenario-root", str(nets), "--rollouts", "0",
                                   "--out", str(tmp_path / "bad")])  # fmt: skip
    assert bad.exit_code == 2 and "--rollouts" in bad.output
    assert not (tmp_path / "bad").exists()
    from hdsumo.agents.bc import BCPolicy
    from hdsumo.agents.common import ActionSpec, Normaliser
    from hdsumo.env.observation import OBS_DIM

    # a continuous BC is a regression: nothing to sample, so it runs once whatever --stochastic says
    identity = Normaliser(np.zeros(OBS_DIM, np.float32), np.ones(OBS_DIM, np.float32))
    bc = BCPolicy({"obs_dim": OBS_DIM, "hidden": [8], "activation": "relu"}, identity, ActionSpec())
    bc_dir = bc.save(tmp_path / "bc")
    ok = CliRunner().invoke(app, ["evaluate", "-p", str(policies["brake"]), "-p", str(bc_dir), "-r", "7",
                                  "--scenario-root", str(nets), "-n", "1", "--rollouts", "2", "--stochastic",
                                  "--constant-velocity", "--out", str(tmp_path / "ok")])  # fmt: skip
    assert ok.exit_code == 0, ok.output
    episodes = load_episodes(tmp_path / "ok")
    counts = episodes.groupby("policy").size()
    assert counts["brake"] == 2 and counts["bc"] == counts[FLOOR] == counts[HUMAN] == 1
    manifest = pd.read_json(tmp_path / "ok" / "manifest.json", typ="series")
    assert {p["label"]: p["deterministic"] for p in manifest["policies"]} == {
        "brake": False, "bc": True, FLOOR: True
    }  # fmt: skip


def test_a_results_folder_from_before_rollouts_resumes(nets: Path, policies, tmp_path: Path) -> None:  # noqa: F811
    import pyarrow.parquet as pq

    config = _config(nets, [policies["brake"]], egos_per_recording=2)
    first = evaluate(config, tmp_path / "old")
    for part in (tmp_path / "old" / "episodes").glob("part-*.parquet"):  # as written before rollouts
        table = pq.read_table(part)
        pq.write_table(table.drop(["rollout"]), part)
    again = evaluate(config, tmp_path / "old")
    assert again.ran == 0 and again.skipped == len(first.episodes)
    assert (again.episodes["rollout"] == 0).all()
