"""``hdsumo experiment`` refuses a malformed protocol before any stage, naming the file and the key, and
writes nothing; one study folder is run by one ``hdsumo experiment`` at a time.

Every refusal here comes before the first stage: no SUMO, no training. The study runs are pointed at an
empty highD folder, so that a check that let a bad protocol through fails fast at conversion (after
writing the study folder) instead of converting and training.
"""

from __future__ import annotations

import fcntl
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from typer.testing import CliRunner

from hdsumo.cli import app
from hdsumo.eval.plan import MAX_EGOS_PER_RECORDING, MAX_ROLLOUTS, MAX_WORKERS
from hdsumo.eval.results import LOCK_FILE
from hdsumo.study.experiment import run_experiment
from hdsumo.study.protocol import ProtocolError, load_protocol

GOOD = """name = "tiny"
train_recordings = "1"
test_recordings = "2"
val_episodes = 0
workers = 1
"""
DRIVER = """
[[drivers]]
label = "BC"
algo = "bc"
config = { epochs = 1 }
"""


def _protocol(top: str = "", driver: str = DRIVER, tail: str = "") -> str:
    """GOOD with ``top`` lines appended to (or replacing, by key) its top-level keys."""
    keys = {line.split("=")[0].strip() for line in top.splitlines() if "=" in line}
    kept = "".join(line + "\n" for line in GOOD.splitlines() if line.split("=")[0].strip() not in keys)
    return kept + top + "\n" + driver + tail


@pytest.fixture
def study(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[tuple[Path, Path]]:
    """(the protocol file to write, the working directory: empty, two levels under tmp_path)."""
    cwd = tmp_path / "work" / "cwd"
    cwd.mkdir(parents=True)
    (tmp_path / "highd").mkdir()
    monkeypatch.chdir(cwd)
    yield tmp_path / "study.toml", cwd


def _cli(*args: str) -> tuple[int, str]:
    result = CliRunner().invoke(app, ["experiment", *args], catch_exceptions=True)
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise result.exception  # a traceback: what a user must never see
    return result.exit_code, result.stderr


def _files(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


EGOS = f'egos_per_recording: expected a whole number in 1..{MAX_EGOS_PER_RECORDING} or "all"'
BAD = [
    # (protocol text, what the message names) — each a finding of the probe, or a key of the same kind
    (_protocol("workers = 1.5"), f"workers: expected a whole number in 1..{MAX_WORKERS}, got 1.5"),
    (_protocol("workers = 100000"), f"workers: expected a whole number in 1..{MAX_WORKERS}, got 100000"),
    (_protocol("seeds = [-1]"), "seeds[0]: expected a whole number in 0..4294967295, got -1"),
    (_protocol('seeds = ["a"]'), 'seeds[0]: expected a whole number in 0..4294967295, got "a"'),
    (_protocol("seeds = [true]"), "seeds[0]: expected a whole number in 0..4294967295, got true"),
    (_protocol("seeds = [0, 4294967296]"), "seeds[1]: expected a whole number"),
    (_protocol("seeds = 3"), "seeds: expected a list of 1 to 100 items, got 3"),
    (_protocol('egos_per_recording = "many"'), EGOS),
    (_protocol("egos_per_recording = true"), EGOS),
    (_protocol("rollouts = 1_000_000"), f"rollouts: expected a whole number in 1..{MAX_ROLLOUTS}"),
    (_protocol("val_episodes = -1"), "val_episodes: expected a whole number in 0..10000"),
    (_protocol("frames_per_action = 0"), "frames_per_action: expected a whole number in 1..250"),
    (_protocol("eval_seed = 1.0"), "eval_seed: expected a whole number"),
    (_protocol('traffic = ["replay", "live"]'), "traffic[1]: expected one of replay, reactive"),
    (_protocol('traffic = ["replay", "replay"]'), "traffic: the items must differ"),
    (_protocol('action_type = "discret"'), "action_type: expected one of continuous, discrete"),
    (_protocol('expert_classes = ["Bus"]'), "expert_classes[0]: expected one of Car, Truck"),
    (_protocol('human_all_vehicles = "yes"'), 'human_all_vehicles: expected true or false, got "yes"'),
    (_protocol("description = 3"), "description: expected a string, got 3"),
    (_protocol("train_recordings = [true]"), "train_recordings: expected recordings"),
    (_protocol("", driver=""), "drivers: missing (a protocol needs at least one [[drivers]] table)"),
    (_protocol("", driver=DRIVER.replace('"bc"', "3")), "drivers[0].algo: expected a string, got 3"),
    (_protocol("", driver=DRIVER + 'stochastic = "yes"\n'), "drivers[0].stochastic: expected true or false"),
    (_protocol("", driver=DRIVER.replace("{ epochs = 1 }", "3")), "drivers[0].config: expected a table"),
    (_protocol("", driver=DRIVER.replace("1 }", '"many" }')), "drivers[0].config.epochs: expected a whole"),
    (_protocol("", driver=DRIVER.replace("1 }", "1.5 }")), "drivers[0].config.epochs: expected a whole"),
    (_protocol("", driver=DRIVER.replace('"BC"', "1")), "drivers[0].label: letters, digits"),
    (_protocol("", driver=DRIVER.replace('"BC"', '"Human"')), "drivers[0].label: 'Human' is the report"),
    (_protocol("", driver=DRIVER.replace('"BC"', '"ConstantVelocity"')), "drivers[0].label: 'ConstantVel"),
    (_protocol("", driver=DRIVER + "seed = 1\n"), "drivers[0]: unknown keys ['seed']"),
    (_protocol("", tail="[quick]\nseeds = [-1]\n"), "quick.seeds[0]: expected a whole number"),
    (_protocol("", tail="[quick]\nepochs = 0.5\n"), "quick.epochs: expected a whole number >= 0"),
    (_protocol("", tail="[quick]\nwheels = 4\n"), "quick: unknown keys ['wheels']"),
    (_protocol("", tail="[reference.values.BCX]\nvelocity = 1.0\n"), "reference.values.BCX: not a driver"),
    (_protocol("", tail='[reference.values.BC]\nvelocity = "fast"\n'), "reference.values.BC.velocity"),
    (_protocol("", tail='[reference]\nsource = 3\n'), "reference.source: expected a string"),
    (_protocol('name = "../../x"'), 'name: expected a plain name'),
    (_protocol('name = "/tmp/hdsumo-study"'), 'name: expected a plain name'),
    (_protocol('name = ".."'), 'name: expected a plain name'),
    (_protocol('name = "a/b"'), 'name: expected a plain name'),
    (_protocol(f'name = "{"x" * 65}"'), 'name: expected a plain name'),
    (_protocol("name = 3"), "name: expected a plain name"),
]  # fmt: skip


@pytest.mark.parametrize(
    ("text", "message"), BAD, ids=[m.split(":")[0] + f"-{i}" for i, (_, m) in enumerate(BAD)]
)
def test_a_bad_protocol_is_refused_before_anything_is_written(
    study: tuple[Path, Path], text: str, message: str
) -> None:
    file, cwd = study
    file.write_text(text)
    before = _files(file.parent)
    out = file.parent / "out"
    flags = ["--highd-dir", str(file.parent / "highd"), "--scenario-root", str(file.parent / "nets")]
    code, stderr = _cli(str(file), "--out", str(out), *flags)
    assert code == 2 and f"{file}: {message}" in stderr, stderr
    assert not out.exists()
    # the default folder, results/NAME under the working directory: nothing there, nor anywhere else
    code, stderr = _cli(str(file), *flags)
    assert code == 2 and f"{file}: {message}" in stderr, stderr
    assert _files(file.parent) == before and not any(cwd.iterdir())
    with pytest.raises(ProtocolError):
        load_protocol(file, quick=True)


def test_the_missing_drivers_message_keeps_its_brackets_on_the_real_cli(tmp_path: Path) -> None:
    """rich markup would read ``[[drivers]]`` as a tag and print ``[]``."""
    file = tmp_path / "study.toml"
    file.write_text(_protocol("", driver=""))
    cmd = [sys.executable, "-m", "hdsumo", "experiment", str(file), "--out", str(tmp_path / "o")]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, check=False)
    assert proc.returncode == 2 and "needs at least one [[drivers]] table" in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr and not (tmp_path / "o").exists()


def test_every_driver_is_checked_against_the_action_type(tmp_path: Path) -> None:
    """Not only the first driver's run: a second driver that cannot train the protocol's actions is
    refused when the file is read (before, it failed at its training, after the first had trained)."""
    from hdsumo.agents.bc import BCTrainer
    from hdsumo.agents.registry import TRAINERS
    from hdsumo.agents.train import register_trainer

    @register_trainer
    class ContinuousOnly(BCTrainer):
        algo = "test-continuous-only"
        action_types = ("continuous",)

    try:
        driver = DRIVER + DRIVER.replace('"BC"', '"C"').replace('"bc"', f'"{ContinuousOnly.algo}"')
        file = tmp_path / "study.toml"
        file.write_text(_protocol('action_type = "discrete"', driver=driver))
        with pytest.raises(ProtocolError, match=r"study\.toml: drivers\[1\]\.algo: .* not action_type"):
            load_protocol(file)
        file.write_text(_protocol('action_type = "continuous"', driver=driver))
        assert [d.algo for d in load_protocol(file).drivers] == ["bc", ContinuousOnly.algo]
    finally:
        del TRAINERS[ContinuousOnly.algo]


def test_bad_cli_arguments_are_refused_before_any_stage(study: tuple[Path, Path]) -> None:
    file, _ = study
    file.write_text(_protocol())
    out = file.parent / "out"
    for args, message in [
        (["--workers", "100000"], f"--workers: expected a whole number in 1..{MAX_WORKERS}, got 100000"),
        (["--backend", "Ray"], "backend must be one of"),
        (["--highd-dir", str(file.parent / "nowhere")], "highD folder does not exist"),
        (["--scenario-root", str(file)], "exists and is not a folder"),
    ]:
        code, stderr = _cli(str(file), "--out", str(out), *args)
        assert code == 2 and message in stderr, stderr
        assert not out.exists()


# ------------------------------------------------------------------------------------------------ lock


def test_a_second_experiment_into_a_held_study_folder_is_refused(study: tuple[Path, Path]) -> None:
    file, _ = study
    file.write_text(_protocol())
    out = file.parent / "out"
    out.mkdir()
    flags = ["--out", str(out), "--highd-dir", str(file.parent / "highd"), "--scenario-root", str(out / "n")]
    with (out / LOCK_FILE).open("a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # another hdsumo experiment running in this folder
        code, stderr = _cli(str(file), *flags)
        assert code == 2, stderr
        assert stderr.strip().splitlines() == [
            f"error: {out} is in use by another hdsumo experiment (it holds {out / LOCK_FILE}): "
            "wait for it to end, or use another --out"
        ]
        assert _files(out) == {LOCK_FILE}  # no protocol.json, no stage
    # free again: this run takes the lock, writes protocol.json and fails at conversion (no recordings
    # in the highD folder); an error lets the lock go
    code, stderr = _cli(str(file), *flags)
    assert code == 2 and "[1/5] scenarios" in stderr and (out / "protocol.json").is_file(), stderr
    with (out / LOCK_FILE).open("a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)


def test_the_study_lock_goes_on_ctrl_c_and_in_another_process(tmp_path: Path) -> None:
    file = tmp_path / "study.toml"
    file.write_text(_protocol())
    out = tmp_path / "out"

    def interrupt(line: str) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):  # at the first stage's first line
        run_experiment(load_protocol(file), out, status=interrupt, scenario_root=str(tmp_path / "n"))
    assert (out / "protocol.json").is_file()
    with (out / LOCK_FILE).open("a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)  # released
        # and held against another process, not only another open file of this one
        (tmp_path / "highd").mkdir()  # were the lock not held, it would fail at once, not run a study
        cmd = [sys.executable, "-m", "hdsumo", "experiment", str(file), "--out", str(out),
               "--highd-dir", str(tmp_path / "highd"), "--scenario-root", str(tmp_path / "n")]  # fmt: skip
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, check=False)
    assert proc.returncode == 2 and "in use by another hdsumo experiment" in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr and "[1/5]" not in proc.stderr
