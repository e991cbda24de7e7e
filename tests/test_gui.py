"""Windows: sumo-gui replays that play by themselves, framed on the stretch, and end with the replay or the
window; the environments' `render_mode="human"`. Under Xvfb; skipped where it is not installed."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pytest

from hdsumo.datatypes.scenario import load_scenario
from hdsumo.sim.replay import Replay
from hdsumo.sim.sumo_setup import GUI_COLOURS


@pytest.fixture
def xvfb_display():
    """An X display of Xvfb's (skips where Xvfb is not installed: `apt-get install xvfb`)."""
    if shutil.which("Xvfb") is None:
        pytest.skip("Xvfb is not installed (apt-get install xvfb); the window checks need a display")
    proc = subprocess.Popen(["Xvfb", "-displayfd", "1", "-screen", "0", "1600x900x24", "-nolisten", "tcp"],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)  # fmt: skip
    try:
        display = proc.stdout.readline().strip()
        assert display, "Xvfb did not start"
        yield f":{display}"
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def test_human_mode_opens_a_window(nets, xvfb_display) -> None:
    code = (
        "import numpy as np, matplotlib.pyplot as plt\n"
        "from hdsumo.env import HighDEnv\n"
        f"env = HighDEnv(scenarios=('track_07',), scenario_root={str(nets)!r}, render_mode='human')\n"
        "env.reset(seed=0)\n"
        "for _ in range(3):\n"
        "    env.step(np.zeros(2, dtype=np.float32))\n"
        "fig = env.window.figure\n"
        "assert plt.fignum_exists(fig.number)\n"
        "shown = np.asarray(fig.canvas.buffer_rgba())[..., :3]\n"
        "assert abs(shown.shape[0] - 160) < 16 and abs(shown.shape[1] - 720) < 72, shown.shape\n"
        "assert (shown == (225, 35, 35)).all(axis=-1).sum() > 50  # the ego, on screen\n"
        "print(plt.get_backend())\n"
        "env.close()\n"
    )
    env = {**os.environ, "DISPLAY": xvfb_display, "MPLBACKEND": "TkAgg"}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "tk" in proc.stdout.lower()


def _near(img: np.ndarray, colour: str, tol: int = 40) -> np.ndarray:
    rgb = np.array([int(c) for c in colour.split(",")])
    return (np.abs(img[..., :3].astype(int) - rgb) <= tol).all(axis=-1)


def test_gui_frames_the_stretch_with_visible_vehicles(
    nets, xvfb_display, monkeypatch, tmp_path: Path
) -> None:
    monkeypatch.setenv("DISPLAY", xvfb_display)
    sc = load_scenario("track_07", nets)
    replay = Replay(sc, gui=True, backend="traci")
    shot = tmp_path / "shot.png"
    replay.start(250)
    try:
        for _ in range(25):
            replay.step()
        present = len(replay.present)
        replay.sim.api.gui.screenshot("View #0", str(shot))
        replay.step()  # sumo-gui writes the screenshot when it draws the next step
    finally:
        replay.close()
    img = imageio.imread(shot)
    asphalt = (img[..., :3].astype(int).sum(axis=-1) < 60) & ~_near(img, GUI_COLOURS["Car"])
    road_rows = np.nonzero(asphalt.mean(axis=1) > 0.5)[0]
    assert len(road_rows) > 10
    # framed on the recorded stretch: the road runs off both sides (the whole network would leave verges)
    assert asphalt[road_rows].any(axis=0)[[2, 3, -4, -3]].all()
    vehicles = _near(img, GUI_COLOURS["Car"]) | _near(img, GUI_COLOURS["Truck"])
    assert present >= 3 and vehicles.sum() >= 40 * present, (present, vehicles.sum())


def _hdsumo_replay(nets: Path, display: str, *args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "hdsumo", "replay", "track_07", "--scenario-root", str(nets), "--gui", *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env={**os.environ, "DISPLAY": display},
    )  # fmt: skip


def test_gui_replay_plays_at_its_speed_and_returns(nets, xvfb_display) -> None:
    proc = _hdsumo_replay(nets, xvfb_display, "--begin", "5", "--end", "7", "--speed", "2")
    stdout, stderr = proc.communicate(timeout=60)  # no dialog holds it at the end
    assert proc.returncode == 0, stderr
    wall = float(stdout.split(" s wall")[0].rsplit(" ", 1)[1])
    assert wall >= 2.0 / 2 - 0.05  # paced: 2 s of recording at twice real time, never faster


def _children(pid: int) -> list[int]:
    kids = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
    return [int(k) for k in kids]


def test_closing_the_gui_window_ends_the_replay(nets, xvfb_display, monkeypatch) -> None:
    monkeypatch.setenv("DISPLAY", xvfb_display)
    replay = Replay(load_scenario("track_07", nets), gui=True)
    replay.start(1)
    try:
        for _ in range(5):  # playing
            replay.step()
        (gui,) = [
            k for k in _children(os.getpid()) if Path(f"/proc/{k}/comm").read_text().strip() == "sumo-gui"
        ]
        os.kill(gui, signal.SIGTERM)  # what closing the window amounts to for the replay: sumo-gui goes away
        t0 = time.perf_counter()
        stats = replay.run(30 * 25, speed=1.0)
    finally:
        replay.close()
    assert stats.window_closed and stats.frames < 6 * 25 and time.perf_counter() - t0 < 10


def test_gui_without_a_display_says_so(nets) -> None:
    if not sys.platform.startswith("linux"):
        pytest.skip("a display is always there outside Linux")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = subprocess.run(
        [sys.executable, "-m", "hdsumo", "replay", "track_07", "--scenario-root", str(nets), "--gui"],
        capture_output=True, text=True, env=env, timeout=60,
    )  # fmt: skip
    assert proc.returncode == 2 and "needs a display" in proc.stderr


def test_evaluate_gui_watches_one_episode_and_returns(nets, xvfb_display, tmp_path: Path) -> None:
    from hdsumo.agents.bc import BCPolicy
    from hdsumo.agents.common import ActionSpec, Normaliser
    from hdsumo.env.observation import OBS_DIM

    identity = Normaliser(np.zeros(OBS_DIM, np.float32), np.ones(OBS_DIM, np.float32))
    config = {"obs_dim": OBS_DIM, "hidden": [8], "activation": "relu", "frames_per_action": 5}
    folder = BCPolicy(config, identity, ActionSpec()).save(tmp_path / "bc")
    cmd = [sys.executable, "-m", "hdsumo", "evaluate", "-p", str(folder), "-r", "7",
           "--scenario-root", str(nets), "--gui", "--out", str(tmp_path / "results")]  # fmt: skip
    env = {**os.environ, "DISPLAY": xvfb_display}
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "watched bc on track_07, ego" in proc.stdout, proc.stdout
    steps_m = proc.stdout.split(" after ")[1].split(" m,")[0]
    assert float(steps_m) > 0 and time.perf_counter() - t0 > 2.0  # paced at real time, not in a blink
    assert not (tmp_path / "results").exists()  # watching evaluates nothing
    no_display = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=60, env=no_display)
    assert proc.returncode == 2 and "needs a display" in proc.stderr and "Traceback" not in proc.stderr


def test_env_gui_draws_the_ego_in_red(nets, xvfb_display, monkeypatch, tmp_path: Path) -> None:
    from hdsumo.env import HighDEnv

    monkeypatch.setenv("DISPLAY", xvfb_display)
    env = HighDEnv(gui=True, scenarios=("track_07",), scenario_root=str(nets))
    shot = tmp_path / "shot.png"
    try:
        env.reset(seed=0)
        for _ in range(3):
            env.step(np.zeros(2, dtype=np.float32))
        env.replay.sim.api.gui.screenshot("View #0", str(shot))
        env.step(np.zeros(2, dtype=np.float32))  # sumo-gui writes the screenshot when it draws the next step
    finally:
        env.close()
    img = imageio.imread(shot)[..., :3].astype(int)
    red = (img[..., 0] > 180) & (img[..., 1] < 80) & (img[..., 2] < 80)
    assert red.sum() >= 40  # the ego, a dozen pixels long
