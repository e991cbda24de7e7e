"""The state of one ego: a recorded vehicle handed to a policy, moved by :mod:`hdsumo.datatypes.dynamics`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hdsumo.datatypes.dynamics import heading
from hdsumo.datatypes.geometry import Road
from hdsumo.datatypes.road_log import Others

EGO_ID = "ego"  # SUMO id of a lone ego; the egos of a multi-ego episode are ego0, ego1, ...
MAX_EGOS_AT_ONCE = 256
"""The most egos one episode drives at once (:class:`hdsumo.env.HighDMultiEnv`'s ``num_egos``, an
evaluation's ``egos_at_once``): highD's 420 m stretch holds about 180 cars per carriageway bumper to bumper
(3 lanes, 7 m a car)."""


@dataclass
class Ego:
    """One ego in its carriageway's road frame: centre s, d [m], velocity v_lon, v_lat [m/s], size [m]; the
    one ego state (the vehicles around it are :class:`hdsumo.datatypes.road_log.Others`)."""

    id: int
    road: Road
    s: float
    d: float
    v_lon: float
    v_lat: float
    length: float
    width: float
    last_frame: int
    rows: np.ndarray  # its recorded trajectory rows, one per frame from its first
    first_frame: int  # its first recorded frame (rows[0])
    sumo_id: str = EGO_ID
    lane: int = 0
    lane_changes: int = 0
    distance: float = 0.0
    cut_in_frame: int = -(10**9)  # frame of its last lane entry
    cut_in_gap: float = float("inf")  # [m] gap it left to the follower in that lane then
    done: bool = False

    @property
    def psi(self) -> float:
        """Heading relative to the road [rad]: it follows the velocity (straight ahead when stopped)."""
        return heading(self.v_lon, self.v_lat)

    def recorded_row(self, frame: int) -> int | None:
        """Trajectory row of its recorded vehicle at ``frame``, if it was recorded then."""
        k = frame - self.first_frame
        return int(self.rows[k]) if 0 <= k < len(self.rows) else None

    def as_others(self) -> Others:
        """The ego as one of the vehicles another ego (or its own observation) sees."""
        psi = self.psi
        return Others.of(
            *(
                np.array([v])
                for v in (self.id, self.s, self.d, psi, self.v_lon, self.v_lat, self.length, self.width)
            )
        )
