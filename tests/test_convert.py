"""`hdsumo convert`: network geometry, lane mapping, moveToXY placement, .sumocfg, and the CLI contract."""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import sumolib

from conftest import first_recording_with
from hdsumo.converters.highd import HighDFormatError, generator_file, load_recording
from hdsumo.converters.scenario import convert_recording
from hdsumo.data.builtin import ensure_scenarios
from hdsumo.data.synth import SYNTH_FORMAT_VERSION
from hdsumo.datatypes.scenario import SCENARIO_FILE, TRAJECTORY_FILE, ScenarioError, edge_id, load_scenario
from hdsumo.sim.simulation import SumoSimulation, run_sumo_tool
from hdsumo.sim.sumo_setup import SUMO_OPTIONS
from helpers import highd_lane_ids


@pytest.fixture(scope="module")
def scenarios(highd_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[int, Path]:
    out = tmp_path_factory.mktemp("nets")
    return {
        rid: convert_recording(load_recording(highd_dir, rid), out)[0]
        for rid in sorted({7, first_recording_with(2)})
    }


def _net(folder: Path) -> sumolib.net.Net:
    return sumolib.net.readNet(str(folder / f"{folder.name}.net.xml"))


@pytest.mark.parametrize("lanes", [3, 2])
def test_lane_centres_on_marking_midpoints(scenarios, highd_dir: Path, lanes: int) -> None:
    rid = 7 if lanes == 3 else first_recording_with(2)
    rec = load_recording(highd_dir, rid)
    net = _net(scenarios[rid])
    for direction in (1, 2):
        markings = rec.meta.markings(direction)
        mids = -(markings[:-1] + markings[1:]) / 2  # SUMO y of each band's middle, top of the image first
        widths = np.diff(markings)
        edge = net.getEdge(f"dir{direction}")
        assert edge.getLaneNumber() == lanes
        for lane in edge.getLanes():
            shape = np.array(lane.getShape())
            # SUMO index 0 is the rightmost lane: the top band for direction 1, the bottom one for 2.
            band = lane.getIndex() if direction == 1 else lanes - 1 - lane.getIndex()
            assert np.abs(shape[:, 1] - mids[band]).max() < 0.01
            assert abs(lane.getWidth() - widths[band]) < 0.01
            heading = shape[-1, 0] - shape[0, 0]
            assert (heading > 0) == (direction == 2)


def test_trajectory_lanes_match_highd_lane_ids(scenarios, highd_dir: Path) -> None:
    for rid, folder in scenarios.items():
        traj = pd.read_parquet(folder / TRAJECTORY_FILE)
        traj["lane_id"] = highd_lane_ids(highd_dir, rid, traj)  # highD's own, from its tracks.csv
        net = _net(folder)
        on_lane = traj[traj["lane"] >= 0]
        assert len(on_lane) > 0.99 * len(traj)
        for (direction, lane), rows in on_lane.groupby(["direction", "lane"], observed=True):
            edge = edge_id(int(direction))
            sumo_lane = net.getEdge(edge).getLane(int(lane))
            centre_y = sumo_lane.getShape()[0][1]
            # the recorded box centre (front bumper minus half a length) lies on that lane
            heading = np.radians(90 - rows["angle"].to_numpy())
            cy = rows["y"].to_numpy() - np.sin(heading) * rows["length"].to_numpy() / 2
            assert np.all(np.abs(cy - centre_y) <= sumo_lane.getWidth() / 2 + 1e-6), (edge, lane)
        # one highD laneId per SUMO lane of each edge
        pairs = on_lane.groupby(["direction", "lane"], observed=True)["lane_id"].nunique()
        assert (pairs == 1).all()


def test_move_to_xy_reads_back_within_a_centimetre(scenarios) -> None:
    folder = scenarios[7]
    traj = pd.read_parquet(folder / TRAJECTORY_FILE)
    rows = traj[traj["lane"] >= 0].sample(n=60, random_state=0)
    args = ["-n", str(folder / "track_07.net.xml"), "--step-length", "0.04", "--no-step-log", "true"]
    with SumoSimulation(args) as sim:
        api = sim.api
        for d in (1, 2):
            api.route.add(f"r{d}", [f"dir{d}"])
        for i, r in enumerate(rows.itertuples()):
            vid = f"v{i}"
            api.vehicle.add(vid, f"r{r.direction}", typeID="DEFAULT_VEHTYPE", departSpeed="0")
            api.vehicle.setLength(vid, r.length)
            api.vehicle.setWidth(vid, r.width)
            api.vehicle.moveToXY(vid, edge_id(r.direction), int(r.lane), r.x, r.y, r.angle, keepRoute=2)
        sim.step()
        for i, r in enumerate(rows.itertuples()):
            vid = f"v{i}"
            x, y = api.vehicle.getPosition(vid)
            assert np.hypot(x - r.x, y - r.y) < 0.01, (r, x, y)
            assert api.vehicle.getRoadID(vid) == edge_id(r.direction)
            assert api.vehicle.getLaneIndex(vid) == r.lane
            assert abs((api.vehicle.getAngle(vid) - r.angle + 180) % 360 - 180) < 0.01


def test_sumocfg_runs_headless(scenarios) -> None:
    folder = scenarios[7]
    cfg = (folder / "track_07.sumocfg").read_text()
    for option in ('step-length value="0.04"', 'collision.action value="warn"',
                   'collision.mingap-factor value="0"', 'time-to-teleport value="-1"'):  # fmt: skip
        assert option in cfg
    # The replay's options, one set: sumo -c runs what the replay runs.
    assert all(f'<{k} value="{v}"/>' in cfg for k, v in SUMO_OPTIONS.items())
    assert 'collision.check-junctions value="true"' in cfg
    proc = run_sumo_tool(
        "sumo", ["-c", str(folder / "track_07.sumocfg"), "--duration-log.statistics", "true"]
    )
    assert "Error" not in proc.stderr
    info = json.loads((folder / SCENARIO_FILE).read_text())
    inserted = [line for line in proc.stdout.splitlines() if "Inserted:" in line]
    assert inserted and int(inserted[0].split("Inserted:")[1].split()[0]) == info["num_vehicles"]


def test_routes_carry_each_vehicle(scenarios, highd_dir: Path) -> None:
    folder = scenarios[7]
    rec = load_recording(highd_dir, 7)
    vehicles = {v.id: v for v in sumolib.xml.parse(str(folder / "track_07.rou.xml"), "vehicle")}
    vtypes = {t.id: t for t in sumolib.xml.parse(str(folder / "track_07.rou.xml"), "vType")}
    assert {"Car", "Truck"} <= set(vtypes)
    assert len(vehicles) == len(rec.tracks_meta)
    first = rec.tracks.groupby("id").first()
    for row in rec.tracks_meta.itertuples():
        veh = vehicles[str(row.id)]
        vt = vtypes[veh.type]
        assert float(vt.length) == pytest.approx(row.width, abs=0.01)
        assert float(vt.width) == pytest.approx(row.height, abs=0.01)
        assert float(veh.depart) == pytest.approx((row.initialFrame - 1) / 25, abs=1e-6)
        speed = np.hypot(first.at[row.id, "xVelocity"], first.at[row.id, "yVelocity"])
        assert float(veh.departSpeed) == pytest.approx(speed, abs=0.01)


def test_scenario_json(scenarios) -> None:
    info = json.loads((scenarios[7] / SCENARIO_FILE).read_text())
    assert info["recording_id"] == 7 and info["frame_rate"] == 25 and info["step_length"] == 0.04
    assert info["lanes"]["dir1"]["num_lanes"] == 3 and info["lanes"]["dir2"]["num_lanes"] == 3
    assert info["hdsumo_version"]
    assert Path(info["source"]["tracks"]).name == "07_tracks.csv"
    assert info["generator"]["generator"] == "hdsumo.data.synth" and info["generator"]["recording_id"] == 7


@pytest.mark.parametrize("suffix", [".rou.xml", ".sumocfg", ".net.xml", ".parquet"])
def test_every_file_a_scenario_names_must_be_there(scenarios, tmp_path: Path, suffix: str) -> None:
    folder = tmp_path / "track_07"
    shutil.copytree(scenarios[7], folder)
    assert load_scenario(folder).num_frames > 0
    (missing,) = folder.glob(f"*{suffix}")
    missing.unlink()
    with pytest.raises(ScenarioError, match="file missing") as info:
        load_scenario(folder)
    assert str(missing) in str(info.value)


def test_scenario_folders_follow_the_umask(highd_dir: Path, tmp_path: Path) -> None:
    recording = load_recording(highd_dir, 7)
    for umask in (0o022, 0o027):
        old = os.umask(umask)
        try:
            root = tmp_path / f"umask{umask:o}"
            (root / "plain").mkdir(parents=True)  # what any other folder gets
            folder, _ = convert_recording(recording, root)
        finally:
            os.umask(old)
        assert folder.stat().st_mode & 0o777 == (root / "plain").stat().st_mode & 0o777 == 0o777 & ~umask


def test_generator_records_are_plain_data_or_refused(recording_copy, tmp_path: Path) -> None:
    folder, _ = recording_copy()  # the three CSV files only, as real highD files come
    companion = generator_file(folder, 7)
    recording = load_recording(folder, 7)
    assert recording.generator is None
    folder_out, _ = convert_recording(recording, tmp_path / "nets")
    info = json.loads((folder_out / SCENARIO_FILE).read_text())
    assert info["generator"] is None
    for text, problem in (("[1, 2]", "JSON object"), ('{"seed": {"nested": 1}}', "JSON object"),
                          ("{not json", "not JSON")):  # fmt: skip
        companion.write_text(text)
        with pytest.raises(HighDFormatError, match=f"07_generator.json: .*{problem}"):
            load_recording(folder, 7)


def _hdsumo(*args: str, cwd: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "hdsumo", *args], cwd=cwd, capture_output=True, text=True,
        env={**os.environ, **(env or {})}, check=False,
    )  # fmt: skip


def test_cli_convert_is_idempotent_and_forceable(highd_dir: Path, tmp_path: Path) -> None:
    first = _hdsumo("convert", "track_07", "--highd-dir", str(highd_dir), cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    folder = tmp_path / "sumo_nets" / "track_07"
    net = (folder / "track_07.net.xml").read_bytes()
    stamp = (folder / TRAJECTORY_FILE).stat().st_mtime_ns
    again = _hdsumo("convert", "7", "--highd-dir", str(highd_dir), cwd=tmp_path)
    assert again.returncode == 0 and "exists, kept" in again.stderr
    assert (folder / TRAJECTORY_FILE).stat().st_mtime_ns == stamp
    forced = _hdsumo("convert", "07", "--highd-dir", str(highd_dir), "--force", cwd=tmp_path)
    assert forced.returncode == 0, forced.stderr
    assert (folder / "track_07.net.xml").read_bytes() == net
    assert sorted(p.name for p in (tmp_path / "sumo_nets").iterdir()) == ["track_07"]


def test_cli_bad_recording_writes_nothing(recording_copy, tmp_path: Path) -> None:
    folder, files = recording_copy()
    text = files["tracks"].read_text().splitlines()
    text[7] = text[7].replace(",", ",oops,", 1)  # a ragged row with a non-number
    files["tracks"].write_text("\n".join(text) + "\n")
    out = tmp_path / "nets"
    proc = _hdsumo("convert", "7", "--highd-dir", str(folder), "--scenario-root", str(out), cwd=tmp_path)
    assert proc.returncode == 2
    assert "07_tracks.csv" in proc.stderr and "Traceback" not in proc.stderr
    assert not out.exists() or not any(out.iterdir())


def test_cli_unknown_recording(highd_dir: Path, tmp_path: Path) -> None:
    proc = _hdsumo(
        "convert",
        "track_42",
        "--highd-dir",
        str(highd_dir),
        "--scenario-root",
        str(tmp_path / "o"),
        cwd=tmp_path,
    )
    assert proc.returncode == 2 and "42_recordingMeta.csv" in proc.stderr and "file missing" in proc.stderr
    proc = _hdsumo("convert", "seven", cwd=tmp_path)
    assert proc.returncode == 2 and "not a recording id" in proc.stderr


def test_cli_built_in_default(tmp_path: Path) -> None:
    proc = _hdsumo("convert", "track_07", "--scenario-root", str(tmp_path / "nets"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "built-in recording 07" in proc.stderr
    assert (tmp_path / "nets" / "track_07" / TRAJECTORY_FILE).is_file()


def test_scenarios_of_older_built_in_recordings_are_converted_again(tmp_path: Path, capsys) -> None:
    """A scenario converted from another generator version of the built-in recordings (hdsumo upgraded
    since) is converted again from today's, saying so; one of real highD data is left alone."""
    root = tmp_path / "nets"
    (first,) = ensure_scenarios([7], root=root)
    info_file = root / "track_07" / SCENARIO_FILE
    info = json.loads(info_file.read_text())
    assert info["generator"]["version"] == SYNTH_FORMAT_VERSION
    older = {**info, "generator": {**info["generator"], "version": SYNTH_FORMAT_VERSION - 1}}
    info_file.write_text(json.dumps(older))
    ensure_scenarios([7], root=root)
    assert f"version {SYNTH_FORMAT_VERSION - 1} of the built-in recordings" in capsys.readouterr().err
    assert json.loads(info_file.read_text())["generator"]["version"] == SYNTH_FORMAT_VERSION
    # before version 3 the record was missing: the source's cache folder names the version
    current = f"synth-v{SYNTH_FORMAT_VERSION}-"
    renamed = {k: v.replace(current, "synth-v2-") for k, v in info["source"].items()}
    legacy = {**info, "generator": None, "source": renamed}
    info_file.write_text(json.dumps(legacy))
    kept = _hdsumo("convert", "7", "--scenario-root", str(root), cwd=tmp_path)  # explicit: kept, said so
    said = kept.stdout + kept.stderr
    assert kept.returncode == 0 and "from version 2 of the built-in recordings, kept" in said
    assert json.loads(info_file.read_text())["generator"] is None
    ensure_scenarios([7], root=root)
    assert "version 2 of the built-in recordings" in capsys.readouterr().err
    real = {
        **info,
        "generator": None,
        "source": {k: f"/data/highD/{Path(v).name}" for k, v in info["source"].items()},
    }
    info_file.write_text(json.dumps(real))
    ensure_scenarios([7], root=root)
    assert capsys.readouterr().err == "" and json.loads(info_file.read_text()) == real


def test_scenarios_prepared_on_two_workers_equal_those_prepared_in_turn(tmp_path: Path, monkeypatch) -> None:
    """The experiment's scenario stage generates and converts recordings on its workers: the same files
    as one after the other (a dense and a free-flowing built-in recording, each generated twice)."""
    monkeypatch.setenv("HDSUMO_CACHE_DIR", str(tmp_path / "cache-pool"))
    pooled = ensure_scenarios([3, 7], root=tmp_path / "pool", workers=2)
    monkeypatch.setenv("HDSUMO_CACHE_DIR", str(tmp_path / "cache-serial"))
    serial = ensure_scenarios([3, 7], root=tmp_path / "serial")
    assert [s.folder.name for s in pooled] == [s.folder.name for s in serial] == ["track_03", "track_07"]
    for rid in (3, 7):
        a, b = (tmp_path / k / f"track_{rid:02d}" for k in ("pool", "serial"))
        files = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file())
        assert files == sorted(p.relative_to(b) for p in b.rglob("*") if p.is_file())
        for name in files:
            if name != Path(SCENARIO_FILE):  # names its source files, under each cache folder
                assert (a / name).read_bytes() == (b / name).read_bytes(), name
        for kind in ("tracks", "tracksMeta", "recordingMeta"):
            pool_csv = tmp_path / "cache-pool" / f"highd-synth-v{SYNTH_FORMAT_VERSION}-20s" / "data"
            serial_csv = tmp_path / "cache-serial" / f"highd-synth-v{SYNTH_FORMAT_VERSION}-20s" / "data"
            name = f"{rid:02d}_{kind}.csv"
            assert (pool_csv / name).read_bytes() == (serial_csv / name).read_bytes(), name


def test_rerun_after_kill_9_removes_its_stale_temporaries(highd_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "nets"
    out.mkdir()
    cmd = [
        sys.executable,
        "-m",
        "hdsumo",
        "convert",
        "7",
        "--highd-dir",
        str(highd_dir),
        "--scenario-root",
        str(out),
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while not any(p.is_dir() for p in out.glob(".track_07.*")) and proc.poll() is None:
        assert time.monotonic() < deadline
        time.sleep(0.005)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    stale = [p for p in out.glob(".track_07.*") if p.is_dir()]
    assert stale and not (out / "track_07").exists(), "convert finished before it could be killed"
    # Another recording's convert, alive and holding its lock, keeps its temporary folder.
    other = out / ".track_08.abc123"
    other.mkdir()
    with open(out / ".track_08.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        rerun = _hdsumo(
            "convert", "7", "--highd-dir", str(highd_dir), "--scenario-root", str(out), cwd=tmp_path
        )
    assert rerun.returncode == 0, rerun.stderr
    assert sorted(p.name for p in out.iterdir()) == [".track_08.abc123", ".track_08.lock", "track_07"]
    # Killed during a --force rewrite: a rerun that keeps the existing scenario cleans up too.
    (out / ".track_07.old.x1y2z3" / "track_07").mkdir(parents=True)
    kept = _hdsumo("convert", "7", "--highd-dir", str(highd_dir), "--scenario-root", str(out), cwd=tmp_path)
    assert kept.returncode == 0 and "exists, kept" in kept.stderr
    assert sorted(p.name for p in out.iterdir()) == [".track_08.abc123", ".track_08.lock", "track_07"]
