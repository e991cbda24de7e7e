"""The environments' pictures: an ego's surroundings drawn top-down (:func:`hdsumo.sim.render.ego_view`).

Cars, trucks, handed-over vehicles and the other egos get their own colours; the ego's recorded self is
drawn as a ghost, and a line of text gives the time, speed and last accelerations.
"""

from __future__ import annotations

import math
from collections.abc import Collection

import numpy as np

from hdsumo.datatypes.road_log import Others
from hdsumo.env.ego import Ego
from hdsumo.env.ego_scenario import EgoScenario
from hdsumo.sim.render import CAR, HANDED_OVER, OTHER_EGO, TRUCK, Boxes, ego_view


class Pictures:
    """Draws egos' surroundings; keeps each scenario's truck ids, found at its first picture."""

    def __init__(self) -> None:
        self._trucks: dict[str, np.ndarray] = {}

    def trucks(self, name: str, loaded: EgoScenario) -> np.ndarray:
        """Ids of scenario ``name``'s trucks."""
        if name not in self._trucks:
            first = loaded.scenario.trajectories.drop_duplicates("id")
            trucks = first["class"].astype(str).to_numpy() == "Truck"
            self._trucks[name] = first["id"].to_numpy()[trucks]
        return self._trucks[name]

    def picture(
        self,
        name: str,
        loaded: EgoScenario,
        e: Ego,
        others: Others,
        handed_over: Collection[int],
        ego_ids: list[int],
        frame: int,
        frame_dt: float,
        acc: tuple[float, float] | None,
    ) -> np.ndarray:
        """Ego ``e``'s surroundings at ``frame`` of scenario ``name`` (``others`` as it saw them; ``acc`` its
        last accelerations [m/s^2], None before its first step): an (H, W, 3) uint8 array."""
        colours = np.empty((len(others.ids), 3), dtype=np.uint8)
        colours[:] = CAR
        colours[np.isin(others.ids, self.trucks(name, loaded))] = TRUCK
        colours[np.isin(others.ids, list(handed_over))] = HANDED_OVER
        colours[np.isin(others.ids, ego_ids)] = OTHER_EGO
        vehicles = Boxes(others.s, others.d, others.psi, others.length, others.width, colours)
        row = e.recorded_row(frame)
        ghost = None
        if row is not None:
            cols = loaded.replay.columns
            ghost = (*loaded.log.table[row, :3], cols["length"][row], cols["width"][row])
        t = (frame - 1) * frame_dt
        text = (
            f"t {t:6.1f} s  v {3.6 * math.hypot(e.v_lon, e.v_lat):5.1f} km/h  "
            + ("a   -    -  " if acc is None else f"a {acc[0]:+.1f} {acc[1]:+.1f}")
            + f" m/s2  ego {e.id}"
        )
        return ego_view(e.road, (e.s, e.d, e.psi, e.length, e.width), vehicles, ghost, text)
