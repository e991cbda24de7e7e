"""The observation function and the road-frame geometry on hand-built scenes."""

from __future__ import annotations

import numpy as np

from hdsumo.datatypes.geometry import Road, obb_overlap
from hdsumo.datatypes.road_log import Others
from hdsumo.env.observation import NEIGHBOURS, OBS_DIM, ObservationConfig, feature_names, observe

ROAD = Road.from_markings(2, np.array([21.0, 24.5, 28.0, 31.5]), 0.0, 400.0)  # 3 lanes of 3.5 m, towards +x


def snapshot(rows: list[tuple[int, float, float, float]]) -> Others:
    """(id, s, d, v_lon) per vehicle; all 4.5 m x 1.8 m, heading along the road, no lateral speed."""
    a = np.array(rows, dtype=float)
    n = len(a)
    return Others.of(
        a[:, 0].astype(int),
        a[:, 1],
        a[:, 2],
        np.zeros(n),
        a[:, 3],
        np.zeros(n),
        np.full(n, 4.5),
        np.full(n, 1.8),
    )


def slot(obs: np.ndarray, name: str) -> np.ndarray:
    k = NEIGHBOURS.index(name)
    return obs[6 + 5 * k : 11 + 5 * k]


def test_neighbours_gaps_and_absence() -> None:
    mid, left, right = 5.25, 8.75, 1.75  # lane centres: middle, left (d larger), right
    snap = snapshot(
        [
            (1, 100.0, mid, 30.0),  # ego
            (2, 130.0, mid, 28.0),  # preceding, gap 30 - 4.5
            (3, 160.0, mid, 28.0),  # farther ahead in the lane: not the preceding one
            (4, 80.0, mid, 33.0),  # following, gap 20 - 4.5
            (5, 102.0, left, 31.0),  # left alongside (overlaps)
            (6, 150.0, left, 35.0),  # left preceding
            (7, 60.0, right, 25.0),  # right following
            (8, 350.0, right, 25.0),  # beyond the sensing range
        ]
    )
    obs = observe(snap, np.array([0]), ROAD, ObservationConfig(sensing_range=100.0))[0]
    assert obs.shape == (OBS_DIM,) == (len(feature_names()),)
    np.testing.assert_allclose(obs[:6], [30.0, 0.0, 0.0, 10.5 - mid - 0.9, mid - 0.9, 1])
    np.testing.assert_allclose(slot(obs, "preceding"), [1, 25.5, 0.0, -2.0, 0.0])
    np.testing.assert_allclose(slot(obs, "following"), [1, 15.5, 0.0, 3.0, 0.0])
    np.testing.assert_allclose(slot(obs, "leftAlongside"), [1, 2.0, 3.5, 1.0, 0.0])
    np.testing.assert_allclose(slot(obs, "leftPreceding"), [1, 45.5, 3.5, 5.0, 0.0])
    np.testing.assert_allclose(slot(obs, "rightFollowing"), [1, 35.5, -3.5, -5.0, 0.0])
    for absent in ("leftFollowing", "rightPreceding", "rightAlongside"):
        np.testing.assert_allclose(slot(obs, absent), [0, 100.0, 0, 0, 0])


def test_batched_egos_equal_single_calls() -> None:
    rng = np.random.default_rng(0)
    rows = [(i, rng.uniform(0, 400), rng.uniform(0.5, 10.0), rng.uniform(20, 40)) for i in range(1, 30)]
    snap = snapshot(rows)
    cfg = ObservationConfig()
    batch = observe(snap, np.arange(len(rows)), ROAD, cfg)
    for i in range(len(rows)):
        np.testing.assert_array_equal(batch[i], observe(snap, np.array([i]), ROAD, cfg)[0])


def test_road_frame_roundtrip_both_directions() -> None:
    for direction in (1, 2):
        road = Road.from_markings(direction, np.array([8.0, 11.7, 15.4]), 0.0, 400.0)
        s, d, psi = np.array([10.0, 200.0]), np.array([1.0, 5.0]), np.array([0.02, -0.05])
        x, y, angle = road.to_sumo(s, d, psi, np.array([4.5, 15.0]))
        np.testing.assert_allclose(road.to_road(x, y, angle, np.array([4.5, 15.0])), (s, d, psi), atol=1e-9)
        for k, length in enumerate((4.5, 15.0)):  # the one-vehicle fast path agrees with the vectorised one
            one = road.pose_to_sumo(float(s[k]), float(d[k]), float(psi[k]), length)
            np.testing.assert_allclose(one, (x[k], y[k], angle[k]), atol=1e-9)
        # d grows to the left of travel, and lane 0 is the rightmost lane
        assert road.lane_of(np.array([1.0, 5.0])).tolist() == [0, 1]
        assert (angle[0] < 180) == (direction == 2)


def test_box_overlap() -> None:
    ego = (0.0, 0.0, 0.0, 4.0, 2.0)
    others = (
        np.array([3.9, 4.1, 0.0, 3.0]),
        np.array([0.0, 0.0, 1.9, 1.6]),
        np.array([0.0, 0.0, 0.0, 0.6]),
        np.full(4, 4.0),
        np.full(4, 2.0),
    )
    # touching at 4.0 along s; the rotated box reaches into the ego's corner
    assert obb_overlap(ego, others).tolist() == [True, False, True, True]
