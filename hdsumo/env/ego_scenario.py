"""A scenario with what ego episodes need of it, computed once: road frames, eligible egos, logs."""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass, replace

import numpy as np

from hdsumo.datatypes.geometry import Road
from hdsumo.datatypes.road_log import Others
from hdsumo.datatypes.scenario import Scenario, load_scenario
from hdsumo.sim.replay import Replay


@dataclass
class EgoScenario:
    """A loaded scenario and its per-vehicle tables; ``rows`` index the trajectories (sorted by frame, id)."""

    scenario: Scenario
    roads: dict[int, Road]  # direction -> its road frame over the recorded stretch
    first_frame: dict[int, int]  # vehicle id -> its first recorded frame
    last_frame: dict[int, int]
    direction: dict[int, int]  # vehicle id -> its driving direction (1 or 2)
    eligible: np.ndarray  # ids an ego may be sampled from
    rows_of: dict[int, np.ndarray]  # vehicle id -> its trajectory rows, by frame
    max_speed: dict[int, float]  # vehicle id -> its fastest recorded speed [m/s]
    max_length: float  # [m] of the longest vehicle
    replay: Replay | None = None  # its replay engine, made at its first episode

    @property
    def log(self) -> Others:
        """Every trajectory row in its carriageway's road frame: the scenario's road-frame log."""
        return self.scenario.road_log


def load_ego_scenario(
    name: str, root: str, ego_classes: Collection[str], min_ego_coverage: float
) -> EgoScenario:
    """Load scenario ``name`` under ``root``; eligible egos are of ``ego_classes`` and recorded over at least
    the fraction ``min_ego_coverage`` of their carriageway's stretch."""
    sc = load_scenario(name, root)
    traj = sc.trajectories
    direction = traj["direction"].to_numpy()
    s = sc.road_log.s
    roads: dict[int, Road] = {}
    for d in (1, 2):
        on = s[direction == d]
        road = sc.road(d)
        roads[d] = replace(road, s_begin=float(on.min()), s_end=float(on.max())) if len(on) else road
    by_id = traj.groupby("id", sort=True)
    first_row = by_id["frame"].idxmin().to_dict()
    last_frame = by_id["frame"].max().to_dict()
    first = np.fromiter(first_row.values(), dtype=np.int64)
    last = by_id["frame"].idxmax().to_numpy()
    span = np.array([roads[1].s_end - roads[1].s_begin, roads[2].s_end - roads[2].s_begin])[
        direction[first] - 1
    ]
    covered = s[last] - s[first] >= min_ego_coverage * span
    of_class = traj["class"].astype(str).to_numpy()[first]
    eligible = traj["id"].to_numpy()[first][covered & np.isin(of_class, list(ego_classes))]
    return EgoScenario(
        sc,
        roads,
        {int(k): int(v) for k, v in by_id["frame"].min().items()},
        {int(k): int(v) for k, v in last_frame.items()},
        {int(k): int(d) for k, d in zip(first_row, direction[first], strict=True)},
        np.sort(eligible.astype(np.int64)),
        {int(k): v for k, v in by_id.indices.items()},
        {int(k): float(v) for k, v in by_id["speed"].max().items()},
        float(traj["length"].max()) if len(traj) else 0.0,
    )
