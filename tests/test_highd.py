"""The highD reader: accepted spellings, the typed result, and one clear error per kind of bad input."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hdsumo.converters.highd import (
    TRACKS_COLUMNS,
    TRACKS_META_COLUMNS,
    HighDFormatError,
    load_recording,
    parse_recording_spec,
)
from hdsumo.converters.highd_format import lane_ids_from_y, sumo_lane_index
from helpers import BAD_BYTES, BAD_CELLS, Rows, column, corrupt_bytes, edit_csv, negate


@pytest.mark.parametrize("spelling", ["track_07", "07", "7", 7])
def test_recording_spellings(highd_dir: Path, spelling) -> None:
    assert load_recording(highd_dir, spelling).id == 7


def test_root_or_data_folder_and_env(highd_dir: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert load_recording(highd_dir / "data", 7).id == 7
    monkeypatch.setenv("HDSUMO_HIGHD_DIR", str(highd_dir))
    assert load_recording(None, "track_07").files["tracks"].parent == highd_dir / "data"


def test_reader_falls_back_to_nothing(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without a folder the reader refuses; the built-in fallback is its callers' (hdsumo.data.builtin)."""
    monkeypatch.delenv("HDSUMO_HIGHD_DIR", raising=False)
    with pytest.raises(HighDFormatError, match="HDSUMO_HIGHD_DIR"):
        load_recording(None, 7)
    code = (
        "import sys, hdsumo.converters.highd; "
        "print({'hdsumo.data.builtin', 'hdsumo.data.synth'} & {*sys.modules})"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert proc.stdout.strip() == "set()"


def test_typed_recording(highd_dir: Path) -> None:
    rec = load_recording(highd_dir, 7)
    assert rec.lanes_per_direction == {1: 3, 2: 3}
    assert rec.meta.frame_rate == 25
    assert rec.meta.upper_lane_markings.dtype == np.float64
    assert list(rec.tracks.columns) == list(TRACKS_COLUMNS)
    assert list(rec.tracks_meta.columns) == list(TRACKS_META_COLUMNS)
    assert rec.tracks["frame"].dtype == np.int64 and rec.tracks["x"].dtype == np.float64
    assert rec.tracks["laneId"].dtype == np.int32
    assert set(rec.tracks_meta["class"]) <= {"Car", "Truck"}
    # sorted by (id, frame), one row per frame of each vehicle's span
    keys = rec.tracks[["id", "frame"]].to_numpy()
    assert np.all(np.lexsort((keys[:, 1], keys[:, 0])) == np.arange(len(keys)))
    assert rec.tracks_meta["numFrames"].sum() == len(rec.tracks)


def test_parse_recording_spec() -> None:
    assert parse_recording_spec("1-3,7,track_09") == [1, 2, 3, 7, 9]
    assert parse_recording_spec("07") == [7]
    for bad in ("seven", "3-1", "0", "track_x"):
        with pytest.raises(ValueError):
            parse_recording_spec(bad)


def test_lane_numbering_follows_the_spec() -> None:
    upper, lower = np.array([1.0, 2.0, 3.0, 4.0]), np.array([5.0, 6.0, 7.0, 8.0])  # 3+3 lanes
    y = np.array([1.5, 2.5, 3.5, 4.5, 5.5, 6.5, 7.5])
    assert lane_ids_from_y(y, upper, lower).tolist() == [2, 3, 4, 5, 6, 7, 8]
    lane_id = np.array([2, 3, 4, 6, 7, 8, 5])
    direction = np.array([1, 1, 1, 2, 2, 2, 2])
    # direction 1: laneId 2 (top) is its rightmost lane; direction 2: laneId 8 (bottom) is.
    assert sumo_lane_index(lane_id, direction, 4, 4).tolist() == [0, 1, 2, 2, 1, 0, -1]


def _expect(rec_dir: Path, file_kind: str, pattern: str, line: int | None = None, col: str | None = None):
    with pytest.raises(HighDFormatError) as info:
        load_recording(rec_dir, 7)
    err = info.value
    assert err.file.name.endswith(f"{file_kind}.csv"), str(err)
    assert re.search(pattern, str(err)), str(err)
    if line is not None:
        assert err.line == line, str(err)
    if col is not None:
        assert err.column == col, str(err)
    return err


def test_missing_file(recording_copy) -> None:
    folder, files = recording_copy()
    files["tracksMeta"].unlink()
    _expect(folder, "tracksMeta", "file missing")


def test_missing_folder(tmp_path: Path) -> None:
    with pytest.raises(HighDFormatError, match="does not exist"):
        load_recording(tmp_path / "nowhere", 7)


def test_missing_column(recording_copy) -> None:
    folder, files = recording_copy()
    edit_csv(files["tracks"], lambda rows: [r[:12] + r[13:] for r in rows])  # drop dhw
    _expect(folder, "tracks", "missing column.*dhw", line=1)


def test_extra_column(recording_copy) -> None:
    folder, files = recording_copy()
    edit_csv(
        files["tracksMeta"],
        lambda rows: [r + (["colour"] if i == 0 else ["red"]) for i, r in enumerate(rows)],
    )
    _expect(folder, "tracksMeta", "unexpected column.*colour", line=1)


def test_renamed_column(recording_copy) -> None:
    folder, files = recording_copy()

    def rename(rows: Rows) -> None:
        rows[0][column(rows, "xVelocity")] = "xVel"

    edit_csv(files["tracks"], rename)
    _expect(folder, "tracks", "missing column.*xVelocity.*unexpected column.*xVel", line=1)


@pytest.mark.parametrize(
    ("value", "pattern"), [("abc", "'abc' is not a number"), ("nan", "not finite"), ("inf", "not finite"),
                           ("", "empty value"), ("2.5", "not a whole number")],
)  # fmt: skip
def test_bad_values_name_line_and_column(recording_copy, value: str, pattern: str) -> None:
    folder, files = recording_copy()
    name = "laneId" if value == "2.5" else "x"

    def poison(rows: Rows) -> None:
        rows[5][column(rows, name)] = value

    edit_csv(files["tracks"], poison)
    _expect(folder, "tracks", pattern, line=6, col=name)


def test_duplicated_frame(recording_copy) -> None:
    folder, files = recording_copy()
    edit_csv(files["tracks"], lambda rows: rows[:10] + [rows[9]] + rows[10:])
    _expect(folder, "tracks", r"has frame \d+ twice", col="frame")


def test_gap_in_frames(recording_copy) -> None:
    folder, files = recording_copy()
    edit_csv(files["tracks"], lambda rows: rows[:10] + rows[11:])
    _expect(folder, "tracks", "frames must be consecutive", line=11, col="frame")


def test_track_id_not_in_meta(recording_copy) -> None:
    folder, files = recording_copy()
    edit_csv(files["tracksMeta"], lambda rows: rows[:3] + rows[4:])  # drop vehicle on line 4
    _expect(folder, "tracks", "not in 07_tracksMeta.csv", col="id")


def test_meta_id_without_tracks(recording_copy) -> None:
    folder, files = recording_copy()

    def drop_vehicle(rows: Rows) -> Rows:
        vid = rows[1][column(rows, "id")]
        return [rows[0]] + [r for r in rows[1:] if r[column(rows, "id")] != vid]

    edit_csv(files["tracks"], drop_vehicle)
    _expect(folder, "tracksMeta", "has no rows in 07_tracks.csv", line=2, col="id")


def test_initial_frame_disagrees(recording_copy) -> None:
    folder, files = recording_copy()

    def shift(rows: Rows) -> None:
        r = rows[2]
        r[column(rows, "initialFrame")] = str(int(r[column(rows, "initialFrame")]) + 1)
        r[column(rows, "numFrames")] = str(int(r[column(rows, "numFrames")]) - 1)

    edit_csv(files["tracksMeta"], shift)
    _expect(folder, "tracksMeta", "initialFrame .* has frame", line=3, col="initialFrame")


def test_num_frames_disagrees(recording_copy) -> None:
    folder, files = recording_copy()

    def bump(rows: Rows) -> None:
        rows[4][column(rows, "numFrames")] = "99999"

    edit_csv(files["tracksMeta"], bump)
    _expect(folder, "tracksMeta", "numFrames 99999", line=5, col="numFrames")


@pytest.mark.parametrize(
    ("name", "value", "pattern"),
    [("drivingDirection", "3", "not 1 or 2"), ("class", "Bus", "'Bus' is not Car or Truck")],
)
def test_bad_categories(recording_copy, name: str, value: str, pattern: str) -> None:
    folder, files = recording_copy()

    def poison(rows: Rows) -> None:
        rows[3][column(rows, name)] = value

    edit_csv(files["tracksMeta"], poison)
    _expect(folder, "tracksMeta", pattern, line=4, col=name)


def test_markings_not_ascending(recording_copy) -> None:
    folder, files = recording_copy()

    def swap(rows: Rows) -> None:
        i = column(rows, "upperLaneMarkings")
        rows[1][i] = ";".join(reversed(rows[1][i].split(";")))

    edit_csv(files["recordingMeta"], swap)
    _expect(folder, "recordingMeta", "not strictly ascending", line=2, col="upperLaneMarkings")


def test_recording_id_disagrees(recording_copy) -> None:
    folder, files = recording_copy()

    def other_id(rows: Rows) -> None:
        rows[1][0] = "8"

    edit_csv(files["recordingMeta"], other_id)
    _expect(folder, "recordingMeta", "recording id 8 disagrees", line=2, col="id")


def test_unsorted_tracks_are_sorted(recording_copy) -> None:
    folder, files = recording_copy()
    original = load_recording(folder, 7).tracks
    edit_csv(files["tracks"], lambda rows: [rows[0]] + rows[1:][::-1])
    pd.testing.assert_frame_equal(load_recording(folder, 7).tracks, original)


@pytest.mark.parametrize(("kind", "name", "row", "value", "pattern"), BAD_CELLS, ids=lambda v: str(v)[:12])
def test_implausible_track_values(recording_copy, kind: str, name: str, row: int, value, pattern: str):
    folder, files = recording_copy()

    def poison(rows: Rows) -> None:
        i = column(rows, name)
        rows[row][i] = value(rows[row][i]) if callable(value) else value

    edit_csv(files[kind], poison)
    _expect(folder, kind, pattern, line=row + 1, col=name)


def test_lane_of_the_other_carriageway(recording_copy) -> None:
    folder, files = recording_copy()
    rec = load_recording(folder, 7)
    lane = {1: 6, 2: 2}[int(rec.tracks_meta["drivingDirection"].iloc[0])]  # 3+3: upper 2-4, lower 6-8
    first_id = str(rec.tracks_meta["id"].iloc[0])

    def poison(rows: Rows) -> None:
        row = next(r for r in rows[1:] if r[column(rows, "id")] == first_id)
        row[column(rows, "laneId")] = str(lane)

    edit_csv(files["tracks"], poison)
    _expect(folder, "tracks", f"laneId {lane} is not a lane", col="laneId")


def test_standstill_noise_against_the_direction_is_accepted(recording_copy) -> None:
    folder, files = recording_copy()

    def creep_back(rows: Rows) -> None:
        # a row of the longest track, so that one frame's speed hardly moves the vehicle's mean speed
        ids = [r[column(rows, "id")] for r in rows[1:]]
        longest = max(set(ids), key=ids.count)
        row = rows[1 + ids.index(longest) + ids.count(longest) // 2]
        i = column(rows, "xVelocity")
        row[i] = f"{0.5 if float(row[i]) < 0 else -0.5:.2f}"

    edit_csv(files["tracks"], creep_back)
    assert load_recording(folder, 7).id == 7


def _speed_columns(rows: Rows) -> list[int]:
    """Indices of drivingDirection and the three speed summaries of tracksMeta."""
    return [column(rows, c) for c in ("drivingDirection", "minXVelocity", "maxXVelocity", "meanXVelocity")]


def test_speeds_signed_or_as_magnitudes(recording_copy) -> None:
    """Files write tracksMeta's speeds as magnitudes (highD's documentation) or signed like xVelocity."""
    folder, files = recording_copy()
    magnitudes = load_recording(folder, 7)

    def signed(rows: Rows) -> None:
        d, lo, hi, mean = _speed_columns(rows)
        for row in rows[1:]:
            if row[d] == "1":  # towards -x: negative, and "min" is the fastest
                row[lo], row[hi], row[mean] = (negate(row[i]) for i in (hi, lo, mean))

    edit_csv(files["tracksMeta"], signed)
    written = pd.read_csv(files["tracksMeta"])
    assert (written.loc[written["drivingDirection"] == 1, "meanXVelocity"] < 0).all()
    # Either way the recording carries magnitudes, the same numbers.
    pd.testing.assert_frame_equal(load_recording(folder, 7).tracks_meta, magnitudes.tracks_meta)


@pytest.mark.parametrize("error", ["km/h", "half signed"])
def test_speeds_that_disagree_with_the_tracks(recording_copy, error: str) -> None:
    folder, files = recording_copy()

    def spoil(rows: Rows) -> None:
        d, _, _, mean = _speed_columns(rows)
        row = next(r for r in rows[1:] if r[d] == "1")
        row[mean] = f"{float(row[mean]) * 3.6:.2f}" if error == "km/h" else negate(row[mean])

    edit_csv(files["tracksMeta"], spoil)
    _expect(folder, "tracksMeta", r"as magnitudes.*by more than 0.5 m/s")


def test_spaces_around_separators_are_tolerated(recording_copy) -> None:
    folder, files = recording_copy()
    original = load_recording(folder, 7)

    def pad(rows: Rows) -> Rows:
        return [[f" {cell} " for cell in r] for r in rows]

    for kind in ("recordingMeta", "tracksMeta", "tracks"):
        edit_csv(files[kind], pad)
    files["recordingMeta"].write_text(files["recordingMeta"].read_text().replace("\n", "   \n"))
    padded = load_recording(folder, 7)
    pd.testing.assert_frame_equal(padded.tracks, original.tracks)
    pd.testing.assert_frame_equal(padded.tracks_meta, original.tracks_meta)
    assert padded.meta.week_day == original.meta.week_day
    assert np.array_equal(padded.meta.lower_lane_markings, original.meta.lower_lane_markings)


@pytest.mark.parametrize(("kind", "line", "raw"), BAD_BYTES)
def test_bytes_that_are_not_utf8_name_the_line(recording_copy, kind: str, line: int, raw: bytes) -> None:
    folder, files = recording_copy()
    corrupt_bytes(files[kind], line, raw)
    _expect(folder, kind, "are not UTF-8 text", line=line)
