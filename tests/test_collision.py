"""Collisions and fault as pure functions of road-frame boxes (hdsumo.env.collision): values worked out by
hand.

Road: three 3.5 m lanes (lane edges at d = 0, 3.5, 7, 10.5 m). The ego is 4 m x 2 m.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hdsumo.datatypes.geometry import half_extents
from hdsumo.datatypes.road_log import Others
from hdsumo.env.collision import at_fault, first_overlap, follower_gap, is_cut_in
from helpers import LANE_1, ROAD, others


def test_half_extents_of_turned_boxes() -> None:
    reach_s, reach_d = half_extents(np.array([0.0, math.pi / 2]), np.array([4.0, 4.0]), np.array([2.0, 2.0]))
    np.testing.assert_allclose(reach_s, [2.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(reach_d, [1.0, 2.0], atol=1e-12)


def test_first_overlap() -> None:
    ego = (0.0, LANE_1, 0.0, 4.0, 2.0)
    touching = (1, 4.0, LANE_1, 0.0, 0.0, 0.0)  # its rear on the ego's front bumper: no overlap
    ahead = (2, 3.9, LANE_1, 0.0, 0.0, 0.0)  # 0.1 m into the ego's front
    beside = (3, 0.0, LANE_1 + 1.95, 0.0, 0.0, 0.0)  # 0.05 m into its left side
    assert first_overlap(*ego, others(touching)) is None
    assert first_overlap(*ego, others(touching, ahead, beside)) == 1
    assert first_overlap(*ego, others(touching, beside)) == 1
    assert first_overlap(*ego, Others(np.zeros(0), np.zeros((0, 9)))) is None
    # turned across the road: 4 m along d, so its near side is at d = centre - 2
    across = (4, 0.0, LANE_1 + 2.9, math.pi / 2, 0.0, 0.0)  # near side 0.1 m into the ego's left side
    clear = (5, 0.0, LANE_1 + 3.1, math.pi / 2, 0.0, 0.0)
    assert first_overlap(*ego, others(clear, across)) == 1
    assert first_overlap(*ego, others(clear)) is None


def test_fault() -> None:
    ego = dict(s=0.0, d=LANE_1, v_lat=0.0, length=4.0, width=2.0)
    hit = others(
        (1, 3.9, LANE_1, 0.0, 20.0, 0.0),  # ahead, end to end: the ego ran into it
        (2, -3.9, LANE_1, 0.0, 30.0, 0.0),  # behind, end to end: it ran into the ego
    )
    assert at_fault(**ego, others=hit, k=0, cut_in=False) is True
    assert at_fault(**ego, others=hit, k=1, cut_in=False) is False
    assert at_fault(**ego, others=hit, k=1, cut_in=True) is True  # the ego had just cut in
    # side by side (overlap 3.5 m along the road, 0.1 m across): whoever moved towards the other faster
    beside = others((3, 0.5, LANE_1 + 1.9, 0.0, 20.0, 0.0), (4, 0.5, LANE_1 + 1.9, 0.0, 20.0, -0.8))
    swerving = {**ego, "v_lat": 0.5}
    assert at_fault(**swerving, others=beside, k=0, cut_in=False) is True  # 0.5 m/s towards a steady one
    assert at_fault(**swerving, others=beside, k=1, cut_in=False) is False  # it came 0.8 m/s towards the ego
    assert at_fault(**ego, others=beside, k=0, cut_in=False) is False  # nobody moved across


def test_cut_in_and_follower_gap() -> None:
    assert is_cut_in(1.0, 5.0, window=3.0, min_gap=10.0)
    assert is_cut_in(3.0, 5.0, window=3.0, min_gap=10.0)  # the window's end counts
    assert not is_cut_in(3.5, 5.0, window=3.0, min_gap=10.0)
    assert not is_cut_in(1.0, 12.0, window=3.0, min_gap=10.0)
    near = others(
        (1, 40.0, LANE_1, 0.0, 20.0, 0.0),  # behind in lane 1: gap (50 - 2) - (40 + 2) = 6 m
        (2, 30.0, LANE_1, 0.0, 20.0, 0.0),  # farther behind: 16 m
        (3, 43.0, 1.75, 0.0, 20.0, 0.0),  # lane 0
        (4, 60.0, LANE_1, 0.0, 20.0, 0.0),  # ahead
    )
    assert follower_gap(ROAD, 50.0, 4.0, near, lane=1) == pytest.approx(6.0)
    assert follower_gap(ROAD, 50.0, 4.0, near, lane=0) == pytest.approx(3.0)  # (50 - 2) - (43 + 2)
    assert follower_gap(ROAD, 50.0, 4.0, near, lane=2) == math.inf
