"""The road frame of one carriageway, and oriented-bounding-box overlap.

Road frame: ``s`` [m] along the direction of travel, ``d`` [m] to the left of travel measured from the
carriageway's right edge (the outer marking), ``psi`` [rad] heading relative to the road, positive left.
Positions are vehicle centres. SUMO's frame: front-bumper centre (x, y) and navigational angle [deg].
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from hdsumo.common.deprecation import moved

if TYPE_CHECKING:
    from hdsumo.datatypes.scenario import Scenario


@dataclass(frozen=True)
class Road:
    """One carriageway of a scenario.

    Attributes:
        direction: highD driving direction (1: towards -x, 2: towards +x).
        lane_edges: d of the lane boundaries, ascending from the right edge (0), shape (num_lanes + 1,) [m].
        y_right: SUMO y of the right edge [m].
        s_begin, s_end: the recorded stretch along s [m] (where recorded vehicle centres were seen).
    """

    direction: int
    lane_edges: np.ndarray
    y_right: float
    s_begin: float
    s_end: float

    @classmethod
    def from_markings(cls, direction: int, markings: np.ndarray, s_begin: float, s_end: float) -> Road:
        """From the image-y lane markings of the carriageway (ascending)."""
        m = np.asarray(markings, dtype=float)
        if direction == 2:  # right edge at the bottom of the image (largest image y)
            edges, y_right = m[-1] - m[::-1], -m[-1]
        else:
            edges, y_right = m - m[0], -m[0]
        return cls(direction, edges, float(y_right), float(s_begin), float(s_end))

    @property
    def num_lanes(self) -> int:
        return len(self.lane_edges) - 1

    @cached_property
    def width(self) -> float:
        # kept: the environment asks several times a frame, and a numpy scalar's float() is not free
        return float(self.lane_edges[-1])

    @property
    def _sign(self) -> float:
        return 1.0 if self.direction == 2 else -1.0

    def lane_of(self, d: np.ndarray) -> np.ndarray:
        """Lane index (0 = rightmost) of lateral positions; -1 outside the carriageway."""
        d = np.asarray(d, dtype=float)
        lane = np.searchsorted(self.lane_edges, d, side="right") - 1
        return np.where((d < 0) | (d > self.width), -1, np.minimum(lane, self.num_lanes - 1))

    def lane_index(self, d: float) -> int:
        """:meth:`lane_of` of one position, without numpy's per-call overhead (called every frame)."""
        if not 0.0 <= d <= self.width:
            return -1
        return min(bisect_right(self._edges, d) - 1, self.num_lanes - 1)

    @cached_property
    def _edges(self) -> list[float]:
        return self.lane_edges.tolist()

    def lane_centre(self, lane: np.ndarray) -> np.ndarray:
        # np.minimum/np.maximum, not np.clip: the same lanes without np.clip's integer-limits checks (tens of
        # µs a call; the environment's observation asks at every decision)
        lane = np.minimum(np.maximum(np.asarray(lane), 0), self.num_lanes - 1)
        return (self.lane_edges[lane] + self.lane_edges[lane + 1]) / 2

    def to_road(self, x: np.ndarray, y: np.ndarray, angle: np.ndarray, length: np.ndarray):
        """SUMO front bumper (x, y) and angle [deg] -> centre (s, d) and psi [rad]."""
        cx, cy, heading = bumper_to_centre(x, y, angle, length)
        road_heading = 0.0 if self.direction == 2 else np.pi
        psi = np.mod(heading - road_heading + np.pi, 2 * np.pi) - np.pi
        return self._sign * cx, self._sign * (cy - self.y_right), psi

    def to_sumo(self, s: np.ndarray, d: np.ndarray, psi: np.ndarray, length: np.ndarray):
        """Centre (s, d) and psi [rad] -> SUMO front bumper (x, y) and navigational angle [deg]."""
        heading = (0.0 if self.direction == 2 else np.pi) + np.asarray(psi, dtype=float)
        cx = self._sign * np.asarray(s, dtype=float)
        cy = self.y_right + self._sign * np.asarray(d, dtype=float)
        return centre_to_bumper(cx, cy, heading, length)

    def pose_to_sumo(self, s: float, d: float, psi: float, length: float) -> tuple[float, float, float]:
        """:meth:`to_sumo` of one vehicle, without numpy's per-call overhead (the ego's, every frame)."""
        heading = (0.0 if self.direction == 2 else math.pi) + psi
        sign = self._sign
        x = sign * s + math.cos(heading) * length / 2
        y = self.y_right + sign * d + math.sin(heading) * length / 2
        return x, y, (90.0 - math.degrees(heading)) % 360.0


def bumper_to_centre(x: np.ndarray, y: np.ndarray, angle: np.ndarray, length: np.ndarray):
    """SUMO front bumper (x, y) [m] and navigational angle [deg] -> box centre (x, y) [m] in SUMO's frame and
    mathematical heading [rad]; arrays of one shape (or floats)."""
    heading = np.radians(90.0 - np.asarray(angle, dtype=float))
    cx = np.asarray(x, dtype=float) - np.cos(heading) * np.asarray(length) / 2
    cy = np.asarray(y, dtype=float) - np.sin(heading) * np.asarray(length) / 2
    return cx, cy, heading


def centre_to_bumper(cx: np.ndarray, cy: np.ndarray, heading: np.ndarray, length: np.ndarray):
    """Box centre (x, y) [m] in SUMO's frame and mathematical heading [rad] -> SUMO front bumper (x, y) [m]
    and navigational angle [deg]: the inverse of :func:`bumper_to_centre`; arrays of one shape (or floats)."""
    x = cx + np.cos(heading) * np.asarray(length) / 2
    y = cy + np.sin(heading) * np.asarray(length) / 2
    return x, y, np.mod(90.0 - np.degrees(heading), 360.0)


def speed_components(speed, psi):
    """Velocity (v_lon, v_lat) [m/s] along and across the road of a speed [m/s] at heading psi [rad] relative
    to the road; floats or arrays of one shape."""
    return speed * np.cos(psi), speed * np.sin(psi)


def half_extents(psi: np.ndarray, length: np.ndarray, width: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Half extents along s and d [m] of boxes turned by psi [rad] (half sides of their road-frame hulls)."""
    c, n = np.abs(np.cos(psi)), np.abs(np.sin(psi))
    return (length * c + width * n) / 2, (length * n + width * c) / 2


def box_corners(s, d, psi, length, width) -> np.ndarray:
    """Corners of oriented boxes, shape (N, 4, 2) in (s, d)."""
    s, d, psi, length, width = np.broadcast_arrays(
        *(np.atleast_1d(np.asarray(a, float)) for a in (s, d, psi, length, width))
    )
    c, n = np.cos(psi), np.sin(psi)
    hl, hw = length / 2, width / 2
    signs = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]], dtype=float)
    ds = signs[None, :, 0] * hl[:, None] * c[:, None] - signs[None, :, 1] * hw[:, None] * n[:, None]
    dd = signs[None, :, 0] * hl[:, None] * n[:, None] + signs[None, :, 1] * hw[:, None] * c[:, None]
    return np.stack([s[:, None] + ds, d[:, None] + dd], axis=-1)


def obb_overlap(ego: tuple, others: tuple) -> np.ndarray:
    """Which of the other boxes overlap the ego box (separating-axis test, touching counts as no overlap).

    Args:
        ego: (s, d, psi, length, width) scalars of the ego.
        others: (s, d, psi, length, width), arrays of shape (N,).

    Returns:
        Boolean array of shape (N,).
    """
    a = box_corners(*ego)[0]  # (4, 2)
    b = box_corners(*others)  # (N, 4, 2)
    if len(b) == 0:
        return np.zeros(0, dtype=bool)
    psi_b = np.atleast_1d(np.asarray(others[2], dtype=float))
    axes = np.concatenate(
        [
            np.broadcast_to(
                np.array([[np.cos(ego[2]), np.sin(ego[2])], [-np.sin(ego[2]), np.cos(ego[2])]]),
                (len(b), 2, 2),
            ),
            np.stack(
                [np.stack([np.cos(psi_b), np.sin(psi_b)], -1), np.stack([-np.sin(psi_b), np.cos(psi_b)], -1)],
                axis=1,
            ),
        ],
        axis=1,
    )  # (N, 4 axes, 2)
    pa = np.einsum("kj,naj->nak", a, axes)  # (N, axes, 4 corners)
    pb = np.einsum("nkj,naj->nak", b, axes)
    separated = (pa.max(-1) <= pb.min(-1)) | (pb.max(-1) <= pa.min(-1))
    return ~separated.any(axis=1)


def road_of(scenario: Scenario, direction: int, s_range: tuple[float, float] = (0.0, 0.0)) -> Road:
    """Deprecated since 0.2 (removed in 0.3): ``scenario.road(direction, s_range)``."""
    moved(f"{__name__}.road_of", "hdsumo.datatypes.scenario.Scenario.road", None)
    return scenario.road(direction, s_range)
