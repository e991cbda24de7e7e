"""Checks of a highD recording's tables once read (:mod:`hdsumo.converters.highd`), each raising
:class:`~hdsumo.converters.highd_format.HighDFormatError` naming the file, column and line at fault: the
vehicles of tracksMeta, the plausibility of every tracks row, the tracks against tracksMeta, and tracksMeta's
speed summaries against the tracks. Line numbers are file lines: the header is line 1, the first data row
line 2.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from hdsumo.converters.highd_format import (
    MARKINGS_MARGIN_Y,
    REVERSE_SPEED_TOLERANCE,
    SPEED_SUMMARY_COLUMNS,
    SPEED_SUMMARY_TOLERANCE,
    STRETCH_X,
    VEHICLE_CLASSES,
    HighDFormatError,
    RecordingMeta,
    lanes_of_direction,
)


def validate_tables(
    files: dict[str, Path], meta: RecordingMeta, tracks_meta: pd.DataFrame, tracks: pd.DataFrame
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Check a recording's tracksMeta and tracks (as read, columns typed) against each other and ``meta``;
    return them as :class:`~hdsumo.converters.highd_format.Recording` holds them: tracksMeta sorted by id
    with its speed summaries as magnitudes (:func:`speed_magnitudes`), tracks sorted by (id, frame).

    Args:
        files: the recording's three files by kind ("recordingMeta", "tracksMeta", "tracks"), for messages.
    """
    _validate_tracks_meta(files["tracksMeta"], tracks_meta)
    _validate_track_values(files, tracks, tracks_meta, meta)
    tracks = _validate_tracks(files, tracks, tracks_meta)
    tracks_meta = speed_magnitudes(tracks_meta)
    _validate_speed_summaries(files, tracks, tracks_meta)
    tracks_meta = tracks_meta.sort_values("id", kind="stable").reset_index(drop=True)
    return tracks_meta, tracks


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
