"""Built-in synthetic recordings (hdsumo.data.synth): highD format, internal consistency, highD-like traffic.

Real SUMO runs, no mocks. Four short recordings (free and dense, 2+2 and 3+3 lanes) are synthesized once
per module; the full-length range checks are marked slow.
"""

from __future__ import annotations

import csv
import re
import struct
import time
import zlib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from PIL import Image

import hdsumo
from hdsumo.converters.highd import (
    RECORDING_META_COLUMNS,
    TRACKS_COLUMNS,
    TRACKS_META_COLUMNS,
    Recording,
    load_recording,
    recording_files,
)
from hdsumo.converters.highd_format import lane_ids_from_y
from hdsumo.data import synth
from hdsumo.data.synth.columns import human_lane_changes

SHORT = 120.0  # [s] per recording: ~100-350 vehicles, a few seconds of SUMO each
# Recording id -> what it must be: 7 free 3+3 (location 1), 9 dense 3+3, 1 free 2+2, 3 dense 2+2.
CASES = {7: (False, 3), 9: (True, 3), 1: (False, 2), 3: (True, 2)}
ROUNDING = 0.005 + 1e-9  # half of the last written decimal


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("synth")
    for rid in CASES:
        synth.synthesize_recording(rid, out, duration=SHORT)
    return out


@pytest.fixture(scope="module")
def recordings(data_dir: Path) -> dict[int, Recording]:
    return {rid: load_recording(data_dir, rid) for rid in CASES}


def _with_meta(rec: Recording) -> pd.DataFrame:
    """tracks with drivingDirection and class of each row."""
    return rec.tracks.merge(rec.tracks_meta[["id", "drivingDirection", "class"]], on="id", how="left")


def _rightmost(tracks: pd.DataFrame, rec: Recording) -> np.ndarray:
    """Per row: is it on its carriageway's rightmost lane (direction 1: laneId 2; 2: the largest)?"""
    largest = len(rec.meta.upper_lane_markings) + len(rec.meta.lower_lane_markings)
    d = tracks["drivingDirection"].to_numpy()
    lane = tracks["laneId"].to_numpy()
    return np.where(d == 1, lane == 2, lane == largest)


# --------------------------------------------------------------------------- plans and locations


def test_locations_table() -> None:
    assert sorted(synth.LOCATIONS) == [1, 2, 3, 4, 5, 6]
    for loc in synth.LOCATIONS.values():
        assert loc.lanes == ((2, 2) if loc.id in (2, 5) else (3, 3))
        assert all(3.4 <= w <= 4.0 for w in loc.upper_lane_widths + loc.lower_lane_widths)
        assert loc.speed_limit == -1 or 25 < loc.speed_limit < 40
        assert 400 <= loc.window_length <= 425
    assert any(not loc.has_speed_limit for loc in synth.LOCATIONS.values())


def test_recording_plan_is_deterministic_and_covers_locations() -> None:
    assert synth.recording_plan(7) == synth.recording_plan(7)
    assert synth.recording_plan(7, seed=5) != synth.recording_plan(7)
    assert synth.recording_plan(7).seed == synth.default_seed(7)
    assert synth.recording_plan(7).duration == synth.DEFAULT_DURATION
    plans = [synth.recording_plan(rid) for rid in range(1, 61)]
    assert {p.location.id for p in plans} == set(synth.LOCATIONS)
    assert 15 <= sum(p.dense for p in plans) <= 25
    p7 = plans[6]
    assert not p7.dense and p7.location.lanes == (3, 3)
    # Same location, different origins (within +-0.3 m), markings spaced by the lane widths.
    same = [p for p in plans if p.location.id == p7.location.id]
    assert len({p.upper_markings for p in same}) > 1
    for p in same:
        base_upper, base_lower = p.location.markings()
        assert np.all(np.abs(p.markings(1) - base_upper) <= 0.31)
        assert np.allclose(np.diff(p.markings(2)), p.location.lower_lane_widths, atol=0.011)
        assert 1.5 <= p.markings(2)[0] - p.markings(1)[-1] <= 2.5
    with pytest.raises(ValueError):
        synth.recording_plan(0)


# --------------------------------------------------------------------------- files and format


def test_writes_all_files_that_pass_validation(data_dir: Path, recordings: dict[int, Recording]) -> None:
    for rid, rec in recordings.items():
        assert rec.files == recording_files(data_dir, rid)
        assert (data_dir / f"{rid:02d}_highway.png").is_file()
        assert rec.meta.id == rid and rec.meta.frame_rate == 25
        assert len(rec.tracks_meta) > 50
        plan = synth.recording_plan(rid, rec.meta.duration)
        assert rec.generator == {  # what made it, read back from NN_generator.json
            "generator": "hdsumo.data.synth", "version": synth.SYNTH_FORMAT_VERSION,
            "hdsumo_version": hdsumo.__version__, "recording_id": rid, "seed": plan.seed,
            "duration": rec.meta.duration,
            "location_id": plan.location.id, "dense": plan.dense,
        }  # fmt: skip


def test_every_column_present_with_two_decimals(data_dir: Path) -> None:
    two = re.compile(r"-?\d+\.\d\d")
    whole = re.compile(r"-?\d+")
    int_columns = {"frame", "id", "precedingId", "followingId", "leftPrecedingId", "leftAlongsideId",
                   "leftFollowingId", "rightPrecedingId", "rightAlongsideId", "rightFollowingId", "laneId",
                   "initialFrame", "finalFrame", "numFrames", "drivingDirection", "numLaneChanges",
                   "frameRate", "locationId", "numVehicles", "numCars", "numTrucks"}  # fmt: skip
    text_columns = {"class", "month", "weekDay", "startTime", "upperLaneMarkings", "lowerLaneMarkings"}
    for kind, columns in (("recordingMeta", RECORDING_META_COLUMNS), ("tracksMeta", TRACKS_META_COLUMNS),
                          ("tracks", TRACKS_COLUMNS)):  # fmt: skip
        with recording_files(data_dir, 9)[kind].open() as f:
            reader = csv.reader(f)
            assert tuple(next(reader)) == columns
            for n, row in enumerate(reader):
                if n >= 3000:
                    break
                assert len(row) == len(columns)
                for name, value in zip(columns, row, strict=True):
                    if name in text_columns:
                        continue
                    pattern = whole if name in int_columns else two
                    assert pattern.fullmatch(value), f"{kind}.{name} = {value!r}"
    meta = next(csv.DictReader(recording_files(data_dir, 9)["recordingMeta"].open()))
    assert re.fullmatch(r"\d\d\.20\d\d", meta["month"]) and re.fullmatch(r"\d\d:\d\d", meta["startTime"])
    assert meta["weekDay"] in ("Mon", "Tue", "Wed", "Thu", "Fri", "Sat", "Sun")
    assert all(two.fullmatch(v) for v in meta["upperLaneMarkings"].split(";"))


def test_highway_png_is_a_valid_picture(data_dir: Path, recordings: dict[int, Recording]) -> None:
    data = (data_dir / "07_highway.png").read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    length, kind = struct.unpack(">I4s", data[8:16])
    assert kind == b"IHDR"
    width, height, depth, colour = struct.unpack(">IIBB", data[16:26])
    assert (depth, colour) == (8, 2)
    assert width >= 400 and height >= recordings[7].meta.lower_lane_markings[-1]
    idat = data.index(b"IDAT")
    size = struct.unpack(">I", data[idat - 4 : idat])[0]
    raw = zlib.decompress(data[idat + 4 : idat + 4 + size])
    assert len(raw) == height * (1 + 3 * width)
    # Decoded, it is exactly the picture the generator draws.
    pixels = np.asarray(Image.open(data_dir / "07_highway.png"))
    assert np.array_equal(pixels, synth.highway_image(synth.recording_plan(7, SHORT)))


def test_highway_png_has_highds_scale(data_dir: Path, recordings: dict[int, Recording]) -> None:
    """highD's visualiser places a box at metres / 0.10106 / 4 px: the picture's road must be there."""

    def px(metres):
        return np.asarray(metres) / 0.10106 / 4

    rec = recordings[7]
    pixels = np.asarray(Image.open(data_dir / "07_highway.png")).astype(int)
    height, width = pixels.shape[:2]
    plan = synth.recording_plan(7, SHORT)
    assert px(plan.window_length) <= width < px(plan.window_length) + 1
    # Marking rows: white runs down the first column (a dash starts at x = 0), one per marking.
    white = (pixels[:, 0] >= 230).all(axis=1)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], white.astype(int), [0]])))
    centres = (edges[0::2] + edges[1::2]) / 2  # [px] row centres of the runs
    markings = np.concatenate([rec.meta.upper_lane_markings, rec.meta.lower_lane_markings])
    assert len(centres) == len(markings)
    assert np.abs(centres - px(markings)).max() <= 1.0
    assert height >= px(rec.meta.lower_lane_markings[-1])
    # Every vehicle's box, placed with the formula from its upper-left corner (highD's x, y), lies on the
    # road, in the lane between the picture's markings that its laneId names.
    t = rec.tracks
    left, top = px(t["x"]), px(t["y"])
    col = (left + px(t["width"]) / 2).astype(int)
    row = top + px(t["height"]) / 2
    assert col.min() >= 0 and col.max() < width and top.min() >= 0 and (top + px(t["height"])).max() < height
    assert not (pixels[row.astype(int), col] == (86, 120, 62)).all(axis=1).any(), "a box on the grass"
    n_upper = len(rec.meta.upper_lane_markings)
    lane = lane_ids_from_y(row, centres[:n_upper], centres[n_upper:])
    assert (lane == t["laneId"].to_numpy()).mean() > 0.99  # a centre within a pixel of a marking may miss


def test_recording_meta(recordings: dict[int, Recording]) -> None:
    for rid, rec in recordings.items():
        plan = synth.recording_plan(rid, SHORT)
        meta, tm = rec.meta, rec.tracks_meta
        assert meta.location_id == plan.location.id
        limit = plan.location.speed_limit
        assert meta.speed_limit == (round(limit, 2) if plan.location.has_speed_limit else -1)
        assert rec.lanes_per_direction == {1: CASES[rid][1], 2: CASES[rid][1]}
        assert np.allclose(meta.upper_lane_markings, plan.markings(1))
        assert meta.duration == SHORT
        assert meta.num_vehicles == len(tm) == meta.num_cars + meta.num_trucks
        assert meta.num_trucks == (tm["class"] == "Truck").sum()
        assert meta.total_driven_distance == pytest.approx(tm["traveledDistance"].sum(), abs=0.01)
        assert meta.total_driven_time == pytest.approx(tm["numFrames"].sum() / 25, abs=0.01)
        assert rec.tracks["frame"].min() == 1 and rec.tracks["frame"].max() == int(SHORT * 25)


# --------------------------------------------------------------------------- consistency of the columns


def test_geometry_follows_highd_conventions(recordings: dict[int, Recording]) -> None:
    for rec in recordings.values():
        t = _with_meta(rec)
        tm = rec.tracks_meta.set_index("id")
        d = t["drivingDirection"].to_numpy()
        standing = t["xVelocity"] == 0  # queued in a congestion wave
        assert np.all(np.where(d == 1, t["xVelocity"] < 0, t["xVelocity"] > 0) | standing)
        # width = length along x, height = vehicle width, as in tracksMeta.
        assert np.array_equal(t["width"].to_numpy(), tm.loc[t["id"], "width"].to_numpy())
        assert np.array_equal(t["height"].to_numpy(), tm.loc[t["id"], "height"].to_numpy())
        cars, trucks = tm[tm["class"] == "Car"], tm[tm["class"] == "Truck"]
        assert cars["width"].between(3.8, 5.2).all() and cars["height"].between(1.7, 2.0).all()
        assert trucks["width"].between(10.0, 18.5).all() and trucks["height"].between(2.45, 2.6).all()
        # Centres inside the window and on their own carriageway's lanes.
        cx = t["x"] + t["width"] / 2
        assert cx.min() >= -0.01 and cx.max() <= synth.recording_plan(rec.id).window_length + 0.01
        upper, lower = rec.meta.upper_lane_markings, rec.meta.lower_lane_markings
        lane = lane_ids_from_y((t["y"] + t["height"] / 2).to_numpy(), upper, lower)
        assert np.array_equal(lane, t["laneId"].to_numpy())
        # 3+3: upper lanes 2-4, median 5, lower lanes 6-8 (2+2: 2-3, 4, 5-6).
        n_up, n_all = len(upper), len(upper) + len(lower)
        assert np.all(np.where(d == 1, (lane >= 2) & (lane <= n_up), (lane >= n_up + 2) & (lane <= n_all)))
        # Sight distances: centre to the window ends along the direction of travel.
        total = t["frontSightDistance"] + t["backSightDistance"]
        assert np.allclose(total, synth.recording_plan(rec.id).window_length, atol=0.011)
        front_end = np.where(d == 2, synth.recording_plan(rec.id).window_length - cx, cx)
        assert np.allclose(t["frontSightDistance"], front_end, atol=0.011)


def test_tracks_meta_agrees_with_tracks(recordings: dict[int, Recording]) -> None:
    for rec in recordings.values():
        t = rec.tracks
        g = t.groupby("id", sort=True)
        tm = rec.tracks_meta.set_index("id")
        assert np.array_equal(g["frame"].min().to_numpy(), tm["initialFrame"].to_numpy())
        assert np.array_equal(g["frame"].max().to_numpy(), tm["finalFrame"].to_numpy())
        assert np.array_equal(g.size().to_numpy(), tm["numFrames"].to_numpy())
        # Speeds in the driving direction (magnitudes), as highD documents them, in the file itself.
        written = pd.read_csv(rec.files["tracksMeta"]).set_index("id")
        speed = t["xVelocity"].abs().groupby(t["id"], sort=True)
        for column, agg in (("minXVelocity", "min"), ("maxXVelocity", "max"), ("meanXVelocity", "mean")):
            assert np.allclose(speed.agg(agg).to_numpy(), written[column].to_numpy(), atol=0.011)
            assert np.array_equal(written[column].to_numpy(), tm[column].to_numpy())
        for column, source in (("minDHW", "dhw"), ("minTHW", "thw"), ("minTTC", "ttc")):
            positive = t[source].where(t[source] > 0)
            expected = positive.groupby(t["id"]).min().fillna(-1).to_numpy()
            assert np.allclose(expected, tm[column].to_numpy(), atol=0.011), column
        lane = t["laneId"].to_numpy()
        same = t["id"].to_numpy()[1:] == t["id"].to_numpy()[:-1]
        changes = pd.Series((lane[1:] != lane[:-1]) & same).groupby(t["id"].to_numpy()[1:]).sum()
        changes = changes.reindex(tm.index, fill_value=0).to_numpy()
        assert np.array_equal(changes, tm["numLaneChanges"].to_numpy())
        span = (g["x"].last() - g["x"].first()).abs()
        assert np.allclose(span.to_numpy(), tm["traveledDistance"].to_numpy(), atol=0.011)


def test_headways_match_the_preceding_vehicle(recordings: dict[int, Recording]) -> None:
    for rec in recordings.values():
        t = _with_meta(rec)
        none = t["precedingId"] == 0
        assert (t.loc[none, ["dhw", "thw", "ttc", "precedingXVelocity"]] == 0).all().all()
        ego = t[~none]
        pre = t.set_index(["frame", "id"]).loc[list(zip(ego["frame"], ego["precedingId"], strict=True))]
        assert np.array_equal(pre["laneId"].to_numpy(), ego["laneId"].to_numpy())
        d = ego["drivingDirection"].to_numpy()
        x_e, w_e = ego["x"].to_numpy(), ego["width"].to_numpy()
        x_p, w_p = pre["x"].to_numpy(), pre["width"].to_numpy()
        gap = np.where(d == 2, x_p - (x_e + w_e), x_e - (x_p + w_p))
        dhw = ego["dhw"].to_numpy()
        assert np.abs(dhw - gap).max() <= 0.02
        assert dhw.min() > 0, "vehicles of one lane must not overlap"
        speed = np.abs(ego["xVelocity"].to_numpy())
        moving = speed > 0.5
        thw = ego["thw"].to_numpy()[moving]
        # thw, dhw and |xVelocity| are each rounded to 0.01: to first order that moves dhw/|xVelocity| by
        # ROUNDING/v (dhw) and thw * ROUNDING/v (speed), which a vehicle crawling in a jam makes large.
        expected, v = dhw[moving] / speed[moving], speed[moving]
        assert np.all(np.abs(thw - expected) <= 1.05 * ROUNDING * (1 + (1 + expected) / v) + 1e-6)
        assert np.array_equal(ego["precedingXVelocity"].to_numpy(), pre["xVelocity"].to_numpy())
        # ttc along the direction of travel: positive when closing, negative when the gap opens.
        closing = np.where(d == 2, 1, -1) * (ego["xVelocity"].to_numpy() - pre["xVelocity"].to_numpy())
        ttc = ego["ttc"].to_numpy()
        clear = np.abs(closing) > 0.05
        assert np.array_equal(np.sign(ttc[clear]), np.sign(closing[clear]))
        # Rounded velocities leave up to 0.01 m/s of error in the closing speed, rounded dhw 0.005 m.
        c, g = np.abs(closing[clear]), dhw[clear]
        assert np.all(np.abs(ttc[clear]) >= (g - 0.006) / (c + 0.011) - 0.006)
        assert np.all(np.abs(ttc[clear]) <= (g + 0.006) / (c - 0.011) + 0.006)
        assert (ttc < 0).any() and (ttc > 0).any()


def test_neighbours_follow_the_direction_of_travel(recordings: dict[int, Recording]) -> None:
    for rec in recordings.values():
        t = _with_meta(rec)
        by_key = t.set_index(["frame", "id"])
        d = t["drivingDirection"].to_numpy()
        sign = np.where(d == 2, 1.0, -1.0)
        s = sign * (t["x"] + t["width"] / 2).to_numpy()
        half = t["width"].to_numpy() / 2
        left = np.where(d == 1, 1, -1)  # direction 1's left is down the image: larger laneId
        lane = t["laneId"].to_numpy()
        for column, lane_offset, where in (
            ("precedingId", 0, "ahead"), ("followingId", 0, "behind"),
            ("leftPrecedingId", left, "ahead"), ("leftAlongsideId", left, "along"),
            ("leftFollowingId", left, "behind"), ("rightPrecedingId", -left, "ahead"),
            ("rightAlongsideId", -left, "along"), ("rightFollowingId", -left, "behind"),
        ):  # fmt: skip
            has = t[column].to_numpy() != 0
            if column.startswith(("left", "right")):
                assert has.any(), column
            rows = by_key.loc[list(zip(t["frame"][has], t[column][has], strict=True))]
            assert np.array_equal(rows["laneId"].to_numpy(), (lane + lane_offset)[has]), column
            assert np.array_equal(rows["drivingDirection"].to_numpy(), d[has]), column
            s_n = sign[has] * (rows["x"] + rows["width"] / 2).to_numpy()
            gap_ahead = (s_n - rows["width"].to_numpy() / 2) - (s[has] + half[has])
            gap_behind = (s[has] - half[has]) - (s_n + rows["width"].to_numpy() / 2)
            # Beside the ego, "preceding" and "following" are clear of it; in its lane they never overlap.
            if where == "ahead":
                assert np.all(s_n > s[has]) and gap_ahead.min() >= -0.02, column
            elif where == "behind":
                assert np.all(s_n < s[has]) and gap_behind.min() >= -0.02, column
            else:
                assert np.all((gap_ahead < 0.02) & (gap_behind < 0.02)), column
        # precedingId and followingId are each other's inverse.
        pre = t[t["precedingId"] != 0]
        back = by_key.loc[list(zip(pre["frame"], pre["precedingId"], strict=True)), "followingId"]
        assert np.array_equal(back.to_numpy(), pre["id"].to_numpy())


# --------------------------------------------------------------------------- highD-like traffic


def _traffic_stats(rec: Recording) -> dict[str, float]:
    t = _with_meta(rec)
    tm = rec.tracks_meta
    cars, trucks = tm["class"] == "Car", tm["class"] == "Truck"
    truck_rows = t["class"] == "Truck"
    thw = t["thw"][t["thw"] > 0]
    return {
        "car_speed": float(tm.loc[cars, "meanXVelocity"].abs().mean()),
        "truck_speed": float(tm.loc[trucks, "meanXVelocity"].abs().mean()),
        "truck_share": float(trucks.mean()),
        "trucks_right": float(_rightmost(t, rec)[truck_rows.to_numpy()].mean()),
        "lane_changes": float(tm["numLaneChanges"].mean()),
        "lateral_speed": float(t["yVelocity"].abs().max()),
        "acceleration": float(np.hypot(t["xAcceleration"], t["yAcceleration"]).max()),
        "thw_median": float(thw.median()),
        "flow": len(tm) / rec.meta.duration,  # [veh/s]
    }


def _check_ranges(rec: Recording, dense: bool) -> dict[str, float]:
    st = _traffic_stats(rec)
    if not dense:
        assert 28.0 <= st["car_speed"] <= 36.0, st
    assert st["truck_speed"] < st["car_speed"], st
    assert 0.10 <= st["truck_share"] <= 0.30, st
    assert st["trucks_right"] >= 0.75, st
    assert 0.02 <= st["lane_changes"] <= 0.2, st
    assert st["lateral_speed"] < 2.0, st  # a quick lane change peaks near 1.6 m/s
    assert st["acceleration"] < 6.0, st  # hard braking in a congestion wave, short of emergency braking
    if dense:
        assert 1.0 <= st["thw_median"] <= 3.0, st
    return st


@pytest.mark.parametrize("rid", sorted(CASES))
def test_traffic_in_highd_ranges(recordings: dict[int, Recording], rid: int) -> None:
    _check_ranges(recordings[rid], dense=CASES[rid][0])


def test_dense_is_denser_and_cars_faster_on_the_left(recordings: dict[int, Recording]) -> None:
    for free, dense in ((7, 9), (1, 3)):
        sf, sd = _traffic_stats(recordings[free]), _traffic_stats(recordings[dense])
        assert sd["flow"] > 1.3 * sf["flow"] and sd["car_speed"] < sf["car_speed"]
        assert sd["thw_median"] < sf["thw_median"]
    for rid in (7, 1):
        rec = recordings[rid]
        t = _with_meta(rec)
        cars = t[(t["class"] == "Car") & (t["drivingDirection"] == 2)]
        by_lane = cars["xVelocity"].groupby(cars["laneId"]).mean()
        # Direction 2: the largest laneId is the rightmost lane, so speeds fall with laneId.
        assert np.all(np.diff(by_lane.to_numpy()) < 0), by_lane
        lateral = t[t["yVelocity"].abs() > 0.3]
        assert len(lateral) > 25 * 3, "lane changes last several seconds"


# --------------------------------------------------------------------------- lane changes


def _lane_change_profiles(rec: Recording) -> list[np.ndarray]:
    """yVelocity of each lane change seen whole: the run of |yVelocity| > 0.1 m/s around a laneId switch,
    with still frames on both sides inside the track."""
    out = {}
    for vid, t in rec.tracks.groupby("id"):
        vy, lane = t["yVelocity"].to_numpy(), t["laneId"].to_numpy()
        active = np.abs(vy) > 0.1
        for k in np.flatnonzero(lane[1:] != lane[:-1]) + 1:
            if not active[k]:
                continue
            lo, hi = k, k
            while lo > 0 and active[lo - 1]:
                lo -= 1
            while hi < len(vy) - 1 and active[hi + 1]:
                hi += 1
            if lo > 0 and hi < len(vy) - 1:
                out[vid, lo] = vy[lo : hi + 1]  # once, even if it crosses two markings
    return list(out.values())


def test_lane_changes_are_s_shaped_and_differ_per_driver(recordings: dict[int, Recording]) -> None:
    """A lateral speed that rises to one peak half-way and falls back (not a constant-speed slide), about
    1 m/s at its peak and a few seconds long, different from driver to driver."""
    profiles = [p for rec in recordings.values() for p in _lane_change_profiles(rec)]
    assert len(profiles) >= 15, len(profiles)
    peaks = np.array([np.abs(p).max() for p in profiles])
    durations = np.array([len(p) / 25.0 for p in profiles])
    assert 0.8 <= np.median(peaks) <= 1.4 and peaks.min() >= 0.4 and peaks.max() <= 2.0, peaks
    assert 3.0 <= np.median(durations) <= 7.5 and durations.min() >= 2.0, durations
    assert peaks.std() >= 0.1, "every driver changes lanes alike"
    for p in profiles:
        speed = np.abs(p)
        where = np.argmax(speed) / (len(p) - 1)
        assert 0.3 <= where <= 0.7, where  # the peak half-way
        assert (speed >= 0.9 * speed.max()).mean() <= 0.4  # a constant-speed slide sits at its peak
        half = len(p) // 2  # accelerating sideways, then decelerating: d|vy|/dt changes sign once
        assert speed[half // 2] < speed[half] > speed[half + (len(p) - half) // 2]
        assert np.all(np.sign(p) == np.sign(p[half]))  # one direction throughout


def test_every_driver_is_its_own() -> None:
    """Each vehicle's driver is drawn from its class's distributions: parameters spread within a class,
    trucks slower to change lanes and less eager to overtake, and each vType carries its own values."""
    demand = synth.generate_demand(synth.recording_plan(7))
    truck = demand.truck
    assert 50 < (~truck).sum() and 20 < truck.sum()
    for name in ("speed", "tau", "accel", "decel", "speed_gain", "keep_right", "cooperative", "assertive",
                 "lane_change_time", "reaction"):  # fmt: skip
        values = getattr(demand, name)[~truck]
        distinct = 10 if name == "reaction" else 0.9 * len(values)  # reaction: whole 0.04 s steps
        assert len(np.unique(values)) >= distinct, name  # no shared parameter set
    assert np.median(demand.speed_gain[truck]) < 0.5 * np.median(demand.speed_gain[~truck])
    assert np.median(demand.lane_change_time[truck]) > np.median(demand.lane_change_time[~truck])
    xml = synth.traffic.driver_vtype(demand, 0)  # what SUMO is given: the driver's own values
    assert f'tau="{demand.tau[0]:.3f}"' in xml and f'actionStepLength="{demand.reaction[0]:.2f}"' in xml
    assert f'maxSpeedLat="{3.75 / demand.lane_change_time[0]:.4f}"' in xml


def test_drivers_return_right_and_trucks_rarely_overtake(recordings: dict[int, Recording]) -> None:
    """German keep-right: about as many complete lane changes go right as left (drivers return once
    they have passed); trucks change lanes far less often than cars."""
    right = left = 0
    changes = {"Car": 0, "Truck": 0}
    for rec in recordings.values():
        t = _with_meta(rec)
        same = t["id"].to_numpy()[1:] == t["id"].to_numpy()[:-1]
        lane = t["laneId"].to_numpy()
        switch = np.flatnonzero(same & (lane[1:] != lane[:-1])) + 1
        d = t["drivingDirection"].to_numpy()[switch]
        # Direction 1 (upper) has its rightmost lane at the smallest laneId, direction 2 at the largest.
        towards_right = np.where(d == 1, lane[switch] < lane[switch - 1], lane[switch] > lane[switch - 1])
        right += int(towards_right.sum())
        left += int((~towards_right).sum())
        for cls in changes:
            changes[cls] += int((t["class"].to_numpy()[switch] == cls).sum())
    assert right + left >= 20 and 0.3 <= right / (right + left) <= 0.7, (right, left)
    per_vehicle = {
        cls: changes[cls] / sum(int((r.tracks_meta["class"] == cls).sum()) for r in recordings.values())
        for cls in changes
    }
    assert per_vehicle["Truck"] < 0.5 * per_vehicle["Car"], per_vehicle


def test_human_lane_changes_keeps_start_end_and_timing() -> None:
    """A constant-speed slide becomes a minimum-jerk S with the same start, end, duration and midpoint;
    a second track in the same arrays is left alone; a slide there and back again is two S-curves."""
    slide = np.r_[np.zeros(10), np.linspace(0.0, 3.75, 101)[1:], np.full(10, 3.75)]  # 100 frames moving
    still = np.full(30, 7.0)
    back = np.r_[slide, slide[::-1][1:]]  # right away back: the second slide starts where the first ends
    y = np.r_[slide, still, back]
    out = human_lane_changes(y, np.array([0, len(slide), len(slide) + len(still)]))
    moved = out[: len(slide)]
    assert np.array_equal(out[len(slide) : len(slide) + len(still)], still)
    there_and_back = out[len(slide) + len(still) :]
    np.testing.assert_allclose(there_and_back[: len(slide)], moved)
    np.testing.assert_allclose(there_and_back[len(slide) - 1 :], moved[::-1], atol=1e-12)
    assert np.array_equal(moved[:10], slide[:10]) and np.array_equal(moved[109:], slide[109:])
    assert moved[59] == pytest.approx(slide[59]) == 3.75 / 2  # half-way when the slide was
    speed = np.diff(moved) * 25.0
    assert np.all(speed >= 0)
    assert speed.max() == pytest.approx(1.875 * 3.75 / 4.0, rel=1e-3)  # mean 3.75 m in 4 s
    assert speed[9] < 0.01 and speed[108] < 0.01  # starts and ends without a jump in lateral speed


# --------------------------------------------------------------------------- determinism


def test_same_seed_same_bytes_other_seed_other_traffic(data_dir: Path, tmp_path: Path) -> None:
    a = synth.synthesize_recording(2, tmp_path / "a", duration=30.0)
    b = synth.synthesize_recording(2, tmp_path / "b", duration=30.0)
    c = synth.synthesize_recording(2, tmp_path / "c", duration=30.0, seed=12345)
    for kind in ("recordingMeta", "tracksMeta", "tracks"):
        assert a[kind].read_bytes() == b[kind].read_bytes()
    assert a["tracks"].read_bytes() != c["tracks"].read_bytes()
    png = [tmp_path / run / "02_highway.png" for run in ("a", "b")]
    assert png[0].read_bytes() == png[1].read_bytes()


# --------------------------------------------------------------------------- full length (slow)


@pytest.mark.slow
@pytest.mark.parametrize("rid", [7, 9])
def test_full_length_recording(tmp_path: Path, rid: int) -> None:
    start = time.perf_counter()
    synth.synthesize_recording(rid, tmp_path, duration=synth.DEFAULT_DURATION)
    assert time.perf_counter() - start < 180.0
    rec = load_recording(tmp_path, rid)
    dense = synth.is_dense(rid)
    assert (2000 if dense else 900) <= rec.meta.num_vehicles <= 3000
    _check_ranges(rec, dense)
