"""``hdsumo train`` end to end, as a user runs it: a subprocess with a tiny budget on the fixture data."""

from __future__ import annotations

import base64
import json
import os
import pickle
import signal
import subprocess
import sys
import time
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import torch

from conftest import first_recording_with
from hdsumo.agents.common import load_policy


@pytest.fixture(scope="module")
def root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A scenario root of this module's own (train converts the recordings into it)."""
    return tmp_path_factory.mktemp("train_nets")


class _Touch:
    """Unpickling it creates a file: what a crafted checkpoint would do instead of loading."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def __reduce__(self):
        return (open, (str(self.path), "w"))


# How an interrupted command may end: exit 130, or killed by SIGINT, which a shell reports as 130 too (128+2;
# the convention Python itself follows for an unhandled Ctrl-C). The second is rare, 3 of 58 interrupts
# measured: a late SIGINT, whose source was not pinned down, once Python's shutdown has restored the
# signal's default action.
INTERRUPTED = (130, -signal.SIGINT)


def _train(highd_dir: Path, root: Path, out: Path, *args: str, **popen) -> list[str]:
    return [
        sys.executable, "-m", "hdsumo", "train", "--highd-dir", str(highd_dir), "--scenario-root", str(root),
        "--train-recordings", "7", "--val-recordings", str(first_recording_with(2)), "--out", str(out),
        "--val-episodes", "1", *args,
    ]  # fmt: skip


def _run(cmd: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run(
        cmd, capture_output=True, text=True, timeout=240, env=os.environ | {"OMP_NUM_THREADS": "1"}
    )


def test_bc_run_folder_resume_and_refusals(highd_dir: Path, root: Path, tmp_path: Path) -> None:
    out = tmp_path / "bc"
    res = _run(_train(highd_dir, root, out, "--algo", "bc", "--epochs", "2"))
    assert res.returncode == 0, res.stderr
    assert "epoch 2:" in res.stderr and "held-out rmse" in res.stdout
    for name in ("config.json", "policy.json", "weights.pt", "trainer_state.pt", "validation.json"):
        assert (out / name).is_file(), name
    assert any((out / "tb").glob("events.out.tfevents.*"))
    summary = json.loads((out / "validation.json").read_text())
    assert summary["progress"] == {"epochs": 2} and summary["closed_loop"]["episodes"] == 1
    policy = load_policy(out)
    assert policy.act(np.zeros(46, dtype=np.float32)).shape == (2,)

    res = _run(_train(highd_dir, root, out, "--algo", "bc", "--epochs", "3", "--resume"))
    assert res.returncode == 0, res.stderr
    assert "resuming at 2/3 epochs" in res.stderr
    assert json.loads((out / "validation.json").read_text())["progress"] == {"epochs": 3}

    res = _run(_train(highd_dir, root, out, "--algo", "bc", "--epochs", "1"))
    assert res.returncode == 2 and "already holds a run" in res.stderr
    res = _run(_train(highd_dir, root, tmp_path / "x", "--algo", "bc", "--timesteps", "10"))
    assert res.returncode == 2 and "--epochs" in res.stderr and "Traceback" not in res.stderr
    res = _run(_train(highd_dir, root, tmp_path / "x", "--algo", "dagger"))
    assert res.returncode == 2 and "unknown algo" in res.stderr


def test_gail_two_workers(highd_dir: Path, root: Path, tmp_path: Path) -> None:
    config = tmp_path / "tiny.json"
    tiny = {
        "n_steps": 64,
        "batch_size": 64,
        "n_epochs": 1,
        "hidden": [32],
        "disc_hidden": [32],
        "bc_epochs": 1,
    }
    config.write_text(json.dumps({"algo": tiny}))
    out = tmp_path / "gail"
    cmd = _train(highd_dir, root, out, "--algo", "gail", "--timesteps", "256", "--workers", "2")
    res = _run([*cmd, "--config", str(config)])
    assert res.returncode == 0, res.stderr
    assert "timestep 256:" in res.stderr and "ep_collision" in res.stderr
    saved = json.loads((out / "config.json").read_text())
    assert saved["algo"]["n_envs"] == 2 and saved["algo"]["n_steps"] == 64
    assert load_policy(out).algo == "gail" and not (out / "ppo.zip").exists()

    # resumed from tensors; the folders it reads and writes are the command's, not the run folder's
    run_cfg = json.loads((out / "config.json").read_text())
    elsewhere = tmp_path / "elsewhere"
    run_cfg["run"]["scenario_root"] = str(elsewhere)
    (out / "config.json").write_text(json.dumps(run_cfg))
    res = _run(_train(highd_dir, root, out, "--algo", "gail", "--timesteps", "384", "--resume"))
    assert res.returncode == 0, res.stderr
    assert "resuming at 256/384" in res.stderr and "timestep 384:" in res.stderr
    assert json.loads((out / "validation.json").read_text())["progress"] == {"timesteps": 384}
    assert not elsewhere.exists() and not (out / "ppo.zip").exists()

    # crafted files where a loader might unpickle them: refused by name, nothing runs
    marker = tmp_path / "pwned"
    resume = _train(highd_dir, root, out, "--algo", "gail", "--timesteps", "512", "--resume")
    state = out / "trainer_state.pt"
    kept = state.read_bytes()
    torch.save({"progress": _Touch(marker)}, state)
    res = _run(resume)
    assert res.returncode == 2 and "trainer_state.pt" in res.stderr and "Traceback" not in res.stderr
    state.write_bytes(kept)
    payload = base64.b64encode(pickle.dumps(_Touch(marker))).decode()
    with zipfile.ZipFile(out / "ppo.zip", "w") as z:  # what SB3's PPO.load would decode and unpickle
        z.writestr("data", json.dumps({"policy_class": {":type:": "x", ":serialized:": payload}}))
    res = _run(resume)
    assert res.returncode == 2 and "ppo.zip" in res.stderr and "Traceback" not in res.stderr
    torch.save(_Touch(marker), out / "weights.pt")
    with pytest.raises(ValueError, match="weights.pt"):
        load_policy(out)
    assert not marker.exists()


def test_more_ctrl_c_while_it_exits_change_nothing(highd_dir: Path, root: Path, tmp_path: Path) -> None:
    # an impatient user presses Ctrl-C again while the command winds down: still exit 130, no traceback
    cmd = _train(highd_dir, root, tmp_path / "bc", "--algo", "bc", "--epochs", "1")
    proc = _start(cmd)
    try:
        assert "building expert data" in proc.stderr.readline()
        proc.send_signal(signal.SIGINT)
        said = [proc.stderr.readline()]
        while said[-1] and "interrupted" not in said[-1]:
            said.append(proc.stderr.readline())
        for _ in range(3):  # unhandled, each of these printed a KeyboardInterrupt traceback on its way out
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
            time.sleep(0.1)
        _, rest = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    stderr = "".join(said) + rest
    assert proc.returncode in INTERRUPTED and "nothing was saved" in stderr, stderr
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr, stderr


def _start(cmd: list[str]) -> subprocess.Popen:
    """``cmd`` started as from a terminal, SIGINT at its default action: a suite run as a background job of a
    shell script inherits SIGINT ignored (POSIX), and so would the command, which then rightly ignores Ctrl-C
    (the Ctrl-C tests' failures of earlier sessions, whose suites ran in the background)."""

    def default_sigint() -> None:
        signal.signal(signal.SIGINT, signal.SIG_DFL)

    return subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint
    )


def _interrupt(cmd: list[str], wait: Callable[[subprocess.Popen], None]) -> str:
    """Start ``cmd``, ``wait(proc)`` for the moment, send SIGINT (Ctrl-C); its stderr, once it ended as
    interrupted (:data:`INTERRUPTED`)."""
    proc = _start(cmd)
    try:
        wait(proc)
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode in INTERRUPTED, stderr
    return stderr


def test_ctrl_c_leaves_a_loadable_checkpoint(highd_dir: Path, root: Path, tmp_path: Path) -> None:
    out = tmp_path / "mdn"
    from hdsumo.agents.common import MAX_EPOCHS

    cmd = _train(highd_dir, root, out, "--algo", "mdn-bc", "--epochs", str(MAX_EPOCHS))  # until interrupted

    def first_checkpoint(proc: subprocess.Popen) -> None:
        deadline = time.monotonic() + 120
        while not (out / "trainer_state.pt").is_file() and time.monotonic() < deadline:
            time.sleep(0.2)
        assert proc.poll() is None, proc.communicate()[1]

    assert "--resume" in _interrupt(cmd, first_checkpoint)
    policy = load_policy(out)
    assert policy.algo == "mdn-bc" and np.isfinite(policy.act(np.zeros((3, 46), dtype=np.float32))).all()


def test_ctrl_c_while_building_the_data_says_nothing_was_saved(highd_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "bc"
    cmd = _train(highd_dir, tmp_path / "nets", out, "--algo", "bc", "--epochs", "1")  # converts first

    def building_data(proc: subprocess.Popen) -> None:
        first = proc.stderr.readline()
        assert "building expert data" in first, first

    stderr = _interrupt(cmd, building_data)
    assert "nothing was saved" in stderr and "rerun without --resume" in stderr
    assert not (out / "trainer_state.pt").exists()
