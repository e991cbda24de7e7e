"""Vehicles in the road frame (:class:`Others`), and a scenario's road-frame log: every trajectory row's
vehicle in its carriageway's road frame, computed once per scenario (:func:`road_log`,
``Scenario.road_log``).

The converter writes SUMO's frame (front bumper, navigational angle, speed); everything that reasons about
traffic (the environment's ego and collisions, the expert pairs, the Human baseline) reads the road frame,
so the turn back happens here, once, and is shared: a vehicle held on its log has the same numbers in all.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from hdsumo.datatypes.geometry import Road, half_extents, speed_components

if TYPE_CHECKING:
    from hdsumo.datatypes.scenario import Scenario

OTHERS_COLUMNS = ("s", "d", "psi", "v_lon", "v_lat", "length", "width", "reach_s", "reach_d")
"""Columns of :attr:`Others.table`, in order."""


@dataclass(frozen=True)
class Others:
    """Vehicles in one road frame: ``ids`` (N,) and ``table`` (N, 9) with the columns of
    :data:`OTHERS_COLUMNS`: centre s, d [m], heading psi [rad] relative to the road, velocity v_lon, v_lat
    [m/s] along and across it, length, width [m], and reach_s, reach_d [m], the half sides of each box's
    road-frame hull. One table, so that a frame's vehicles are one row selection (:meth:`take`)."""

    ids: np.ndarray
    table: np.ndarray

    @classmethod
    def of(cls, ids, s, d, psi, v_lon, v_lat, length, width, hull: bool = True) -> Others:
        """From road-frame arrays of shape (N,). ``hull=False`` leaves reach_s, reach_d NaN: for a table only
        observed (:func:`hdsumo.env.observation.observe` reads no hull), never one checked for overlaps."""
        # filled column by column: what np.stack gives, without its per-call overhead (every observation
        # builds one from SUMO's states, about 3 % of an environment step)
        table = np.empty((len(ids), len(OTHERS_COLUMNS)))
        for i, column in enumerate((s, d, psi, v_lon, v_lat, length, width)):
            table[:, i] = column
        if hull:
            table[:, 7], table[:, 8] = half_extents(table[:, 2], table[:, 5], table[:, 6])
        else:
            table[:, 7:] = np.nan
        return cls(np.asarray(ids), table)

    @classmethod
    def from_sumo(cls, road: Road, ids, x, y, angle, speed, length, width, hull: bool = True) -> Others:
        """From SUMO-frame states: front bumper (x, y) [m], angle [deg], speed [m/s], sizes [m]; ``hull`` as
        in :meth:`of`."""
        s, d, psi = road.to_road(x, y, angle, length)
        v_lon, v_lat = speed_components(np.asarray(speed, dtype=float), psi)
        length, width = np.asarray(length, dtype=float), np.asarray(width, float)
        return cls.of(ids, s, d, psi, v_lon, v_lat, length, width, hull)

    def __len__(self) -> int:
        return len(self.ids)

    def take(self, rows: np.ndarray | slice) -> Others:
        """The vehicles of ``rows`` (indices, a boolean mask or a slice)."""
        return Others(self.ids[rows], self.table[rows])

    def concat(self, other: Others) -> Others:
        """The vehicles of both, ``self``'s first."""
        return Others(np.concatenate([self.ids, other.ids]), np.concatenate([self.table, other.table]))

    s = property(lambda self: self.table[:, 0])
    d = property(lambda self: self.table[:, 1])
    psi = property(lambda self: self.table[:, 2])
    v_lon = property(lambda self: self.table[:, 3])
    v_lat = property(lambda self: self.table[:, 4])
    length = property(lambda self: self.table[:, 5])
    width = property(lambda self: self.table[:, 6])
    reach_s = property(lambda self: self.table[:, 7])
    reach_d = property(lambda self: self.table[:, 8])


def road_log(scenario: Scenario) -> Others:
    """Every trajectory row of ``scenario`` in its carriageway's road frame (row i is trajectory row i).

    Read it as ``scenario.road_log``, which computes it at its first use and keeps it.
    """
    traj = scenario.trajectories
    direction = traj["direction"].to_numpy()
    x, y, angle, length = (traj[c].to_numpy() for c in ("x", "y", "angle", "length"))
    pose = np.zeros((len(traj), 3))  # s, d, psi, each row in its own carriageway's road frame
    for d in (1, 2):
        on = direction == d
        pose[on] = np.stack(scenario.road(d).to_road(x[on], y[on], angle[on], length[on]), axis=1)
    psi = pose[:, 2]
    v_lon, v_lat = speed_components(traj["speed"].to_numpy(), psi)
    return Others.of(
        traj["id"].to_numpy(), pose[:, 0], pose[:, 1], psi, v_lon, v_lat, length, traj["width"].to_numpy()
    )
