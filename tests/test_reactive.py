"""Reactive traffic on a constructed scene: an ego braking hard in front of a close follower."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hdsumo.converters.highd import (
    TRACKS_COLUMNS,
    TRACKS_META_COLUMNS,
    RecordingMeta,
    load_recording,
    write_recording,
)
from hdsumo.converters.highd_format import lane_ids_from_y
from hdsumo.converters.scenario import convert_recording
from hdsumo.env import HighDEnv
from hdsumo.env.observation import NEIGHBOURS

UPPER = np.array([8.0, 11.75, 15.5, 19.25])
LOWER = np.array([21.0, 24.75, 28.5, 32.25])
SPEED = 30.0  # [m/s] both vehicles, in the middle lower lane, towards +x
FRAMES = 300  # 12 s


def _track(vid: int, x_front0: float, length: float = 4.5, width: float = 1.8) -> tuple[pd.DataFrame, dict]:
    frame = np.arange(1, FRAMES + 1)
    x_front = x_front0 + SPEED * (frame - 1) / 25
    yc = (LOWER[1] + LOWER[2]) / 2
    t = pd.DataFrame(0.0, index=range(FRAMES), columns=list(TRACKS_COLUMNS))
    t["frame"], t["id"] = frame, vid
    t["x"], t["y"], t["width"], t["height"] = x_front - length, yc - width / 2, length, width
    t["xVelocity"] = SPEED
    t["laneId"] = lane_ids_from_y(np.full(FRAMES, yc), UPPER, LOWER)
    meta = {
        "id": vid,
        "width": length,
        "height": width,
        "initialFrame": 1,
        "finalFrame": FRAMES,
        "numFrames": FRAMES,
        "class": "Car",
        "drivingDirection": 2,
        "traveledDistance": SPEED * 12,
        "minXVelocity": SPEED,
        "maxXVelocity": SPEED,
        "meanXVelocity": SPEED,
        "minDHW": -1,
        "minTHW": -1,
        "minTTC": -1,
        "numLaneChanges": 0,
    }
    return t, meta


@pytest.fixture(scope="module")
def scene(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Recording 50: a leader (id 1) and a follower (id 2) 20 m behind it, both at 30 m/s, for 12 s."""
    data = tmp_path_factory.mktemp("scene")
    (t1, m1), (t2, m2) = _track(1, 60.0), _track(2, 35.5)
    meta = RecordingMeta(
        id=50,
        frame_rate=25,
        location_id=1,
        speed_limit=-1,
        month="01.2018",
        week_day="Mon",
        start_time="10:00",
        duration=12.0,
        total_driven_distance=720.0,
        total_driven_time=24.0,
        num_vehicles=2,
        num_cars=2,
        num_trucks=0,
        upper_lane_markings=UPPER,
        lower_lane_markings=LOWER,
    )
    write_recording(data, meta, pd.DataFrame([m1, m2])[list(TRACKS_META_COLUMNS)], pd.concat([t1, t2]))
    root = data / "nets"
    convert_recording(load_recording(data, 50), root)
    return root


def _brake_in_front(scene: Path, traffic: str) -> tuple[dict, list[float]]:
    env = HighDEnv(scenarios=("track_50",), scenario_root=str(scene), traffic=traffic, frames_per_action=1)
    follower_speed = []
    k = NEIGHBOURS.index("following")
    try:
        obs, info = env.reset(options={"ego_id": 1})
        for _ in range(FRAMES):
            obs, _, term, trunc, info = env.step(np.array([-1.0, 0.0], dtype=np.float32))
            if obs[6 + 5 * k]:
                follower_speed.append(float(obs[0] + obs[6 + 5 * k + 3]))
            if term or trunc:
                break
    finally:
        env.close()
    return info, follower_speed


def test_replay_mode_rear_end_is_not_the_egos_fault(scene: Path) -> None:
    info, _ = _brake_in_front(scene, "replay")
    assert info["collision"] and info["collision_with"] == 2
    assert info["collision_at_fault"] is False
    assert info["handed_over"] == []


def test_reactive_follower_brakes_smoothly(scene: Path) -> None:
    info, speeds = _brake_in_front(scene, "reactive")
    assert not info["collision"], info
    assert info["handed_over"] == [2]
    v = np.array(speeds)
    assert v[0] == pytest.approx(SPEED, abs=0.05) and v.min() < 5.0  # it slowed down behind the ego
    # continuous: no jump beyond SUMO's emergency deceleration (9 m/s^2) over one 0.04 s frame
    assert np.abs(np.diff(v)).max() <= 9.0 * 0.04 + 1e-4  # float32 observations
