"""Pictures of episodes: the rasteriser, `render_mode="rgb_array"` and `"human"`, RecordVideo, and
`hdsumo replay --video`."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import imageio.v2 as imageio
import numpy as np
import pytest

from hdsumo.env import HighDEnv, HighDMultiEnv
from hdsumo.sim.render import BEHIND, EGO, GHOST, SCALE, TEXT_STRIP, Canvas, draw_boxes


def _count(img: np.ndarray, colour) -> int:
    return int(np.all(img == np.asarray(colour, dtype=np.uint8), axis=-1).sum())


def test_boxes_land_where_and_as_large_as_they_are() -> None:
    canvas = Canvas(width=200, height=100, u0=0.0, v0=10.0, scale=10.0)
    img = canvas.blank((0, 0, 0))
    draw_boxes(img, canvas, [5.0], [5.0], [0.0], [4.0], [2.0], (255, 0, 0))
    rows, cols = np.nonzero(img[..., 0])
    assert len(rows) == 40 * 20 and (rows.min(), rows.max(), cols.min(), cols.max()) == (40, 59, 30, 69)
    img = canvas.blank((0, 0, 0))  # turned a quarter: 2 m along u, 4 m along v, at u = 15
    draw_boxes(img, canvas, [15.0], [5.0], [np.pi / 2], [4.0], [2.0], (255, 0, 0))
    rows, cols = np.nonzero(img[..., 0])
    assert (
        abs(len(rows) - 800) <= 60
        and cols.min() >= 139
        and cols.max() <= 160
        and rows.max() - rows.min() >= 38
    )
    img = canvas.blank((0, 0, 0))
    draw_boxes(img, canvas, [5.0], [5.0], [0.3], [4.0], [2.0], (255, 0, 0), outline=1.0)
    assert 0 < np.count_nonzero(img[..., 0]) < 0.35 * 800  # an outline only
    draw_boxes(img, canvas, [-50.0, 500.0], [5.0, 5.0], [0.0, 0.0], [4.0, 4.0], [2.0, 2.0], (0, 255, 0))
    assert np.count_nonzero(img[..., 1]) == 0  # outside the picture: nothing, and no error


@pytest.fixture
def env(nets):
    e = HighDEnv(scenarios=("track_07",), scenario_root=str(nets), render_mode="rgb_array")
    yield e
    e.close()


def test_rgb_array_shows_the_ego_and_its_ghost(env) -> None:
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    ego_col = int(BEHIND * SCALE)
    red = np.all(frame == np.asarray(EGO, dtype=np.uint8), axis=-1)
    cols = np.nonzero(red.any(axis=0))[0]
    assert red.sum() > 50 and cols.min() <= ego_col <= cols.max()  # the ego, centred at BEHIND metres
    for _ in range(8):  # full throttle: the ego leaves its recorded twin behind
        _, _, term, trunc, _ = env.step(np.array([1.0, 0.0], dtype=np.float32))
        assert not (term or trunc)
    frame = env.render()
    ghost = np.all(frame[TEXT_STRIP:] == np.asarray(GHOST, dtype=np.uint8), axis=-1)
    ghost_cols = np.nonzero(ghost.sum(axis=0) >= 3)[0]  # markings are two rows high, the ghost's sides more
    assert len(ghost_cols) and ghost_cols.max() < ego_col  # behind the ego
    assert (frame[:TEXT_STRIP] > 200).all(axis=-1).sum() > 100  # the text line is written


def test_no_rendering_without_a_mode(nets) -> None:
    """Gymnasium's render check runs with the env checkers (tests/test_interfaces.py)."""
    plain = HighDEnv(scenarios=("track_07",), scenario_root=str(nets))
    try:
        plain.reset(seed=0)
        with pytest.warns(UserWarning, match="without a render_mode"):
            assert plain.window is None and plain.render() is None
        assert plain.metadata["render_fps"] == 5 and "rgb_array" in plain.metadata["render_modes"]
    finally:
        plain.close()
    with pytest.raises(ValueError, match="render_mode"):
        HighDEnv(render_mode="ansi")


def test_record_video_writes_every_frame(nets, tmp_path: Path) -> None:
    env = gym.make(
        "hdsumo/HighD-v0", scenarios=("track_07",), scenario_root=str(nets), render_mode="rgb_array",
        max_episode_steps=12,
    )  # fmt: skip
    env = gym.wrappers.RecordVideo(env, str(tmp_path / "videos"), episode_trigger=lambda _: True)
    try:
        env.reset(seed=0)
        steps = 0
        while True:
            _, _, term, trunc, _ = env.step(np.zeros(2, dtype=np.float32))
            steps += 1
            if term or trunc:
                break
    finally:
        env.close()
    (video,) = (tmp_path / "videos").glob("*.mp4")
    reader = imageio.get_reader(video)
    try:
        assert reader.count_frames() == steps + 1  # the reset's picture and one per step
        assert reader.get_meta_data()["fps"] == pytest.approx(5.0)
    finally:
        reader.close()


def test_multi_env_renders(nets) -> None:
    env = HighDMultiEnv(scenarios=("track_07",), scenario_root=str(nets), num_egos=2, render_mode="rgb_array")
    try:
        env.reset(seed=2)
        frame = env.render()
        assert frame.shape[2] == 3 and _count(frame, EGO) > 50
        while env.agents:
            env.step({a: np.zeros(2, dtype=np.float32) for a in env.agents})
        assert env.render().shape == frame.shape  # still a picture after every ego has ended
    finally:
        env.close()


def test_human_mode_without_a_display_says_so(nets, monkeypatch) -> None:
    if not sys.platform.startswith("linux"):
        pytest.skip("a display is always there outside Linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(RuntimeError, match="needs a display"):
        HighDEnv(scenarios=("track_07",), scenario_root=str(nets), render_mode="human")


def test_replay_video(nets, tmp_path: Path) -> None:
    out = tmp_path / "clip.mp4"
    proc = subprocess.run(
        [sys.executable, "-m", "hdsumo", "replay", "track_07", "--scenario-root", str(nets),
         "--video", str(out), "--begin", "2", "--end", "4"],
        capture_output=True, text=True, env={**os.environ, "DISPLAY": ""},
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    reader = imageio.get_reader(out)
    try:
        assert reader.count_frames() == 51  # frames 51 to 101, both shown: 2 s at 25 Hz
        first = reader.get_data(0)
        assert first.shape[1] % 16 == 0 and first.shape[0] % 16 == 0
    finally:
        reader.close()
    assert "51 frames" in proc.stdout
