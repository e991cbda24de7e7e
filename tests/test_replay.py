"""The replay engine: centimetre fidelity, one libsumo per process, restarts, jumps, and `hdsumo replay`."""

from __future__ import annotations

import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from hdsumo.datatypes.scenario import ScenarioError, load_scenario
from hdsumo.sim.replay import Replay
from hdsumo.sim.simulation import SumoError, SumoSimulation
from helpers import BAD_SCENARIOS


def test_replay_matches_the_recording_every_frame(nets: Path, tmp_path: Path) -> None:
    scenario = load_scenario("track_07", nets)
    log = tmp_path / "sumo.log"
    replay = Replay(scenario, sumo_args=["--log", str(log)])
    replay.start(1)
    worst_pos = worst_speed = 0.0
    checked = 0
    try:
        while replay.frame < scenario.num_frames:
            replay.step()
            got, want = replay.read_states(), replay.recorded_states()
            np.testing.assert_array_equal(got.ids, want.ids)
            if len(got.ids):
                worst_pos = max(worst_pos, float(np.hypot(got.x - want.x, got.y - want.y).max()))
                worst_speed = max(worst_speed, float(np.abs(got.speed - want.speed).max()))
                np.testing.assert_array_equal(got.lane[want.lane >= 0], want.lane[want.lane >= 0])
                checked += len(got.ids)
        stats = replay.stats
    finally:
        replay.close()
    assert checked == len(scenario.trajectories)
    assert worst_pos < 0.01 and worst_speed < 0.05
    assert stats.collisions == [] and stats.teleports == 0
    text = log.read_text()
    assert "Error" not in text and "Warning" not in text, text[:2000]


def test_one_libsumo_per_process_and_restart(nets: Path) -> None:
    scenario = load_scenario("track_07", nets)
    first = Replay(scenario)
    first.start(1)
    try:
        with pytest.raises(SumoError, match="already running"):  # libsumo asked for: it is taken
            SumoSimulation(["-n", str(scenario.net_file)], backend="libsumo").start()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # said once per process (tests/test_interfaces.py)
            beside = SumoSimulation(["-n", str(scenario.net_file)]).start()  # unasked: over TraCI
        try:
            assert beside.backend == "traci" and beside.time == first.sim.time == 0.0
        finally:
            beside.close()
    finally:
        first.close()
    for _ in range(2):  # restart in the same process
        with Replay(scenario) as again:
            again.step()
            assert again.frame == 1


def test_start_in_the_middle_inserts_vehicles_in_place(nets: Path) -> None:
    scenario = load_scenario("track_07", nets)
    middle = scenario.num_frames // 2
    with Replay(scenario) as replay:
        replay.start(middle)
        replay.step()
        got, want = replay.read_states(), replay.recorded_states()
        assert replay.frame == middle and len(got.ids) > 5
        np.testing.assert_allclose(np.c_[got.x, got.y], np.c_[want.x, want.y], atol=0.01)
        replay.jump(10, directions=(2,), exclude=[int(want.ids[0])])
        replay.step()
        got = replay.read_states()
        assert replay.frame == 10 and int(want.ids[0]) not in got.ids.tolist()
        np.testing.assert_array_equal(got.ids, replay.recorded_states().ids)


def test_driven_vehicle_goes_where_it_is_placed_and_leaves_at_a_jump(nets: Path) -> None:
    scenario = load_scenario("track_07", nets)
    road = scenario.road(2)
    x, y, angle = road.pose_to_sumo(float(np.median(scenario.trajectories["x"])), 1.0, 0.05, 4.5)
    with Replay(scenario, directions=(2,)) as replay:
        replay.start(10)
        replay.add_driven("ego", 2, 4.5, 1.8, 30.0)
        replay.place_driven("ego", 2, 0, x, y, angle, 30.0)
        replay.step()
        vehicle = replay.sim.api.vehicle
        assert vehicle.getPosition("ego") == pytest.approx((x, y), abs=1e-3)
        assert vehicle.getAngle("ego") == pytest.approx(angle, abs=1e-3)
        assert vehicle.getSpeed("ego") == pytest.approx(30.0)
        assert (vehicle.getLength("ego"), vehicle.getWidth("ego")) == pytest.approx((4.5, 1.8))
        replay.jump(20)
        replay.step()
        assert "ego" not in vehicle.getIDList()
        replay.add_driven("ego", 2, 4.5, 1.8, 30.0)  # the id is free again
        replay.remove_driven("ego")
        replay.step()
        assert "ego" not in vehicle.getIDList()


def test_missing_or_corrupt_scenario(nets: Path, tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="hdsumo convert"):
        load_scenario("track_33", nets)
    broken = tmp_path / "track_07"
    broken.mkdir()
    (broken / "scenario.json").write_text("{not json")
    with pytest.raises(ScenarioError, match="corrupt"):
        load_scenario(broken)


@pytest.mark.parametrize(("corrupt", "file", "pattern"), [c[1:] for c in BAD_SCENARIOS],
                         ids=[c[0] for c in BAD_SCENARIOS])  # fmt: skip
def test_scenario_that_disagrees_with_itself(nets: Path, tmp_path: Path, corrupt, file: str, pattern: str):
    folder = tmp_path / "track_07"
    shutil.copytree(nets / "track_07", folder)
    corrupt(folder)
    with pytest.raises(ScenarioError, match=pattern) as info:
        load_scenario(folder)
    assert str(folder / file) in str(info.value)


def test_cli_replay(nets: Path, tmp_path: Path) -> None:
    fcd = tmp_path / "fcd.xml"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "hdsumo",
            "replay",
            "track_07",
            "--scenario-root",
            str(nets),
            "--begin",
            "2",
            "--end",
            "6",
            "--fcd-output",
            str(fcd),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert "real time" in proc.stdout and "101 frames" in proc.stdout
    assert "<vehicle" in fcd.read_text()
    proc = subprocess.run(
        [sys.executable, "-m", "hdsumo", "replay", "track_44", "--scenario-root", str(nets)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2 and "no such scenario" in proc.stderr


def test_released_vehicle_drives_on_and_leaves_normally(nets: Path) -> None:
    scenario = load_scenario("track_07", nets)
    with Replay(scenario) as replay:
        replay.start(scenario.num_frames // 3)
        replay.step()
        states = replay.read_states()
        on_lane = states.lane >= 0
        vid = int(states.ids[on_lane][np.argmax(states.x[on_lane])])  # any vehicle on a lane will do
        k = list(states.ids).index(vid)
        replay.release(vid, desired_speed=float(states.speed[k]))
        previous = (states.x[k], states.y[k], states.speed[k])
        frames = 0
        while frames < 10_000:
            replay.step()
            frames += 1
            if vid not in replay.released:
                break
            now = replay.read_states(released_only=True)
            x, y, v = now.x[0], now.y[0], now.speed[0]
            # no jump: it moves by its speed times the step, and keeps its lateral position
            assert abs(np.hypot(x - previous[0], y - previous[1]) - v * scenario.step_length) < 0.05
            assert abs(y - previous[1]) < 1e-6 and abs(v - previous[2]) < 9.0 * scenario.step_length + 1e-9
            previous = (x, y, v)
        assert vid not in replay.released and frames > 10  # it drove to the end of its edge and arrived
        assert str(vid) not in replay.sim.api.vehicle.getIDList()
        assert replay.stats.teleports == 0


def test_traci_backend_replays_the_same(nets: Path) -> None:
    """sumo-gui's backend (traci over a socket), with headless sumo here: same placement and reads."""
    scenario = load_scenario("track_07", nets)
    with Replay(scenario, backend="traci") as replay:
        for _ in range(50):
            replay.step()
        got, want = replay.read_states(), replay.recorded_states()
    assert len(want.ids) > 5
    np.testing.assert_array_equal(got.ids, want.ids)
    assert np.hypot(got.x - want.x, got.y - want.y).max() < 0.01
    assert np.abs(got.speed - want.speed).max() < 0.05
