"""Reactive traffic's hand-over rule (hdsumo.env.handover) on hand-made traffic, without SUMO."""

from __future__ import annotations

import numpy as np

from hdsumo.env.handover import followers_to_hand_over, lanes_touched
from helpers import LANE_1, ROAD, others


def test_lanes_touched() -> None:
    assert lanes_touched(ROAD, LANE_1, 2.0) == [1]
    assert sorted(lanes_touched(ROAD, 4.0, 2.0)) == [0, 1]  # sides at d = 3 and 5 m
    assert lanes_touched(ROAD, 0.5, 2.0) == [0]  # the right side is off the road


def test_hand_over_rule() -> None:
    ego = dict(road=ROAD, s=50.0, d=LANE_1, v_lon=20.0, length=4.0, width=2.0)
    traffic = others(
        (1, 44.0, LANE_1, 0.0, 20.0, 0.0),  # gap (50 - 2) - (44 + 2) = 2 m < 5 m
        (2, 30.0, LANE_1, 0.0, 30.0, 0.0),  # gap 16 m closing at 10 m/s: time to collision 1.6 s < 3 s
        (3, 30.0, LANE_1, 0.0, 22.0, 0.0),  # gap 16 m closing at 2 m/s: 8 s
        (4, 60.0, LANE_1, 0.0, 10.0, 0.0),  # ahead
        (5, 46.0, 1.75, 0.0, 30.0, 0.0),  # in lane 0, beside the ego's way
        (6, 45.0, LANE_1, 0.0, 20.0, 0.0),  # near, but already handed over (not replayed)
    )
    rule = dict(others=traffic, replayed=np.array([1, 2, 3, 4, 5]))
    assert followers_to_hand_over(**ego, **rule, max_ttc=3.0, max_gap=5.0) == [1, 2]
    assert followers_to_hand_over(**ego, **rule, max_ttc=1.0, max_gap=1.0) == []
