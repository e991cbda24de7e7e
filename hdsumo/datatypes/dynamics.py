"""The ego's point mass in the road frame: accelerations (a_lon, a_lat) held over one frame of ``dt``.

Per frame, with ``s``, ``d`` [m] the centre along and across the road and ``v_lon``, ``v_lat`` [m/s]::

    s += v_lon dt + a_lon dt^2 / 2      v_lon = max(v_lon + a_lon dt, 0)   (no reversing)
    d += v_lat dt + a_lat dt^2 / 2      v_lat += a_lat dt
    psi = atan2(v_lat, v_lon)           (heading follows the velocity)

and its inverse (:func:`inverse`): the accelerations that change one velocity into the next, the one owner
of actions read from logs (the expert pairs) and from driven episodes (their realised accelerations).
"""

from __future__ import annotations

import math
from typing import TypeVar

T = TypeVar("T")  # a float or an array of floats

_V_LON_FLOOR = 1e-6  # [m/s] so that a stopped ego's heading is defined (straight ahead)


def integrate(
    s: float, d: float, v_lon: float, v_lat: float, a_lon: float, a_lat: float, dt: float
) -> tuple[float, float, float, float]:
    """(s, d, v_lon, v_lat) one frame of ``dt`` [s] later, under accelerations a_lon, a_lat [m/s^2]."""
    s += v_lon * dt + 0.5 * a_lon * dt * dt
    d += v_lat * dt + 0.5 * a_lat * dt * dt
    return s, d, max(v_lon + a_lon * dt, 0.0), v_lat + a_lat * dt


def heading(v_lon: float, v_lat: float) -> float:
    """Heading relative to the road [rad] of a velocity [m/s]: it follows the velocity."""
    return math.atan2(v_lat, max(v_lon, _V_LON_FLOOR))


def inverse(v_lon: T, v_lat: T, v_lon_next: T, v_lat_next: T, dt: float) -> tuple[T, T]:
    """The accelerations (a_lon, a_lat) [m/s^2] that :func:`integrate` holds over ``dt`` [s] to take the
    velocity (v_lon, v_lat) to (v_lon_next, v_lat_next) [m/s]: the actions of a logged or driven vehicle.

    Floats or arrays of one shape. Exact up to rounding where ``v_lon_next`` > 0 (integrate holds a braking
    ego at 0 instead of reversing it, so there the mean acceleration is what stopped it).
    """
    return (v_lon_next - v_lon) / dt, (v_lat_next - v_lat) / dt
