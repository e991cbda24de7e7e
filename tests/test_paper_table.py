"""The seed paper's Table 3 aggregation and the bootstrap intervals, on constructed data with known
answers."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from hdsumo.common.stats import bootstrap, mean_over_recordings, paired_difference, ratio, total
from hdsumo.eval.metrics import HUMAN
from hdsumo.eval.results import drivers_of
from hdsumo.study.paper_table import markdown, paper_table


def _episode(policy: str, recording: str, collision: int, speeds, accs, lane_changes: int, km: float) -> dict:
    return {
        "policy": policy,
        "recording": recording,
        "ego_id": 0,
        "collision": float(collision),
        "distance": 1000.0 * km,
        "lane_changes": float(lane_changes),
        "samples_speed": np.asarray(speeds, dtype=np.float32),
        "samples_acc_lon": np.asarray(accs, dtype=np.float32),
    }


@pytest.fixture
def episodes() -> pd.DataFrame:
    """Driver A with two seeds on recordings r1 (two episodes) and r2 (one), and Human (one seed)."""
    rows = [
        # seed 0: r1 has 2 collisions in 2 episodes, r2 none
        _episode("A-s0", "r1", 1, [100, 100], [1.0, -1.0], 1, 1.0),
        _episode("A-s0", "r1", 1, [80, 80], [0.0, 0.0], 0, 1.0),
        _episode("A-s0", "r2", 0, [120], [2.0], 2, 2.0),
        # seed 1: one collision in r2
        _episode("A-s1", "r1", 0, [90, 90], [0.0, 0.0], 0, 1.0),
        _episode("A-s1", "r1", 0, [90, 90], [0.0, 0.0], 0, 1.0),
        _episode("A-s1", "r2", 1, [110], [-2.0], 0, 2.0),
        _episode(HUMAN, "r1", 0, [100, 100], [0.5, 0.5], 1, 1.0),
        _episode(HUMAN, "r1", 0, [100, 100], [0.5, 0.5], 0, 1.0),
        _episode(HUMAN, "r2", 0, [100], [0.5], 0, 2.0),
    ]
    return pd.DataFrame(rows)


def test_drivers_group_seed_labels() -> None:
    assert drivers_of(["BC-s0", "BC-s1", "BC-MDN-s0", "brake"]) == {
        "BC": ["BC-s0", "BC-s1"],
        "BC-MDN": ["BC-MDN-s0"],
        "brake": ["brake"],
    }


def test_paper_aggregation_known_answers(episodes: pd.DataFrame) -> None:
    t = paper_table(episodes, ["A-s0", "A-s1"], samples=200)
    v = {name: t.values[name, "A"].value for name, _ in t.values if _ == "A"}
    # collisions per recording: seed 0 (2 + 0) / 2 = 1, seed 1 (0 + 1) / 2 = 0.5; mean over seeds 0.75
    assert v["collisions_per_recording"] == pytest.approx(0.75)
    # per episode: 2/3 and 1/3 -> 0.5; per 1,000 km: 2/4 km and 1/4 km -> 500 and 250 -> 375
    assert v["collision_rate"] == pytest.approx(0.5)
    assert v["collisions_per_1000km"] == pytest.approx(375.0)
    # velocity: seed 0 r1 mean of (100, 100, 80, 80) = 90, r2 120 -> 105; seed 1 (90 + 110) / 2 = 100
    assert v["velocity"] == pytest.approx(102.5)
    # acceleration: seed 0 r1 0, r2 2 -> 1; seed 1 r1 0, r2 -2 -> -1; signed 0, absolute (1 + 1) / 2 = 1
    assert v["acceleration"] == pytest.approx(0.0)
    assert v["acceleration_abs"] == pytest.approx((0.5 * (0.5 + 2.0) + 0.5 * (0 + 2.0)) / 2)
    # lane changes: seed 0 three in three episodes, seed 1 none: per driver 0.5, total 1.5
    assert v["lane_changes_per_driver"] == pytest.approx(0.5)
    assert v["lane_changes_total"] == pytest.approx(1.5)
    h = {name: t.values[name, HUMAN].value for name, d in t.values if d == HUMAN}
    assert h["velocity"] == pytest.approx(100.0) and h["acceleration"] == pytest.approx(0.5)
    assert h["lane_changes_per_driver"] == pytest.approx(1 / 3) and h["collisions_per_recording"] == 0.0
    assert list(t.drivers) == [HUMAN, "A"] and t.recordings == ["r1", "r2"]
    # every interval holds its figure (a Human without variance has a point interval)
    for x in t.values.values():
        assert x.low - 1e-9 <= x.value <= x.high + 1e-9
    assert t.values["velocity", HUMAN].low == t.values["velocity", HUMAN].high == 100.0


def test_markdown_prints_published_figures_beside(episodes: pd.DataFrame) -> None:
    t = paper_table(episodes, ["A-s0", "A-s1"], samples=50)
    md = markdown(t, {"A": {"velocity": 98.964}, HUMAN: {"lane_changes_per_driver": 0.17}}, "paper")
    lines = md.splitlines()
    i = next(i for i, line in enumerate(lines) if line.startswith("| Velocity |"))
    assert (
        "102" in lines[i]
        and lines[i + 1].startswith("| | ↳ published (paper)")
        and "**98.964**" in lines[i + 1]
    )
    assert "A (2 seeds)" in lines[0] and "**0.17**" in md


def test_bootstrap_interval_on_known_data() -> None:
    # one seed, 40 recordings with values 0..39: the mean's interval is about mean +- 1.96 sd / sqrt(n)
    x = np.arange(40, dtype=float)[None, :]
    iv = bootstrap(mean_over_recordings("x"), {"x": x}, samples=4000)
    se = x.std() / np.sqrt(40)
    assert iv.value == pytest.approx(19.5)
    assert iv.low == pytest.approx(19.5 - 1.96 * se, abs=0.6) and iv.high == pytest.approx(
        19.5 + 1.96 * se, abs=0.6
    )
    # constant data: no spread at all
    iv = bootstrap(ratio("n", "d"), {"n": np.ones((3, 5)), "d": 2 * np.ones((3, 5))}, samples=100)
    assert (iv.value, iv.low, iv.high) == (0.5, 0.5, 0.5)
    iv = bootstrap(total("n"), {"n": np.ones((1, 5))}, samples=100)
    assert iv.value == 5.0


def test_paired_difference_sees_a_shift_the_recordings_hide() -> None:
    # recordings differ a lot, a is always 1 above b: unpaired intervals overlap, the paired one is tight
    base = np.linspace(0, 100, 15)[None, :]
    a, b = {"x": base + 1.0}, {"x": base}
    stat = mean_over_recordings("x")
    ia, ib = bootstrap(stat, a, samples=500), bootstrap(stat, b, samples=500)
    assert ia.low < ib.high  # overlapping on their own
    diff = paired_difference(stat, a, b, samples=500)
    assert diff.value == pytest.approx(1.0) and diff.low == pytest.approx(1.0) and diff.excludes(0.0)
    same = paired_difference(stat, b, b, samples=500)
    assert not same.excludes(0.0)


def test_orderings_measured_and_published() -> None:
    rows = [
        _episode("A-s0", "r1", 2, [130], [0], 0, 1),
        _episode("B-s0", "r1", 1, [100], [0], 0, 1),
        _episode(HUMAN, "r1", 0, [104], [0], 0, 1),
    ]
    t = paper_table(pd.DataFrame(rows), ["A-s0", "B-s0"], samples=20)
    published = {
        "A": {"collisions_per_recording": 1.0, "velocity": 104.0},
        "B": {"collisions_per_recording": 3.0},
    }
    md = markdown(t, published)
    assert (
        "- collisions per test recording (fewest collisions per test recording first): measured B < A; "
        "published A < B" in md
    )
    # B's published velocity is missing: the velocity ranking is the measured one alone
    assert "- mean velocity (mean velocity closest to Human's first): measured B < A\n" in md + "\n"
