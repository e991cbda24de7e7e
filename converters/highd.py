"""Reading and writing highD recordings (``NN_recordingMeta.csv``, ``NN_tracksMeta.csv``,
``NN_tracks.csv``), as described in ``docs/highd_format.md``, and finding them on disk.

:func:`load_recording` returns one :class:`Recording` or raises :class:`HighDFormatError` naming the file,
column and line at fault. Line numbers are file lines: the header is line 1, the first data row line 2.
The format itself (columns, records, bounds, lane numbering) is :mod:`hdsumo.converters.highd_format`; the
checks of what was read, :mod:`hdsumo.converters.highd_checks`.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.csv as pacsv

from hdsumo.common.atomic import replacing
from hdsumo.common.deprecation import moved_attributes
from hdsumo.common.paths import finite_json
from hdsumo.converters.highd_checks import validate_tables
from hdsumo.converters.highd_format import (
    NEIGHBOUR_COLUMNS,
    RECORDING_META_COLUMNS,
    TRACKS_COLUMNS,
    TRACKS_META_COLUMNS,
    HighDFormatError,
    Recording,
    RecordingMeta,
)
from hdsumo.datatypes.scenario import parse_recording_id

# the columns each file holds as whole numbers and as text (the rest: numbers with two decimals)
_TRACKS_INT = ("frame", "id", *NEIGHBOUR_COLUMNS, "laneId")
_TRACKS_META_INT = ("id", "initialFrame", "finalFrame", "numFrames", "drivingDirection", "numLaneChanges")
_TRACKS_META_STR = ("class",)
_META_INT = ("id", "frameRate", "locationId", "numVehicles", "numCars", "numTrucks")
_META_STR = ("month", "weekDay", "startTime", "upperLaneMarkings", "lowerLaneMarkings")

ENV_HIGHD_DIR = "HDSUMO_HIGHD_DIR"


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
    tracks_meta, tracks = validate_tables(files, meta, tracks_meta, tracks)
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


# recording ids moved to the data model in 0.3 (every layer names recordings; only this one reads highD); the
# format and the checks of a read recording moved beside this module in 0.3
__getattr__ = moved_attributes(
    __name__,
    {
        **dict.fromkeys(
            ("check_recording_ids", "recording_name", "MAX_RECORDING_ID"), "hdsumo.datatypes.scenario"
        ),
        **dict.fromkeys(
            (
                "VEHICLE_CLASSES",
                "STRETCH_X",
                "MARKINGS_MARGIN_Y",
                "REVERSE_SPEED_TOLERANCE",
                "SPEED_SUMMARY_COLUMNS",
                "SPEED_SUMMARY_TOLERANCE",
                "lane_ids_from_y",
                "sumo_lane_index",
                "lanes_of_direction",
            ),
            "hdsumo.converters.highd_format",
        ),
        **dict.fromkeys(("speed_magnitudes", "speed_summaries"), "hdsumo.converters.highd_checks"),
    },
)
