"""The road-frame log (hdsumo.datatypes.road_log) of a real converted scenario: bit for bit what each reader
computed from SUMO's frame on its own before it existed, and the point-mass inverse that reads actions off it.
"""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from hdsumo.converters.scenario import MIN_HEADING_SPEED
from hdsumo.datatypes.dynamics import integrate, inverse
from hdsumo.datatypes.geometry import bumper_to_centre, half_extents, speed_components
from hdsumo.datatypes.road_log import OTHERS_COLUMNS, Others
from hdsumo.datatypes.scenario import TRAJECTORY_FILE, load_scenario
from hdsumo.env.observation import ObservationConfig, observe

TRAJECTORY_COLUMNS = [
    "frame", "id", "time", "x", "y", "angle", "speed", "lane", "lane_pos", "direction", "class", "length",
    "width",
]  # fmt: skip


def test_the_log_is_each_readers_own_conversion(nets: Path) -> None:
    sc = load_scenario("track_07", nets)
    log = sc.road_log
    assert sc.road_log is log  # computed once per scenario
    traj = sc.trajectories
    assert len(log) == len(traj) and log.table.shape == (len(traj), len(OTHERS_COLUMNS))
    np.testing.assert_array_equal(log.ids, traj["id"].to_numpy())
    col = {c: traj[c].to_numpy() for c in ("x", "y", "angle", "speed", "length", "width", "direction")}
    np.testing.assert_array_equal(log.length, col["length"])
    np.testing.assert_array_equal(log.width, col["width"])
    for d in (1, 2):
        on = col["direction"] == d
        road = sc.road(d)
        # the environment's and the expert pairs' conversion: a carriageway's rows at once
        s, dd, psi = road.to_road(col["x"][on], col["y"][on], col["angle"][on], col["length"][on])
        v_lon, v_lat = speed_components(np.asarray(col["speed"][on], dtype=float), psi)
        mine = log.take(on)
        for got, want in zip(
            (mine.s, mine.d, mine.psi, mine.v_lon, mine.v_lat), (s, dd, psi, v_lon, v_lat), strict=True
        ):
            np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(
            np.stack([mine.reach_s, mine.reach_d]), half_extents(psi, col["length"][on], col["width"][on])
        )
        # the Human baseline's (first and last row of a vehicle) and the env's ego at reset: one row at a time
        for row in np.flatnonzero(on)[:: max(1, on.sum() // 300)]:
            one = road.to_road(col["x"][row], col["y"][row], col["angle"][row], col["length"][row])
            assert (log.s[row], log.d[row], log.psi[row]) == tuple(one)
            assert (log.v_lon[row], log.v_lat[row]) == speed_components(float(col["speed"][row]), one[2])
    # the stretch view's box centres (SUMO frame): the inline formula it had
    heading = np.radians(90.0 - col["angle"])
    u, v, h = bumper_to_centre(col["x"], col["y"], col["angle"], col["length"])
    np.testing.assert_array_equal(u, col["x"] - np.cos(heading) * col["length"] / 2)
    np.testing.assert_array_equal(v, col["y"] - np.sin(heading) * col["length"] / 2)
    np.testing.assert_array_equal(h, heading)


def test_the_log_gives_back_the_recorded_box_centres(nets: Path) -> None:
    sc = load_scenario("track_07", nets)
    log, traj = sc.road_log, sc.trajectories
    for d in (1, 2):
        on = traj["direction"].to_numpy() == d
        x, y, angle = sc.road(d).to_sumo(log.s[on], log.d[on], log.psi[on], log.length[on])
        np.testing.assert_allclose(x, traj["x"].to_numpy()[on], atol=1e-9)
        np.testing.assert_allclose(y, traj["y"].to_numpy()[on], atol=1e-9)
        assert np.all(log.d[on] > -1.0) and np.all(log.d[on] < sc.road(d).width + 1.0)
    moving = traj["speed"].to_numpy() >= MIN_HEADING_SPEED
    np.testing.assert_allclose(np.hypot(log.v_lon, log.v_lat)[moving], traj["speed"].to_numpy()[moving])
    assert np.all(log.v_lon[moving] > 0)  # travel is +s on both carriageways


def test_the_converter_writes_only_the_columns_someone_reads(nets: Path) -> None:
    assert pq.read_schema(nets / "track_07" / TRAJECTORY_FILE).names == TRAJECTORY_COLUMNS


def test_a_scenario_folder_of_0_2_with_its_unread_columns_still_loads(nets: Path, tmp_path: Path) -> None:
    old = tmp_path / "track_07"
    shutil.copytree(nets / "track_07", old)
    table = pq.read_table(old / TRAJECTORY_FILE)
    unread = ("lat_speed", "acc_lon", "acc_lat", "edge", "lane_id")  # what 0.2 wrote and nothing read
    for name in unread:
        table = table.append_column(name, pa.array(np.zeros(len(table))))
    pq.write_table(table, old / TRAJECTORY_FILE)
    got, want = load_scenario(old), load_scenario("track_07", nets)
    assert set(unread) <= set(got.trajectories.columns)
    np.testing.assert_array_equal(got.road_log.table, want.road_log.table)


def test_inverse_undoes_integrate() -> None:
    dt = 0.04
    for v_lon, v_lat, a_lon, a_lat in [(30.0, 0.2, 1.5, -0.3), (12.0, -0.5, -4.0, 1.0), (0.5, 0.0, 0.0, 0.0)]:
        _, _, v_lon1, v_lat1 = integrate(100.0, 5.0, v_lon, v_lat, a_lon, a_lat, dt)
        assert inverse(v_lon, v_lat, v_lon1, v_lat1, dt) == pytest.approx((a_lon, a_lat), abs=1e-12)
    # a braking ego held at 0: the inverse is the deceleration that stopped it, not the commanded one
    _, _, v_lon1, _ = integrate(0.0, 0.0, 0.1, 0.0, -4.0, 0.0, dt)
    assert v_lon1 == 0.0 and inverse(0.1, 0.0, v_lon1, 0.0, dt) == pytest.approx((-2.5, 0.0))
    # vectorised: arrays of one shape
    a = inverse(np.array([10.0, 20.0]), np.zeros(2), np.array([10.4, 19.6]), np.array([0.04, -0.04]), 0.2)
    np.testing.assert_allclose(np.stack(a), [[2.0, -2.0], [0.2, -0.2]])


def test_the_logs_actions_drive_the_point_mass_along_the_log(nets: Path) -> None:
    """The mean accelerations read off the log by :func:`inverse`, held by :func:`integrate` frame by
    frame, take each recorded vehicle from one logged velocity to the next (the expert pairs' actions)."""
    sc = load_scenario("track_07", nets)
    log, dt, k = sc.road_log, sc.step_length, 5
    for rows in list(sc.trajectories.groupby("id", sort=True).indices.values())[:20]:
        for i in range(0, len(rows) - k, k):
            r0, r1 = rows[i], rows[i + k]
            a = inverse(log.v_lon[r0], log.v_lat[r0], log.v_lon[r1], log.v_lat[r1], k * dt)
            state = (log.s[r0], log.d[r0], log.v_lon[r0], log.v_lat[r0])
            for _ in range(k):
                state = integrate(*state, *a, dt)
            assert state[2:] == pytest.approx((log.v_lon[r1], log.v_lat[r1]), abs=1e-9)


def test_snapshot_of_0_2_warns_and_is_others(nets: Path) -> None:
    import hdsumo.env.observation as observation

    sc = load_scenario("track_07", nets)
    rows = sc.frame_slice(100)
    frame = sc.road_log.take(rows)
    mine = frame.take(sc.trajectories["direction"].to_numpy()[rows] == 2)
    with pytest.warns(
        DeprecationWarning, match=r"observation\.Snapshot is deprecated, use .*road_log\.Others"
    ):
        snapshot = observation.Snapshot
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        old = snapshot(mine.ids, mine.s, mine.d, mine.v_lon, mine.v_lat, mine.length, mine.width)
    assert isinstance(old, Others)
    cfg, road, egos = ObservationConfig(), sc.road(2), np.arange(len(mine))
    np.testing.assert_array_equal(observe(old, egos, road, cfg), observe(mine, egos, road, cfg))
