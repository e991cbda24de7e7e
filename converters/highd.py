"""Reading, validating and writing highD recordings (``NN_recordingMeta.csv``, ``NN_tracksMeta.csv``,
``NN_tracks.csv``), as described in ``docs/highd_format.md``.

:func:`load_recording` returns one :class:`Recording` or raises :class:`HighDFormatError` naming the file,
column and line at fault. Line numbers are file lines: the header is line 1, the first data row line 2.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.csv as pacsv

from hdsumo.common.atomic import replacing
from hdsumo.common.deprecation import moved_attributes
from hdsumo.common.paths import finite_json
from hdsumo.datatypes.scenario import parse_recording_id, recording_name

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

_TRACKS_INT = ("frame", "id", *NEIGHBOUR_COLUMNS, "laneId")
_TRACKS_META_INT = ("id", "initialFrame", "finalFrame", "numFrames", "drivingDirection", "numLaneChanges")
_TRACKS_META_STR = ("class",)
_META_INT = ("id", "frameRate", "locationId", "numVehicles", "numCars", "numTrucks")
_META_STR = ("month", "weekDay", "startTime", "upperLaneMarkings", "lowerLaneMarkings")

VEHICLE_CLASSES = ("Car", "Truck")
ENV_HIGHD_DIR = "HDSUMO_HIGHD_DIR"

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
:func:`speed_magnitudes`)."""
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


# --------------------------------------------------------------------------- locating files


def parse_recording_spec(spec: str) -> list[int]:
    """Recording ids of a spec like ``7``, ``track_07``, ``1-15`` or ``1-3,7,10-12``, ascending."""
    ids: set[int] = set()
    for part in str(spec).split(","):
        part = part.strip()
        if "-" in part and not part.startswith("track"):
            lo, hi = (parse_recording_id(p) for p in part.split("-", 1))
            if hi < lo:
                raise ValueError(f"empty recording range {part!r}")
            ids.update(range(lo, hi + 1))
        else:
            ids.add(parse_recording_id(part))
    return sorted(ids)


def resolve_data_dir(source: str | Path | None) -> Path | None:
    """The folder holding ``NN_*.csv``: ``source``, else ``$HDSUMO_HIGHD_DIR``; None when neither is given.

    A highD download's root is accepted too: its ``data/`` subfolder is used.
    """
    if source is None or str(source) == "":
        source = os.environ.get(ENV_HIGHD_DIR) or None
    if source is None:
        return None
    path = Path(source).expanduser()
    if not path.is_dir():
        raise HighDFormatError(path, "highD folder does not exist")
    if not any(path.glob("*_tracks.csv")) and (path / "data").is_dir():
        path = path / "data"
    return path


def recording_files(data_dir: Path, recording_id: int) -> dict[str, Path]:
    """The three CSV files of a recording in a data folder (they need not exist)."""
    stem = f"{recording_id:02d}"
    return {kind: data_dir / f"{stem}_{kind}.csv" for kind in ("recordingMeta", "tracksMeta", "tracks")}


def generator_file(data_dir: Path, recording_id: int) -> Path:
    """The companion a generator of synthetic recordings writes beside the CSV files (not a highD file)."""
    return data_dir / f"{recording_id:02d}_generator.json"


GENERATOR_FILE_MAX_BYTES = 65_536


def read_generator(path: Path) -> dict[str, str | int | float | bool] | None:
    """A recording's ``NN_generator.json``: a JSON object of plain values (names to strings, numbers or
    booleans), or None where there is none. Raises :class:`HighDFormatError` for anything else: the file
    travels with the recording and is only ever read as data."""
    if not path.is_file():
        return None
    if path.stat().st_size > GENERATOR_FILE_MAX_BYTES:
        raise HighDFormatError(path, f"larger than {GENERATOR_FILE_MAX_BYTES} bytes")
    try:
        data = finite_json(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, ValueError) as e:
        raise HighDFormatError(path, f"not JSON: {e}") from None
    plain = (str, int, float, bool)
    if not isinstance(data, dict) or not all(
        isinstance(k, str) and isinstance(v, plain) for k, v in data.items()
    ):
        raise HighDFormatError(path, "expected a JSON object of names to strings, numbers or booleans")
    return data


def load_recording(source: str | Path | None, recording: str | int | Path) -> Recording:
    """Read and validate one highD recording.

    Args:
        source: highD folder (with or without its ``data/``); None: ``$HDSUMO_HIGHD_DIR``.
            :func:`hdsumo.data.builtin.highd_data_dir` gives the built-in recordings' folder where neither is
            given.
        recording: ``track_07``, ``07``, ``7``, or the path of one of the recording's files.

    Raises:
        HighDFormatError: no folder given, or a file is missing or breaks the format.
    """
    if isinstance(recording, Path) or (isinstance(recording, str) and os.sep in recording):
        path = Path(recording)
        source, recording = path.parent, path.name.split("_", 1)[0]
    rid = parse_recording_id(recording)
    data_dir = resolve_data_dir(source)
    if data_dir is None:
        raise HighDFormatError(
            f"recording {rid:02d}", f"no highD folder given, and ${ENV_HIGHD_DIR} is unset"
        )
    files = recording_files(data_dir, rid)
    for path in files.values():
        if not path.is_file():
            raise HighDFormatError(path, f"file missing (recording {rid:02d} needs all three CSV files)")
    meta = _read_recording_meta(files["recordingMeta"], rid)
    tracks_meta = _read_table(files["tracksMeta"], TRACKS_META_COLUMNS, _TRACKS_META_INT, _TRACKS_META_STR)
    tracks = _read_table(files["tracks"], TRACKS_COLUMNS, _TRACKS_INT, ())
    _validate_tracks_meta(files["tracksMeta"], tracks_meta)
    _validate_track_values(files, tracks, tracks_meta, meta)
    tracks = _validate_tracks(files, tracks, tracks_meta)
    tracks_meta = speed_magnitudes(tracks_meta)
    _validate_speed_summaries(files, tracks, tracks_meta)
    tracks_meta = tracks_meta.sort_values("id", kind="stable").reset_index(drop=True)
    generator = read_generator(generator_file(data_dir, rid))
    return Recording(meta=meta, tracks_meta=tracks_meta, tracks=tracks, files=files, generator=generator)


# --------------------------------------------------------------------------- reading


def _check_header(path: Path, header: list[str], expected: tuple[str, ...]) -> None:
    if tuple(header) == expected:
        return
    missing = [c for c in expected if c not in header]
    extra = [c for c in header if c not in expected]
    if missing or extra:
        parts = []
        if missing:
            parts.append(f"missing column(s) {', '.join(missing)}")
        if extra:
            parts.append(f"unexpected column(s) {', '.join(extra)}")
        raise HighDFormatError(path, "; ".join(parts) + f" (expected {','.join(expected)})", line=1)
    raise HighDFormatError(path, f"columns out of order: expected {','.join(expected)}", line=1)


def _read_header(path: Path) -> list[str]:
    with path.open("rb") as f:
        first = _decode_line(path, f.readline(), 1).strip()
    if not first:
        raise HighDFormatError(path, "file is empty", line=1)
    return [c.strip() for c in first.split(",")]


def _decode_line(path: Path, raw: bytes, number: int) -> str:
    try:
        return raw.decode("utf-8-sig" if number == 1 else "utf-8")
    except UnicodeDecodeError as err:
        bad = raw[err.start : err.end + 1]
        raise HighDFormatError(path, f"bytes {bad!r} are not UTF-8 text", line=number) from None


def _check_utf8(path: Path) -> None:
    """Raise naming the first line that is not UTF-8 (only on the error path: it reads line by line)."""
    with path.open("rb") as f:
        for number, raw in enumerate(f, start=1):
            _decode_line(path, raw, number)


def _read_table(
    path: Path, columns: tuple[str, ...], int_columns: tuple[str, ...], str_columns: tuple[str, ...]
) -> pd.DataFrame:
    """Read a CSV with pyarrow: numeric columns as float64 (checked for text, blanks, NaN and inf),
    then whole-valued ones cast to integers."""
    _check_header(path, _read_header(path), columns)
    types = {c: (pa.string() if c in str_columns else pa.float64()) for c in columns}
    convert = pacsv.ConvertOptions(column_types=types, null_values=[""], strings_can_be_null=False)
    try:
        table = pacsv.read_csv(path, read_options=_by_position(columns), convert_options=convert)
    except pa.ArrowInvalid as err:
        _raise_unparsable(path, columns, str_columns, err)
    if table.num_rows == 0:
        raise HighDFormatError(path, "no data rows", line=2)
    out: dict[str, np.ndarray] = {}
    for name in columns:
        col = table.column(name)
        if name in str_columns:  # real exports pad values with spaces (numbers: pyarrow skips them)
            out[name] = pc.utf8_trim_whitespace(col).to_numpy(zero_copy_only=False).astype(object)
            continue
        if col.null_count:
            row = int(np.flatnonzero(col.is_null().to_numpy(zero_copy_only=False))[0])
            raise HighDFormatError(path, "empty value (expected a number)", name, row + 2)
        values = col.to_numpy()
        bad = ~np.isfinite(values)
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            raise HighDFormatError(path, f"value {values[row]} is not finite", name, row + 2)
        if name in int_columns:
            whole = values == np.round(values)
            if not whole.all():
                row = int(np.flatnonzero(~whole)[0])
                raise HighDFormatError(path, f"value {values[row]} is not a whole number", name, row + 2)
            dtype = np.int32 if name in NEIGHBOUR_COLUMNS or name == "laneId" else np.int64
            values = values.astype(dtype)
        out[name] = values
    return pd.DataFrame(out, copy=False)


def _by_position(columns: tuple[str, ...]) -> pacsv.ReadOptions:
    """Columns named by position (the header is checked on its own, spaces around names allowed)."""
    return pacsv.ReadOptions(column_names=list(columns), skip_rows=1)


def _raise_unparsable(path: Path, columns: tuple[str, ...], str_columns: tuple[str, ...], err: Exception):
    """Find the first cell that is not a number (only on the error path, so speed does not matter)."""
    _check_utf8(path)
    try:
        raw = pacsv.read_csv(
            path, read_options=_by_position(columns),
            convert_options=pacsv.ConvertOptions(column_types={c: pa.string() for c in columns}),
        )  # fmt: skip
    except pa.ArrowInvalid as raw_err:  # ragged rows and the like
        with path.open("r", encoding="utf-8-sig") as f:
            for number, text in enumerate(f, start=1):
                fields = text.rstrip("\r\n").split(",")
                if text.strip() and len(fields) != len(columns):
                    raise HighDFormatError(
                        path, f"{len(fields)} fields, expected {len(columns)}", line=number
                    ) from err
        raise HighDFormatError(path, f"not a readable CSV table: {raw_err}") from err
    for name in columns:
        if name in str_columns:
            continue
        texts = pd.Series(raw.column(name).to_numpy(zero_copy_only=False)).str.strip()
        bad = pd.to_numeric(texts, errors="coerce").isna() & ~texts.str.lower().isin(["", "nan", "-nan"])
        if bad.any():
            row = int(np.flatnonzero(bad.to_numpy())[0])
            raise HighDFormatError(path, f"value {texts[row]!r} is not a number", name, row + 2) from err
    raise HighDFormatError(path, f"not a readable CSV table: {err}") from err


def _parse_markings(path: Path, column: str, text: str) -> np.ndarray:
    try:
        values = np.array([float(v) for v in str(text).split(";") if v.strip() != ""])
    except ValueError:
        raise HighDFormatError(path, f"{text!r} is not a ';'-separated list of numbers", column, 2) from None
    if len(values) < 2 or not np.all(np.isfinite(values)):
        raise HighDFormatError(path, f"{text!r}: need at least two finite markings", column, 2)
    if np.any(np.diff(values) <= 0):
        raise HighDFormatError(path, f"markings {text!r} are not strictly ascending", column, 2)
    return values


def _read_recording_meta(path: Path, file_id: int) -> RecordingMeta:
    table = _read_table(path, RECORDING_META_COLUMNS, _META_INT, _META_STR)
    if len(table) != 1:
        raise HighDFormatError(path, f"expected one data row, found {len(table)}", line=3)
    row = table.iloc[0]
    if int(row["id"]) != file_id:
        raise HighDFormatError(
            path,
            f"recording id {int(row['id'])} disagrees with the file names ({file_id:02d}_*.csv)",
            "id",
            2,
        )
    if int(row["frameRate"]) <= 0:
        raise HighDFormatError(path, f"frameRate must be positive, got {row['frameRate']}", "frameRate", 2)
    upper = _parse_markings(path, "upperLaneMarkings", row["upperLaneMarkings"])
    lower = _parse_markings(path, "lowerLaneMarkings", row["lowerLaneMarkings"])
    if lower[0] <= upper[-1]:
        raise HighDFormatError(path, "lower markings must lie below the upper ones", "lowerLaneMarkings", 2)
    return RecordingMeta(
        id=int(row["id"]), frame_rate=int(row["frameRate"]), location_id=int(row["locationId"]),
        speed_limit=float(row["speedLimit"]), month=str(row["month"]), week_day=str(row["weekDay"]),
        start_time=str(row["startTime"]), duration=float(row["duration"]),
        total_driven_distance=float(row["totalDrivenDistance"]),
        total_driven_time=float(row["totalDrivenTime"]), num_vehicles=int(row["numVehicles"]),
        num_cars=int(row["numCars"]), num_trucks=int(row["numTrucks"]),
        upper_lane_markings=upper, lower_lane_markings=lower,
    )  # fmt: skip


# --------------------------------------------------------------------------- validation


def _first_line(mask: np.ndarray, order: np.ndarray | None = None) -> int:
    """File line of the first row flagged by ``mask`` (indices into ``order`` when given)."""
    rows = np.flatnonzero(mask)
    rows = order[rows] if order is not None else rows
    return int(rows.min()) + 2


def _validate_tracks_meta(path: Path, tm: pd.DataFrame) -> None:
    ids = tm["id"].to_numpy()
    dup = pd.Series(ids).duplicated().to_numpy()
    if dup.any():
        raise HighDFormatError(path, f"vehicle id {ids[dup][0]} appears twice", "id", _first_line(dup))
    cls = tm["class"].to_numpy()
    bad = ~np.isin(cls, VEHICLE_CLASSES)
    if bad.any():
        raise HighDFormatError(path, f"class {cls[bad][0]!r} is not Car or Truck", "class", _first_line(bad))
    direction = tm["drivingDirection"].to_numpy()
    bad = ~np.isin(direction, (1, 2))
    if bad.any():
        raise HighDFormatError(
            path, f"drivingDirection {direction[bad][0]} is not 1 or 2", "drivingDirection", _first_line(bad)
        )
    init, final, num = (tm[c].to_numpy() for c in ("initialFrame", "finalFrame", "numFrames"))
    bad = num != final - init + 1
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise HighDFormatError(
            path, f"numFrames {num[i]} != finalFrame - initialFrame + 1 = {final[i] - init[i] + 1}",
            "numFrames", i + 2,
        )  # fmt: skip
    for column in ("width", "height"):
        bad = tm[column].to_numpy() <= 0
        if bad.any():
            raise HighDFormatError(path, "vehicle size must be positive", column, _first_line(bad))


def lanes_of_direction(meta: RecordingMeta, direction: int) -> range:
    """highD laneIds of a direction's lanes: 2..n_upper+1 (upper), then after the median's id, the lower."""
    first = 2 if direction == 1 else len(meta.upper_lane_markings) + 2
    return range(first, first + meta.num_lanes(direction))


def _validate_track_values(
    files: dict[str, Path], tracks: pd.DataFrame, tm: pd.DataFrame, meta: RecordingMeta
) -> None:
    """Per-row plausibility of tracks.csv, in file order (rows of ids unknown to tracksMeta are left to
    :func:`_validate_tracks`): positive sizes, box centres on the recorded road, laneIds of the vehicle's
    own carriageway, velocities along its driving direction."""
    path = files["tracks"]
    for column in ("width", "height"):
        values = tracks[column].to_numpy()
        bad = values <= 0
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise HighDFormatError(path, f"{values[i]} m: vehicle sizes must be positive", column, i + 2)
    checks = (
        ("x", "width", STRETCH_X, "the recorded stretch"),
        ("y", "height", (meta.upper_lane_markings[0] - MARKINGS_MARGIN_Y,
                         meta.lower_lane_markings[-1] + MARKINGS_MARGIN_Y), "the lane markings"),
    )  # fmt: skip
    for column, size, (lo, hi), what in checks:
        centre = tracks[column].to_numpy() + tracks[size].to_numpy() / 2
        bad = (centre < lo) | (centre > hi)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise HighDFormatError(
                path, f"box centre {column} = {centre[i]:.2f} m lies outside {what}: expected "
                f"{lo:.2f} to {hi:.2f} m", column, i + 2,
            )  # fmt: skip
    ids = tm["id"].to_numpy()
    order = np.argsort(ids, kind="stable")
    vid = tracks["id"].to_numpy()
    pos = np.minimum(np.searchsorted(ids, vid, sorter=order), len(ids) - 1)
    known = ids[order[pos]] == vid
    direction = np.where(known, tm["drivingDirection"].to_numpy()[order[pos]], 0)
    meta_line = order[pos] + 2
    lane = tracks["laneId"].to_numpy()
    vx = tracks["xVelocity"].to_numpy()
    meta_name = files["tracksMeta"].name
    for d, sign in ((1, -1.0), (2, 1.0)):
        lanes = lanes_of_direction(meta, d)
        mine = direction == d
        bad = mine & ((lane < lanes.start) | (lane >= lanes.stop))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise HighDFormatError(
                path, f"laneId {lane[i]} is not a lane of vehicle {vid[i]}'s drivingDirection {d} "
                f"({meta_name} line {meta_line[i]}): expected {lanes.start} to {lanes.stop - 1}",
                "laneId", i + 2,
            )  # fmt: skip
        bad = mine & (sign * vx < -REVERSE_SPEED_TOLERANCE)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            towards = "-x" if d == 1 else "+x"
            raise HighDFormatError(
                path, f"xVelocity {vx[i]} m/s drives against vehicle {vid[i]}'s drivingDirection {d} "
                f"({meta_name} line {meta_line[i]}): expected motion towards {towards} "
                f"(up to {REVERSE_SPEED_TOLERANCE:g} m/s the other way near standstill)",
                "xVelocity", i + 2,
            )  # fmt: skip


def speed_magnitudes(tm: pd.DataFrame) -> pd.DataFrame:
    """tracksMeta with its speed summaries as magnitudes in the driving direction (highD's documentation).

    Files differ: some write them signed, like ``xVelocity``, so that a direction-1 vehicle's are
    negative and its "min" is its fastest. A direction-1 row whose mean is negative is such a row: it is
    negated, min and max swapped. Direction 2 drives towards +x, where the two conventions coincide.
    """
    signed = (tm["drivingDirection"].to_numpy() == 1) & (tm["meanXVelocity"].to_numpy() < 0)
    if not signed.any():
        return tm
    out = tm.copy()
    lo, hi, mean = (tm[c].to_numpy() for c in SPEED_SUMMARY_COLUMNS)
    out["minXVelocity"] = np.where(signed, -hi, lo)
    out["maxXVelocity"] = np.where(signed, -lo, hi)
    out["meanXVelocity"] = np.where(signed, -mean, mean)
    return out


def speed_summaries(speed: np.ndarray, starts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per vehicle, min, max and mean of ``speed`` (rows sorted by vehicle, each vehicle's first row in
    ``starts``): tracksMeta's ``minXVelocity``, ``maxXVelocity`` and ``meanXVelocity`` of |xVelocity|."""
    count = np.diff(np.append(starts, len(speed)))
    return (
        np.minimum.reduceat(speed, starts),
        np.maximum.reduceat(speed, starts),
        np.add.reduceat(speed, starts) / count,
    )


def _validate_speed_summaries(files: dict[str, Path], tracks: pd.DataFrame, tm: pd.DataFrame) -> None:
    """tracksMeta's speed magnitudes (:func:`speed_magnitudes`) against the tracks sorted by (id, frame):
    min <= mean <= max, the mean that of |xVelocity|, min and max inside its range (all up to
    :data:`SPEED_SUMMARY_TOLERANCE`; a noisy frame may widen the tracks' range, so only inclusion)."""
    vid = tracks["id"].to_numpy()
    starts = np.flatnonzero(np.concatenate([[True], vid[1:] != vid[:-1]]))
    speed = np.abs(tracks["xVelocity"].to_numpy())
    observed = dict(zip(("min", "max", "mean"), speed_summaries(speed, starts), strict=True))
    row = pd.Series(np.arange(len(tm)), index=tm["id"].to_numpy()).loc[vid[starts]].to_numpy()
    lo, hi, mean = (tm[c].to_numpy()[row] for c in SPEED_SUMMARY_COLUMNS)
    tol = SPEED_SUMMARY_TOLERANCE
    checks = (
        ("minXVelocity", lo > mean + tol, "min above the mean"),
        ("maxXVelocity", hi < mean - tol, "max below the mean"),
        ("minXVelocity", lo < observed["min"] - tol, "min below the tracks' slowest"),
        ("maxXVelocity", hi > observed["max"] + tol, "max above the tracks' fastest"),
        ("meanXVelocity", np.abs(mean - observed["mean"]) > tol, "mean off the tracks' mean"),
    )
    for column, bad, what in checks:
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise HighDFormatError(
                files["tracksMeta"], f"vehicle {vid[starts][k]}: speeds min {lo[k]:.2f}, max {hi[k]:.2f}, "
                f"mean {mean[k]:.2f} m/s (as magnitudes): {what} by more than {tol:g} m/s; "
                f"{files['tracks'].name}'s |xVelocity| has min {observed['min'][k]:.2f}, "
                f"max {observed['max'][k]:.2f}, mean {observed['mean'][k]:.2f} m/s",
                column, int(row[k]) + 2,
            )  # fmt: skip


def _validate_tracks(files: dict[str, Path], tracks: pd.DataFrame, tm: pd.DataFrame) -> pd.DataFrame:
    """Check tracks.csv against itself and tracksMeta; return it sorted by (id, frame)."""
    path = files["tracks"]
    vid = tracks["id"].to_numpy()
    frame = tracks["frame"].to_numpy()
    order = None
    if np.any(np.diff(vid) < 0) or np.any((np.diff(vid) == 0) & (np.diff(frame) < 0)):
        order = np.lexsort((frame, vid))
        vid, frame = vid[order], frame[order]
    same = vid[1:] == vid[:-1]
    step = np.diff(frame)
    dup = np.concatenate([[False], same & (step == 0)])
    if dup.any():
        i = int(np.flatnonzero(dup)[0])
        raise HighDFormatError(
            path, f"vehicle {vid[i]} has frame {frame[i]} twice", "frame", _first_line(dup, order)
        )
    gap = np.concatenate([[False], same & (step > 1)])
    if gap.any():
        i = int(np.flatnonzero(gap)[0])
        raise HighDFormatError(
            path, f"vehicle {vid[i]} jumps from frame {frame[i - 1]} to {frame[i]} "
            "(frames must be consecutive)",
            "frame", _first_line(gap, order),
        )  # fmt: skip
    starts = np.concatenate([[0], np.flatnonzero(~same) + 1])
    ends = np.concatenate([starts[1:], [len(vid)]]) - 1
    track_ids = vid[starts]
    meta_ids = tm["id"].to_numpy()
    unknown = ~np.isin(track_ids, meta_ids)
    if unknown.any():
        i = int(np.flatnonzero(unknown)[0])
        line = (order[starts[i]] if order is not None else starts[i]) + 2
        raise HighDFormatError(
            path, f"vehicle id {track_ids[i]} is not in {files['tracksMeta'].name}", "id", line
        )
    without = ~np.isin(meta_ids, track_ids)
    if without.any():
        raise HighDFormatError(
            files["tracksMeta"], f"vehicle id {meta_ids[without][0]} has no rows in {path.name}", "id",
            _first_line(without),
        )  # fmt: skip
    by_id = tm.set_index("id")
    lines = np.arange(len(tm)) + 2
    line_of = pd.Series(lines, index=tm["id"].to_numpy())
    for column, actual in (("initialFrame", frame[starts]), ("finalFrame", frame[ends])):
        expected = by_id.loc[track_ids, column].to_numpy()
        bad = expected != actual
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise HighDFormatError(
                files["tracksMeta"],
                f"vehicle {track_ids[i]}: {column} {expected[i]} but {path.name} has frame {actual[i]}",
                column, int(line_of[track_ids[i]]),
            )  # fmt: skip
    if order is not None:
        tracks = tracks.iloc[order].reset_index(drop=True)
    return tracks


# --------------------------------------------------------------------------- writing


def _format_column(values: np.ndarray, decimals: int) -> pa.Array:
    """Fixed-point text of numbers, vectorised (pandas' float_format is ~20x slower on 1M rows)."""
    if decimals == 0:
        return pc.cast(pa.array(np.asarray(values).astype(np.int64)), pa.string())
    scale = 10**decimals
    scaled = np.rint(np.asarray(values, dtype=float) * scale).astype(np.int64)
    negative = scaled < 0
    magnitude = np.abs(scaled)
    whole = pc.cast(pa.array(magnitude // scale), pa.string())
    frac = pc.utf8_lpad(pc.cast(pa.array(magnitude % scale), pa.string()), decimals, "0")
    text = pc.binary_join_element_wise(whole, frac, ".")
    sign = pa.array(np.where(negative, "-", ""))
    return pc.binary_join_element_wise(sign, text, "")


def _write_table(path: Path, frame: pd.DataFrame, columns: tuple[str, ...], int_columns, str_columns) -> None:
    arrays = []
    for name in columns:
        values = frame[name].to_numpy()
        if name in str_columns:
            arrays.append(pa.array([str(v) for v in values], pa.string()))
        else:
            arrays.append(_format_column(values, 0 if name in int_columns else 2))
    table = pa.Table.from_arrays(arrays, names=list(columns))
    # pyarrow quotes header names whatever the quoting style; highD's header is bare.
    with pa.OSFile(str(path), "wb") as sink:
        sink.write((",".join(columns) + "\n").encode())
        options = pacsv.WriteOptions(include_header=False, quoting_style="none")
        pacsv.write_csv(table, sink, write_options=options)


def write_recording(
    data_dir: Path, meta: RecordingMeta, tracks_meta: pd.DataFrame, tracks: pd.DataFrame
) -> dict[str, Path]:
    """Write a recording's three CSV files as highD does (two decimals), each atomically.

    Returns:
        The written files by kind, as :func:`recording_files`.
    """
    data_dir.mkdir(parents=True, exist_ok=True)
    files = recording_files(data_dir, meta.id)
    tables = (
        ("recordingMeta", pd.DataFrame([meta.to_row()]), RECORDING_META_COLUMNS, _META_INT, _META_STR),
        ("tracksMeta", tracks_meta, TRACKS_META_COLUMNS, _TRACKS_META_INT, _TRACKS_META_STR),
        ("tracks", tracks, TRACKS_COLUMNS, _TRACKS_INT, ()),
    )
    for kind, frame, columns, ints, strs in tables:
        with replacing(files[kind]) as tmp:
            _write_table(tmp, frame, columns, ints, strs)
    return files


# recording ids moved to the data model in 0.3 (every layer names recordings; only this one reads highD)
__getattr__ = moved_attributes(__name__, {"check_recording_ids": "hdsumo.datatypes.scenario"})
