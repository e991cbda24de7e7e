"""The one definition of an episode's lane changes and distance (hdsumo.env.trace), counted alike for a
policy's episode, the Human baseline and every recorded vehicle, and the episode row's declared columns
(hdsumo.eval.episodes)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hdsumo.datatypes.scenario import load_scenario
from hdsumo.env.observation import OBS_DIM
from hdsumo.env.trace import EVENT_COLUMNS, Trace, distance, episode_events, lane_changes, recorded_counts
from hdsumo.eval.episodes import (
    ALL_VEHICLE_COLUMNS,
    FAILED_COLUMNS,
    check_columns,
    episode_columns,
    episode_row,
    failed_row,
)
from helpers import highd_lane_ids


@pytest.mark.parametrize(
    ("lanes", "changes"),
    [
        ([], 0),
        ([1], 0),
        ([1, 1, 1], 0),
        ([0, 1], 1),
        ([0, 1, 1, 0], 2),  # there and back
        ([1, 2, 1, 1], 2),  # a one-frame flicker counts twice: the environment's rule has no hysteresis
        ([0, 1, 2, 2], 2),  # across two lanes
        ([1, -1, 1], 0),  # off the carriageway and back into the same lane: none
        ([1, -1, -1, 2], 1),  # off it and back into another: one
        ([-1, 2, 2], 0),  # off-carriageway entries count nothing
    ],
)
def test_lane_changes_of_lane_sequences(lanes: list[int], changes: int) -> None:
    assert lane_changes(lanes) == changes
    assert lane_changes(np.asarray(lanes, dtype=np.int64)) == changes
    # frame by frame, as the environment counts: (its lane, its lane now), from a start on the road
    if lanes and lanes[0] >= 0:
        lane, count = lanes[0], 0
        for now in lanes[1:]:
            if lane_changes((lane, now)):
                count, lane = count + 1, now
        assert count == changes


def test_distance_sums_the_steps_as_the_environment_accrues_them() -> None:
    s = np.array([-419.2, -416.13, -412.7, -409.41, -0.3])
    accrued = 0.0
    for a, b in zip(s[:-1], s[1:], strict=True):
        accrued += distance((a, b))
    assert distance(s) == accrued  # bit for bit
    assert distance(s) == pytest.approx(s[-1] - s[0], abs=1e-9)
    assert distance([5.0]) == 0.0 and distance([]) == 0.0
    assert distance([3.0, 1.0]) == -2.0  # backwards is negative


def test_recorded_counts_cover_the_frames_a_policy_drives() -> None:
    frame = np.arange(100, 113)  # 13 frames, k = 5: decisions at 100, 105; truncated at 108 (108 + 5 > 112)
    s = np.arange(13, dtype=np.float64) * 2.0
    lane = np.array([0] * 8 + [1] * 5)  # a change at frame 108, the episode's last: counted
    assert recorded_counts(frame, s, lane, 5) == (distance(s[[0, 5, 8]]), 1)
    lane = np.array([0] * 9 + [1] * 4)  # a change after it: not
    assert recorded_counts(frame, s, lane, 5) == (distance(s[[0, 5, 8]]), 0)
    assert recorded_counts(frame, s, lane, 1) == (distance(s), 1)  # k = 1: every frame, to the last
    assert recorded_counts(frame[:1], s[:1], lane[:1], 5) == (0.0, 0)


def test_logged_lane_ids_count_as_road_frame_lanes(nets: Path, highd_dir: Path) -> None:
    # highD's lane ids (which the Human and paper table once counted) and the road-frame lanes of the
    # centres (the environment's) give every recorded vehicle the same lane changes
    sc = load_scenario("track_07", nets)
    traj = sc.trajectories.assign(lane_id=highd_lane_ids(highd_dir, 7, sc.trajectories))
    traj = traj.sort_values(["id", "frame"])
    changed = 0
    for _, g in traj.groupby("id", sort=True):
        road = sc.road(int(g["direction"].iloc[0]))
        _, d, _ = road.to_road(*(g[c].to_numpy() for c in ("x", "y", "angle", "length")))
        logged = lane_changes(g["lane_id"].to_numpy())
        assert lane_changes(road.lane_of(d)) == logged
        changed += logged > 0
    assert changed >= 3  # the recording has lane changes to compare


def _trace(t: int = 4) -> Trace:
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(t, OBS_DIM))
    return Trace(obs, rng.normal(size=(t, 2)), 0.2, np.zeros(t), 100.0, 1)


def test_episode_row_has_the_declared_columns() -> None:
    trace = _trace()
    row = episode_row("BC", "bc", "track_07", 3, 11, 0, trace, episode_events(len(trace.obs)), 0.5)
    assert [(name, type(row[name]).__name__) for name, _ in episode_columns()][:4] == [
        ("policy", "str"), ("algo", "str"), ("recording", "str"), ("ego_id", "int")
    ]  # fmt: skip
    assert list(row) == [name for name, _ in episode_columns()]
    assert row["distance"] == 100.0 and row["lane_changes"] == 1.0 and row["rollout"] == 0
    assert list(episode_events(3))[: len(EVENT_COLUMNS)] == [name for name, _ in EVENT_COLUMNS]
    assert list(failed_row("BC", "track_07", 3, 0, 11, "E: x")) == [name for name, _ in FAILED_COLUMNS]


def test_a_row_off_its_schema_is_refused() -> None:
    trace = _trace()
    events = episode_events(len(trace.obs))
    with pytest.raises(ValueError, match=r"missing columns \['handed_over'\], unknown columns \[\]"):
        episode_row(
            "BC",
            "bc",
            "track_07",
            3,
            11,
            0,
            trace,
            {k: v for k, v in events.items() if k != "handed_over"},
            0.5,
        )
    with pytest.raises(ValueError, match=r"missing columns \[\], unknown columns \['lap_time'\]"):
        episode_row("BC", "bc", "track_07", 3, 11, 0, trace, {**events, "lap_time": 1.0}, 0.5)
    with pytest.raises(ValueError, match="unknown episode events"):
        episode_events(3, lap_time=1.0)
    with pytest.raises(ValueError, match="column 'steps' holds str"):
        episode_row("BC", "bc", "track_07", 3, 11, 0, trace, {**events, "steps": "4"}, 0.5)
    with pytest.raises(ValueError, match="out of the declared order"):
        check_columns(["recording", "policy"], (("policy", "str"), ("recording", "str")), "rows")
    with pytest.raises(ValueError, match=r"every-vehicle rows: missing columns \['samples_acc_lon'\]"):
        check_columns([n for n, _ in ALL_VEHICLE_COLUMNS[:-1]], ALL_VEHICLE_COLUMNS, "every-vehicle rows")
