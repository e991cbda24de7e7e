"""Drivers from other packages: a distribution declaring ``hdsumo.drivers`` entry points, installed on a
temporary path, used through the real command line (``python -m hdsumo`` subprocesses with that path on
PYTHONPATH): trained, evaluated (in worker processes), reported and named by a protocol; and the plugins
that are refused."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from conftest import guide_driver, install_distribution, with_pythonpath

LINEAR = {"linear": "linear_driver:LinearTrainer"}


def _hdsumo(env: dict[str, str], *args: str, timeout: float = 240) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "hdsumo", *args], capture_output=True, text=True, timeout=timeout, env=env
    )


def _flat(text: str) -> str:
    """Text as one line, without rich's panel borders and wrapping."""
    return " ".join(text.replace("│", " ").split())


def _outcomes(env: dict[str, str], *calls: str) -> list[str]:
    """Evaluate each Python expression in one fresh interpreter with ``env``: the repr of its value, or the
    message of the ValueError it raised (one line each)."""
    code = "import sys\nfrom hdsumo.agents.common import load_policy\nfrom hdsumo.agents.registry import *\n"
    code += "from hdsumo.agents.train import get_trainer\nfrom hdsumo.study.protocol import load_protocol\n"
    code += "for call in sys.argv[1:]:\n"
    code += "    try: print(repr(eval(call)))\n    except ValueError as e: print(e)"
    done = subprocess.run([sys.executable, "-c", code, *calls], capture_output=True, text=True, env=env)
    assert done.returncode == 0, done.stderr
    assert len(done.stdout.splitlines()) == len(calls), done.stdout
    return done.stdout.splitlines()


def test_a_plugin_driver_trains_evaluates_and_reports(highd_dir: Path, nets: Path, tmp_path: Path) -> None:
    site = install_distribution(tmp_path / "site", "hdsumo-linear", LINEAR, {"linear_driver": guide_driver()})
    env = with_pythonpath(site)
    assert "air-gail, catk-bc; installed plugins: linear." in _flat(_hdsumo(env, "train", "--help").stdout)

    run = tmp_path / "runs" / "linear"
    done = _hdsumo(env, "train", "--algo", "linear", "--epochs", "1", "--highd-dir", str(highd_dir),
                   "--scenario-root", str(nets), "--train-recordings", "7", "--val-recordings", "none",
                   "--out", str(run))  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "epoch 1: mse" in done.stderr and "linear: 1 epochs" in done.stdout
    assert json.loads((run / "policy.json").read_text())["algo"] == "linear"
    assert len(json.loads((run / "linear.json").read_text())) == 47  # 46 features and the bias

    results = tmp_path / "results"
    done = _hdsumo(env, "evaluate", "-p", str(run), "-r", "7", "-n", "2", "-w", "2",
                   "--scenario-root", str(nets), "-o", str(results))  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "4 episodes run (0 failed)" in done.stdout  # 2 egos, Human and linear, on the pool's workers
    done = _hdsumo(env, "report", str(results))
    assert done.returncode == 0, done.stderr
    table = pd.read_csv(results / "report" / "comparison.csv", index_col="metric")
    assert list(table.columns) == ["unit", "Human", "linear"] and table.loc["episodes", "linear"] == 2

    # a protocol names it (its config checked against the plugin's config class); a policy.json names an
    # algo only: the plugin's module path is no driver's name
    protocol = tmp_path / "p.toml"
    protocol.write_text('name = "p"\ntrain_recordings = "7"\ntest_recordings = "8"\n'
                        '[[drivers]]\nlabel = "Lin"\nalgo = "linear"\nconfig = { epochs = 2 }\n')  # fmt: skip
    meta = json.loads((run / "policy.json").read_text())
    (run / "policy.json").write_text(json.dumps(meta | {"algo": LINEAR["linear"]}))
    (tmp_path / "q.toml").write_text(protocol.read_text().replace("epochs = 2", "lr = 0.1"))
    driver, bad_config, module_path = _outcomes(
        env, f"load_protocol({str(protocol)!r}).drivers[0].config",
        f"load_protocol({str(tmp_path / 'q.toml')!r})", f"load_policy({str(run)!r})",
    )  # fmt: skip
    assert driver == "{'epochs': 2}"
    assert "config: unknown LinearConfig field(s) ['lr'] (known: ['epochs', 'ridge'])" in bad_config
    assert "unknown algo 'linear_driver:LinearTrainer'" in module_path


def test_refused_plugins_are_named_without_a_traceback(tmp_path: Path) -> None:
    def train(env: dict[str, str], algo: str) -> str:
        done = _hdsumo(env, "train", "--algo", algo, "--out", str(tmp_path / "never"))
        assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
        assert not (tmp_path / "never").exists()
        return _flat(done.stderr)

    # a built-in's name: refused while installed, the module never imported, the built-ins unharmed
    imported = "raise SystemExit('imported')\n"
    clash = install_distribution(tmp_path / "clash", "hdsumo-clash", {"bc": "clash_driver:Trainer"},
                                 {"clash_driver": imported})  # fmt: skip
    message = train(with_pythonpath(clash), "anything")
    assert "distribution hdsumo-clash 0.1, entry point bc = 'clash_driver:Trainer'" in message
    assert "'bc' is a built-in driver's name" in message and "imported" not in message
    assert _outcomes(with_pythonpath(clash), "get_trainer('bc').__name__", "trainable()") == [
        "'BCTrainer'", "'bc, mdn-bc, gan, gail, air-gail, catk-bc'"
    ]  # fmt: skip

    # one that does not import, one that is no driver, one whose class has another name, a policy only
    still = "class StillPolicy(Policy):\n    algo = 'still'\n    def _act(self, obs, d): return obs[:, :2]\n"
    still += "    def _save_weights(self, d): pass\n    def _load_weights(self, d): pass\n"
    site = install_distribution(
        tmp_path / "site", "hdsumo-odd",
        {"broken": "broken_driver:Trainer", "notdriver": "odd_driver:thing",
         "renamed": "odd_driver:StillPolicy", "still": "odd_driver:StillPolicy"},
        {"broken_driver": "import hdsumo_no_such_module\n",
         "odd_driver": f"from hdsumo.agents.common import Policy\nthing = 42\n{still}"},
    )  # fmt: skip
    env = with_pythonpath(site)
    message = train(env, "broken")
    assert "--algo: distribution hdsumo-odd 0.1, entry point broken = 'broken_driver:Trainer'" in message
    assert "does not import (ModuleNotFoundError: No module named 'hdsumo_no_such_module')" in message
    folder = tmp_path / "downloaded"  # a saved policy naming the broken plugin
    folder.mkdir()
    (folder / "policy.json").write_text(json.dumps({"algo": "broken"}))
    lines = _outcomes(env, *(f"get_trainer({a!r})" for a in ("notdriver", "renamed", "still", "nosuch")),
                      f"load_policy({str(folder)!r})")  # fmt: skip
    assert "entry point notdriver = 'odd_driver:thing'" in lines[0] and "names 42, not a hdsumo" in lines[0]
    assert "StillPolicy.algo is 'still', not the entry point's name" in lines[1]
    assert "'still' is a driver nothing trains" in lines[2]
    known = "known: air-gail, bc, broken, catk-bc, gail, gan, mdn-bc, notdriver"
    assert f"unknown algo 'nosuch' ({known}" in lines[3]
    assert "policy.json: distribution hdsumo-odd 0.1, entry point broken = " in lines[4]


@pytest.mark.parametrize("twice", [False, True])
def test_two_distributions_of_one_name(tmp_path: Path, twice: bool) -> None:
    """Two distributions naming other classes under one name are refused; the same class twice is one."""
    a = install_distribution(tmp_path / "a", "hdsumo-a", {"dup": "a_driver:Trainer"})
    b = install_distribution(tmp_path / "b", "hdsumo-b", {"dup": "a_driver:Trainer" if twice else "b:X"})
    (out,) = _outcomes(with_pythonpath(a, b), "TRAINERS.resolve('dup')")
    if twice:  # then it is looked up once, and fails to import as itself
        assert "entry point dup = 'a_driver:Trainer'" in out and "does not import" in out
    else:
        assert "also declared by distribution hdsumo-a 0.1, entry point dup = 'a_driver:Trainer'" in out
