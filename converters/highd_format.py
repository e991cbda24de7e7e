"""The highD file format as ``docs/highd_format.md`` describes it: the three files' columns, what a
recording is once read (:class:`RecordingMeta`, :class:`Recording`), the bounds a plausible one keeps,
:class:`HighDFormatError`, and highD's lane numbering (``laneId``) beside SUMO's.

Reading and writing the files is :mod:`hdsumo.converters.highd`; checking what was read,
:mod:`hdsumo.converters.highd_checks`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from hdsumo.datatypes.scenario import recording_name

RECORDING_META_COLUMNS = (
    "id", "frameRate", "locationId", "speedLimit", "month", "weekDay", "startTime", "duration",
    "totalDrivenDistance", "totalDrivenTime", "numVehicles", "numCars", "numTrucks",
    "upperLaneMarkings", "lowerLaneMarkings",
)  # fmt: skip
TRACKS_META_COLUMNS = (
    "id", "width", "height", "initialFrame", "finalFrame", "numFrames", "class", "drivingDirection",
    "traveledDistance", "minXVelocity", "maxXVelocity", "meanXVelocity", "minDHW", "minTHW", "minTTC",
    "numLaneChanges",
)  # fmt: skip
TRACKS_COLUMNS = (
    "frame", "id", "x", "y", "width", "height", "xVelocity", "yVelocity", "xAcceleration", "yAcceleration",
    "frontSightDistance", "backSightDistance", "dhw", "thw", "ttc", "precedingXVelocity", "precedingId",
    "followingId", "leftPrecedingId", "leftAlongsideId", "leftFollowingId", "rightPrecedingId",
    "rightAlongsideId", "rightFollowingId", "laneId",
)  # fmt: skip

NEIGHBOUR_COLUMNS = TRACKS_COLUMNS[16:24]
"""The eight neighbour-id columns of tracks.csv, in file order (0 = no such neighbour)."""

VEHICLE_CLASSES = ("Car", "Truck")
"""highD's vehicle classes (tracksMeta.csv's ``class``), in order: the converter's, the expert pairs' and
the protocol's."""

STRETCH_X = (-50.0, 500.0)
"""Range of box centres' x [m]: highD's pictures span about 420 m of road from x = 0, and boxes that
enter or leave reach past its ends; anything further out is a unit or offset error, not a vehicle."""
MARKINGS_MARGIN_Y = 5.0
"""How far [m] a box centre's y may lie outside the outermost markings (hard shoulder, half a vehicle)."""
REVERSE_SPEED_TOLERANCE = 1.0
"""Speed [m/s] against the driving direction that is tracking noise near standstill, not reversing (below
1 m/s the converter takes the road's heading anyway)."""
SPEED_SUMMARY_COLUMNS = ("minXVelocity", "maxXVelocity", "meanXVelocity")
"""tracksMeta's speed summaries: magnitudes in highD's documentation, signed in some files (see
:func:`hdsumo.converters.highd_checks.speed_magnitudes`)."""
SPEED_SUMMARY_TOLERANCE = 0.5
"""How far [m/s] tracksMeta's speed summaries may stray from the tracks' |xVelocity|: loose enough for any
way of rounding or averaging them, tight enough to catch km/h, a sign convention mixed up, or another
vehicle's numbers."""


class HighDFormatError(ValueError):
    """A highD file is missing or does not follow the format; the message names file, column and line."""

    def __init__(self, file: Path | str, problem: str, column: str | None = None, line: int | None = None):
        self.file, self.problem, self.column, self.line = Path(file), problem, column, line
        where = str(file)
        if line is not None:
            where += f", line {line}"
        if column is not None:
            where += f", column {column!r}"
        super().__init__(f"{where}: {problem}")


@dataclass(frozen=True)
class RecordingMeta:
    """The one data row of ``NN_recordingMeta.csv``.

    Attributes:
        speed_limit: [m/s]; -1 means no limit (see :attr:`has_speed_limit`).
        upper_lane_markings, lower_lane_markings: image y of the markings, ascending [m].
    """

    id: int
    frame_rate: int  # [Hz]
    location_id: int
    speed_limit: float  # [m/s], -1 = none
    month: str
    week_day: str
    start_time: str
    duration: float  # [s]
    total_driven_distance: float  # [m]
    total_driven_time: float  # [s]
    num_vehicles: int
    num_cars: int
    num_trucks: int
    upper_lane_markings: np.ndarray = field(repr=False)
    lower_lane_markings: np.ndarray = field(repr=False)

    @property
    def has_speed_limit(self) -> bool:
        return self.speed_limit > 0

    def markings(self, direction: int) -> np.ndarray:
        """Lane markings of a driving direction (1: upper, 2: lower)."""
        return self.upper_lane_markings if direction == 1 else self.lower_lane_markings

    def num_lanes(self, direction: int) -> int:
        return len(self.markings(direction)) - 1

    def to_row(self) -> dict[str, object]:
        """The row as highD writes it (column name -> value)."""
        return {
            "id": self.id, "frameRate": self.frame_rate, "locationId": self.location_id,
            "speedLimit": self.speed_limit, "month": self.month, "weekDay": self.week_day,
            "startTime": self.start_time, "duration": self.duration,
            "totalDrivenDistance": self.total_driven_distance, "totalDrivenTime": self.total_driven_time,
            "numVehicles": self.num_vehicles, "numCars": self.num_cars, "numTrucks": self.num_trucks,
            "upperLaneMarkings": ";".join(f"{v:.2f}" for v in self.upper_lane_markings),
            "lowerLaneMarkings": ";".join(f"{v:.2f}" for v in self.lower_lane_markings),
        }  # fmt: skip


@dataclass(frozen=True)
class Recording:
    """One validated highD recording.

    Attributes:
        meta: the recording's meta data.
        tracks_meta: one row per vehicle, columns :data:`TRACKS_META_COLUMNS`, sorted by id; the speed
            summaries (:data:`SPEED_SUMMARY_COLUMNS`) as magnitudes, whichever way the file writes them.
        tracks: one row per vehicle and frame, columns :data:`TRACKS_COLUMNS`, sorted by (id, frame);
            ints are int64 (int32 for the neighbour ids and laneId), the rest float64.
        files: the three files it was read from, by kind ("recordingMeta", "tracksMeta", "tracks").
        generator: what made a synthetic recording (its ``NN_generator.json``: generator, version, seed,
            duration, ...), None for a recording without one (real highD files).
    """

    meta: RecordingMeta
    tracks_meta: pd.DataFrame = field(repr=False)
    tracks: pd.DataFrame = field(repr=False)
    files: dict[str, Path] = field(default_factory=dict)
    generator: dict[str, str | int | float | bool] | None = None

    @property
    def id(self) -> int:
        return self.meta.id

    @property
    def name(self) -> str:
        return recording_name(self.meta.id)

    @property
    def lanes_per_direction(self) -> dict[int, int]:
        """Number of lanes of each driving direction, e.g. ``{1: 3, 2: 3}``."""
        return {d: self.meta.num_lanes(d) for d in (1, 2)}


# --------------------------------------------------------------------------- lane numbering


def lane_ids_from_y(y_centre: np.ndarray, upper: np.ndarray, lower: np.ndarray) -> np.ndarray:
    """highD laneId of image-y centres: 1 + the number of markings (both carriageways) above each."""
    markings = np.sort(np.concatenate([upper, lower]))
    return (1 + np.searchsorted(markings, np.asarray(y_centre, dtype=float))).astype(np.int32)


def sumo_lane_index(lane_id: np.ndarray, direction: np.ndarray, n_upper: int, n_lower: int) -> np.ndarray:
    """SUMO lane index (0 = rightmost in the direction of travel) of highD laneIds.

    Direction 1's smallest laneId (2) is its rightmost lane; direction 2's largest (n_upper + n_lower)
    is its rightmost. Bands that are no lane of the vehicle's carriageway give -1.

    Args:
        lane_id, direction: arrays of equal shape.
        n_upper, n_lower: number of upper and lower lane markings.
    """
    lane_id = np.asarray(lane_id)
    direction = np.asarray(direction)
    index = np.where(direction == 1, lane_id - 2, n_upper + n_lower - lane_id)
    num_lanes = np.where(direction == 1, n_upper - 1, n_lower - 1)
    return np.where((index >= 0) & (index < num_lanes), index, -1)


def lanes_of_direction(meta: RecordingMeta, direction: int) -> range:
    """highD laneIds of a direction's lanes: 2..n_upper+1 (upper), then after the median's id, the lower."""
    first = 2 if direction == 1 else len(meta.upper_lane_markings) + 2
    return range(first, first + meta.num_lanes(direction))
