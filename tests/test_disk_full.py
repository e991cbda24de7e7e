"""A full disk, as the commands meet it: the real ``hdsumo`` in a subprocess whose files may not grow past a
few bytes (RLIMIT_FSIZE; SUMO and ffmpeg inherit it), so that writes fail with a real OSError (EFBIG).

Every command must stop with one error line naming the file, exit code 2 and no traceback; leave nothing
half-written that a later run would accept; and succeed in the same folder once there is room again.
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import imageio_ffmpeg
import pytest

from conftest import hdsumo_cli
from hdsumo.agents.train import TrainConfig, run_training
from hdsumo.datatypes.scenario import ScenarioError, load_scenario
from hdsumo.eval.evaluate import EvalConfig, evaluate
from hdsumo.eval.results import load_episodes


def _one_error(res: subprocess.CompletedProcess, names: str | Path) -> str:
    """The command's one error line, which names ``names``; it failed with code 2 and no traceback."""
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr, res.stderr
    errors = [line for line in res.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1, res.stderr
    assert str(names) in errors[0], errors[0]
    return errors[0]


def _temporaries(folder: Path) -> list[Path]:
    return [p for p in folder.rglob("*") if ".tmp" in p.name]


def test_convert(highd_dir: Path, tmp_path: Path) -> None:
    root = tmp_path / "nets"
    args = ("convert", "7", "--highd-dir", str(highd_dir), "--scenario-root", str(root))
    line = _one_error(hdsumo_cli(*args, file_limit=100_000), root / "track_07")
    assert "could not write" in line and "File too large" in line
    assert sorted(p.name for p in root.iterdir()) == []  # neither the folder nor its temporary
    with pytest.raises(ScenarioError):
        load_scenario("track_07", root)

    res = hdsumo_cli(*args)
    assert res.returncode == 0, res.stderr
    assert "written" in res.stderr and load_scenario("track_07", root).num_frames > 0


def test_replay_video(nets: Path, tmp_path: Path) -> None:
    video = tmp_path / "videos" / "replay.mp4"
    args = ("replay", "7", "--scenario-root", str(nets), "--end", "8", "--video")
    line = _one_error(hdsumo_cli(*args, str(video), file_limit=100_000), video)
    assert "File too large" in line
    assert list(video.parent.iterdir()) == []

    res = hdsumo_cli(*args, str(video))
    assert res.returncode == 0, res.stderr
    frames = int(res.stdout.split(": ")[1].split()[0])  # "<video>: N frames in ... s"
    assert imageio_ffmpeg.count_frames_and_secs(str(video))[0] == frames > 100
    # cut short in the MP4's index, which ffmpeg writes last (imageio-ffmpeg does not look at its exit status)
    cut = tmp_path / "cut.mp4"
    _one_error(hdsumo_cli(*args, str(cut), file_limit=video.stat().st_size - 1000), cut)
    assert not cut.exists() and _temporaries(tmp_path) == []


def test_replay_video_to_an_impossible_place(nets: Path, tmp_path: Path) -> None:
    args = ("replay", "7", "--scenario-root", str(nets), "--end", "1", "--video")
    (tmp_path / "a-file").write_text("")
    line = _one_error(hdsumo_cli(*args, str(tmp_path / "a-file" / "replay.mp4")), tmp_path / "a-file")
    assert "Not a directory" in line
    _one_error(hdsumo_cli(*args, "/proc/hdsumo-replay.mp4"), "/proc/hdsumo-replay.mp4")
    if os.geteuid() != 0:  # root writes anywhere
        (tmp_path / "locked").mkdir(mode=0o500)
        _one_error(hdsumo_cli(*args, str(tmp_path / "locked" / "r.mp4")), tmp_path / "locked")


def test_evaluate(nets: Path, tmp_path: Path) -> None:
    out = tmp_path / "results"
    args = ("evaluate", "-r", "7", "-n", "2", "--scenario-root", str(nets), "--out", str(out))
    # room for the manifest and the first episode's line of the journal, not for the second's
    line = _one_error(hdsumo_cli(*args, file_limit=20_000), out / "episodes")
    assert "could not write" in line and "File too large" in line
    assert not (out / "summary.csv").exists() and not list(out.glob("episodes/part-*"))
    assert _temporaries(tmp_path) == []

    res = hdsumo_cli(*args)
    assert res.returncode == 0, res.stderr
    episodes = load_episodes(out)  # a journal line the full disk cut short is dropped, its episode rerun
    assert len(episodes) == 2 and (episodes["status"] == "ok").all()
    assert (out / "summary.csv").is_file()


@pytest.fixture(scope="module")
def human_results(nets: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("disk_full") / "human"
    evaluate(EvalConfig(policies=(), recordings=(7,), egos_per_recording=2, scenario_root=str(nets)), out)
    return out


def test_report(human_results: Path, tmp_path: Path) -> None:
    out = tmp_path / "report"
    args = ("report", str(human_results), "--out", str(out))
    _one_error(hdsumo_cli(*args, file_limit=30_000), out)
    assert not (out / "report.md").exists() and _temporaries(out) == []

    res = hdsumo_cli(*args)
    assert res.returncode == 0, res.stderr
    assert (out / "report.md").is_file() and (out / "distributions.png").is_file()
    # rewriting it on a full disk: not the last report.md beside files it no longer describes
    _one_error(hdsumo_cli(*args, file_limit=30_000), out)
    assert not (out / "report.md").exists() and _temporaries(out) == []


def _train(highd_dir: Path, nets: Path, out: Path, *args: str, file_limit: int | None = None):
    return hdsumo_cli(
        "train", "--algo", "bc", "--epochs", "1", "--highd-dir", str(highd_dir), "--scenario-root", str(nets),
        "--train-recordings", "7", "--val-recordings", "none", "--out", str(out), *args,
        file_limit=file_limit,
    )  # fmt: skip


def test_train(highd_dir: Path, nets: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    # room for the config and the weights (300 kB), not for the first checkpoint's trainer state (600 kB)
    line = _one_error(_train(highd_dir, nets, out, file_limit=400_000), out / "trainer_state.pt")
    assert "could not write" in line and "File too large" in line
    assert not (out / "trainer_state.pt").exists() and _temporaries(out) == []

    line = _one_error(_train(highd_dir, nets, out, "--resume"), out)
    assert "no checkpoint" in line and "without --resume" in line
    res = _train(highd_dir, nets, out)  # it holds no checkpoint: nothing to lose, it starts over
    assert res.returncode == 0, res.stderr
    assert json.loads((out / "validation.json").read_text())["progress"] == {"epochs": 1}

    # only such a stopped run is started over: never a folder that holds anything else
    cfg = TrainConfig(algo="bc", train_recordings=(7,), val_recordings=(), highd_dir=str(highd_dir),
                      scenario_root=str(nets))  # fmt: skip
    theirs = tmp_path / "theirs"  # someone else's config.json
    theirs.mkdir()
    (theirs / "config.json").write_text('{"lr": 1}')
    stopped = tmp_path / "stopped"  # a stopped run's files, and a file of the user's beside them
    (stopped / "tb").mkdir(parents=True)
    (stopped / "config.json").write_text('{"run": {}, "algo": {}}')
    (stopped / "notes.txt").write_text("mine")
    for folder in (out, theirs, stopped):  # out: now a finished run
        before = sorted(p.name for p in folder.iterdir())
        with pytest.raises(FileExistsError, match="already holds a run"):
            run_training(cfg, {"epochs": 1}, folder, status=lambda _: None)
        assert sorted(p.name for p in folder.iterdir()) == before
