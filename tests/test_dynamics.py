"""The ego's point mass (hdsumo.datatypes.dynamics), against values worked out by hand."""

from __future__ import annotations

import math

import pytest

from hdsumo.datatypes.dynamics import heading, integrate


def test_one_frame_of_constant_acceleration() -> None:
    # s = 0 + 10 * 0.5 + 2 * 0.25 / 2 = 5.25; d = 1 + 0 + 1 * 0.25 / 2 = 1.125; v = 10 + 1, 0 + 0.5
    assert integrate(0.0, 1.0, 10.0, 0.0, 2.0, 1.0, 0.5) == pytest.approx((5.25, 1.125, 11.0, 0.5))


def test_braking_stops_without_reversing() -> None:
    # s = 1 * 0.5 - 4 * 0.25 / 2 = 0; v_lon = 1 - 2 = -1 -> held at 0; v_lat carries on
    assert integrate(0.0, 0.0, 1.0, 0.2, -4.0, 0.0, 0.5) == pytest.approx((0.0, 0.1, 0.0, 0.2))


def test_heading_follows_the_velocity() -> None:
    assert heading(10.0, 10.0) == pytest.approx(math.pi / 4)
    assert heading(10.0, -10.0) == pytest.approx(-math.pi / 4)
    assert heading(0.0, 0.0) == 0.0  # stopped: straight ahead
    assert heading(-1.0, 0.0) == 0.0  # never backwards
    assert heading(0.0, 1.0) == pytest.approx(math.pi / 2)  # stopped along the road, moving across it
