"""Files that travel between people (scenario folders, policies, results folders): nothing they name is
followed out of their folder, and a damaged or concurrent results folder is refused by name."""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import HardBrake, _config, _identity, save_tiny_policy
from hdsumo.agents.common import ActionSpec, Normaliser
from hdsumo.common.errors import ResultsError
from hdsumo.datatypes.scenario import SCENARIO_FILE, TRAJECTORY_FILE, ScenarioError, load_scenario
from hdsumo.eval.evaluate import EvalConfig, EvaluationError, evaluate
from hdsumo.eval.results import LOCK_FILE, load_episodes
from helpers import descendants, edit_policy_json, listening


@pytest.fixture
def scenario_copy(nets: Path, tmp_path: Path) -> Path:
    """A private copy of track_07, to edit its scenario.json."""
    folder = tmp_path / "nets" / "track_07"
    shutil.copytree(nets / "track_07", folder)
    return folder


def _point(folder: Path, key: str, entry: str) -> None:
    info = json.loads((folder / SCENARIO_FILE).read_text())
    info["files"][key] = entry
    (folder / SCENARIO_FILE).write_text(json.dumps(info))


def test_scenario_files_stay_in_their_folder(scenario_copy: Path, tmp_path: Path) -> None:
    assert load_scenario(scenario_copy).num_frames > 0
    outside = tmp_path / "outside.parquet"  # a readable trajectory file, but not this scenario's
    shutil.copy(scenario_copy / TRAJECTORY_FILE, outside)
    for entry in ("../../outside.parquet", str(outside), "/etc/hostname", ""):
        _point(scenario_copy, "trajectories", entry)
        with pytest.raises(ScenarioError, match=r"scenario\.json \(files\.trajectories\)"):
            load_scenario(scenario_copy)
    _point(scenario_copy, "trajectories", "link.parquet")
    (scenario_copy / "link.parquet").symlink_to(outside)
    with pytest.raises(ScenarioError, match="leads out of"):
        load_scenario(scenario_copy)
    _point(scenario_copy, "trajectories", TRAJECTORY_FILE)
    _point(scenario_copy, "config", "../../../../etc/hostname")  # not read by load_scenario, still refused
    with pytest.raises(ScenarioError, match=r"files\.config"):
        load_scenario(scenario_copy)


def test_policy_weights_stay_in_their_folder(tmp_path: Path) -> None:
    from hdsumo.agents.common import WEIGHTS_FILE, load_policy
    from hdsumo.agents.gail import GAILPolicy
    from hdsumo.env.observation import OBS_DIM

    config = {"obs_dim": OBS_DIM, "hidden": [8], "activation": "tanh", "log_std_init": -1.0}
    norm = Normaliser(np.zeros(OBS_DIM, np.float32), np.ones(OBS_DIM, np.float32))
    mine = GAILPolicy(config, norm, ActionSpec()).save(tmp_path / "mine")
    other = GAILPolicy(config, norm, ActionSpec()).save(tmp_path / "other")
    assert load_policy(mine).algo == "gail"
    (mine / WEIGHTS_FILE).unlink()
    (mine / WEIGHTS_FILE).symlink_to(other / WEIGHTS_FILE)  # loadable weights, but someone else's file
    with pytest.raises(ValueError, match="leads out of"):
        load_policy(mine)


# ----------------------------------------------------------------------------------------- evaluations


def _brake(folder: Path) -> Path:
    return HardBrake({}, _identity(), ActionSpec()).save(folder)


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "hdsumo", *args], capture_output=True, text=True, timeout=240,
        env=os.environ | {"OMP_NUM_THREADS": "1"},
    )  # fmt: skip


def test_a_rerun_refuses_changed_policy_or_scenario_files(scenario_copy: Path, tmp_path: Path) -> None:
    root = scenario_copy.parent
    brake = _brake(tmp_path / "brake")
    config = _config(root, [brake], egos_per_recording=1)
    out = tmp_path / "out"
    evaluate(config, out)
    manifest = json.loads((out / "manifest.json").read_text())
    assert set(manifest["policies"][0]["files"]) == {"policy.json"}
    assert {"scenario.json", "trajectories.parquet"} <= set(manifest["scenarios"]["track_07"])
    assert evaluate(config, out).ran == 0  # same files: resumed

    kept = (brake / "policy.json").read_text()
    HardBrake({"other": 1}, _identity(), ActionSpec()).save(brake)  # another policy, same folder name
    with pytest.raises(EvaluationError, match=r"policy 'brake' made with other files: policy\.json"):
        evaluate(config, out)
    (brake / "policy.json").write_text(kept)
    info = json.loads((scenario_copy / "scenario.json").read_text())
    (scenario_copy / "scenario.json").write_text(json.dumps(info | {"note": "edited"}))
    with pytest.raises(EvaluationError, match=r"track_07 made from other scenario files: scenario\.json"):
        evaluate(config, out)


def test_failed_episodes_fail_the_command(nets: Path, tmp_path: Path) -> None:
    from hdsumo.agents.gail import GAILPolicy
    from hdsumo.env.observation import OBS_DIM

    config = {"obs_dim": OBS_DIM, "hidden": [8], "activation": "tanh", "log_std_init": -1.0}
    # a std of 1e-45 (finite, as JSON must be) makes every observation infinite, every action NaN
    tiny = Normaliser(np.zeros(OBS_DIM, np.float32), np.full(OBS_DIM, 1e-45, np.float32))
    policy = GAILPolicy(config, tiny, ActionSpec()).save(tmp_path / "nan")
    out = tmp_path / "out"
    res = _cli(
        "evaluate", "-p", str(policy), "-r", "7", "-n", "2", "--scenario-root", str(nets), "--out", str(out)
    )
    assert res.returncode == 1, res.stderr
    assert "2 episode(s) failed" in res.stderr and "nan: 2 episode(s) failed" in res.stderr
    assert "ValueError" in res.stderr and "Traceback" not in res.stderr
    errors = json.loads((out / "errors.json").read_text())
    assert errors["failed"] == 2 and {e["policy"] for e in errors["episodes"]} == {"nan"}


def test_one_evaluation_at_a_time_per_folder(nets: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    with (out / LOCK_FILE).open("a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # another evaluation writing here
        res = _cli("evaluate", "-r", "7", "-n", "1", "--scenario-root", str(nets), "--out", str(out))
        assert res.returncode == 2 and "in use by another evaluation" in res.stderr, res.stderr
        assert "Traceback" not in res.stderr and not (out / "manifest.json").exists()
    assert evaluate(_config(nets, [], egos_per_recording=1), out).ran == 1  # free again


@pytest.fixture
def interrupted(nets: Path, tmp_path: Path) -> Path:
    """A results folder with a finished Human part and a journal of 3 of 4 policy episodes."""
    out = tmp_path / "results"
    seen = []

    def stop(n: int, total: int) -> None:
        seen.append(n)
        if len(seen) == 4 + 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        evaluate(_config(nets, [_brake(tmp_path / "brake")], egos_per_recording=4), out, on_progress=stop)
    assert len(list((out / "episodes").glob("journal-*.jsonl"))) == 1
    return out


def _journal(out: Path) -> Path:
    (journal,) = (out / "episodes").glob("journal-*.jsonl")
    return journal


def test_only_a_cut_last_journal_line_is_ignored(interrupted: Path) -> None:
    journal = _journal(interrupted)
    lines = journal.read_text().splitlines()
    assert len(lines) == 3 and len(load_episodes(interrupted)) == 7
    journal.write_text("\n".join(lines) + "\n" + lines[2][:25])  # a crash while writing a 4th line
    assert len(load_episodes(interrupted)) == 7

    for bad, what in (("{not json", "corrupt"), ("[1, 2, 3]", "expected an"), ('{"a": 1}', "expected an")):
        journal.write_text("\n".join([lines[0], bad, lines[2]]) + "\n")
        with pytest.raises(ResultsError, match=rf"journal-.*\.jsonl, line 2: {what}"):
            load_episodes(interrupted)
        res = _cli("report", str(interrupted))
        assert res.returncode == 2 and "line 2" in res.stderr and "Traceback" not in res.stderr, res.stderr
        assert journal.read_text().splitlines()[2] == lines[2]  # nothing dropped from the file


def test_damaged_results_files_are_named(interrupted: Path) -> None:
    (part,) = (interrupted / "episodes").glob("part-*.parquet")
    data = part.read_bytes()
    part.write_bytes(data[: len(data) // 2])  # a copy cut short
    with pytest.raises(ResultsError, match=r"part-.*\.parquet: unreadable Parquet part"):
        load_episodes(interrupted)
    res = _cli("report", str(interrupted))
    assert res.returncode == 2 and part.name in res.stderr and "Traceback" not in res.stderr, res.stderr
    part.write_bytes(data)

    manifest = interrupted / "manifest.json"
    for text in ('{"seed": 0, "policies": ', "[]", '{"policies": [1]}'):
        manifest.write_text(text)
        res = _cli("report", str(interrupted))
        assert res.returncode == 2 and "manifest.json" in res.stderr and "Traceback" not in res.stderr
    with pytest.raises(ResultsError, match="manifest.json"):
        evaluate(_config(interrupted.parent, [], egos_per_recording=4), interrupted)


# ----------------------------------------------------------------------------------------- Ray


def test_a_local_ray_listens_on_loopback_only() -> None:
    pytest.importorskip("ray")
    from hdsumo.data.backends import ray_cluster

    with ray_cluster(1, None):
        addresses = listening(descendants(os.getpid()))
    assert addresses, "found none of Ray's sockets"
    mapped = [getattr(a, "ipv4_mapped", None) or a for a in addresses]  # ::ffff:127.0.0.1 is loopback
    assert all(a.is_loopback for a in mapped), addresses


def test_an_unreachable_ray_address_fails_fast(tmp_path: Path) -> None:
    pytest.importorskip("ray")
    with socket.socket() as s:  # a port nothing listens on
        s.bind(("127.0.0.1", 0))
        address = f"127.0.0.1:{s.getsockname()[1]}"
    t0 = time.monotonic()
    with pytest.raises(EvaluationError, match=f"--ray-address {address}: no Ray cluster answers"):
        evaluate(EvalConfig(recordings=(7,), backend="ray", ray_address=address), tmp_path / "out")
    assert time.monotonic() - t0 < 10
    assert not (tmp_path / "out").exists()  # nothing written


def test_a_rerun_appends_after_a_cut_line_cleanly(nets: Path, tmp_path: Path) -> None:
    config = _config(nets, [], egos_per_recording=4)  # the Human task only: 4 episodes
    out = tmp_path / "out"

    def stop_after(k: int):
        seen = []

        def stop(n: int, total: int) -> None:
            seen.append(n)
            if len(seen) == k:
                raise KeyboardInterrupt

        return stop

    with pytest.raises(KeyboardInterrupt):
        evaluate(config, out, on_progress=stop_after(2))
    journal = _journal(out)
    journal.write_bytes(journal.read_bytes()[:30])  # a crash while writing its first line
    assert len(load_episodes(out)) == 0
    with pytest.raises(KeyboardInterrupt):  # the same task again, into the same journal
        evaluate(config, out, on_progress=stop_after(1))
    assert len(load_episodes(out)) == 1


def test_run_files_sent_back_from_a_cluster_stay_in_their_folder(tmp_path: Path) -> None:
    from hdsumo.study.ray_training import TrainingJobError, folder_files, write_files

    run = tmp_path / "run"
    write_files(run, {"policy.json": b"{}", "tb/events": b"x"})
    assert folder_files(run) == {"policy.json": b"{}", "tb/events": b"x"}
    for name in ("../outside", ".", str(tmp_path / "abs"), "tb/../../outside"):
        with pytest.raises(TrainingJobError, match="inside|leads out"):
            write_files(run, {name: b"x"})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # nothing written beside it


# ----------------------------------------------------------------------------------------- policy.json sizes

# (id, edit of policy.json's dict, what the message names): fields that would ask torch for gigabytes or
# build a network the environment cannot feed; each is refused before any network is built
BAD_POLICY_FIELDS = [
    ("huge-layer", lambda m: m["config"].update(hidden=[1_000_000_000]), r"config\.hidden\[0\]"),
    ("many-layers", lambda m: m["config"].update(hidden=[8] * 1000), r"config\.hidden must hold"),
    ("layer-not-a-number", lambda m: m["config"].update(hidden=["8"]), r"config\.hidden\[0\]"),
    ("hidden-not-a-list", lambda m: m["config"].update(hidden=8), r"config\.hidden must be a list"),
    ("negative-obs-dim", lambda m: m["config"].update(obs_dim=-3), r"config\.obs_dim must be 46"),
    ("other-obs-dim", lambda m: m["config"].update(obs_dim=47), r"config\.obs_dim must be 46"),
    ("unknown-activation", lambda m: m["config"].update(activation="gelu"), r"config\.activation"),
    ("huge-seed", lambda m: m["config"].update(seed=2**70), r"config\.seed"),
    ("huge-interval", lambda m: m["config"].update(frames_per_action=10**9),
     "frames_per_action must be at most"),
    ("huge-grid", lambda m: m["action_spec"].update(action_type="discrete", discrete_acc_lon=[0.0] * 10**5),
     "discrete_acc_lon must hold 1 to 64"),
    ("short-normaliser", lambda m: m["normaliser"].update(mean=[0.0] * 3),
     "normaliser: mean and std must hold 46"),
]  # fmt: skip


@pytest.mark.parametrize(
    ("edit", "named"), [c[1:] for c in BAD_POLICY_FIELDS], ids=[c[0] for c in BAD_POLICY_FIELDS]
)
def test_policy_json_sizes_are_checked_before_building_a_network(tmp_path: Path, edit, named: str) -> None:
    from hdsumo.agents.common import load_policy

    folder = save_tiny_policy(tmp_path / "bc")
    edit_policy_json(edit)(folder)
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=named) as info:
        load_policy(folder)
    assert time.perf_counter() - t0 < 2.0  # refused, not built
    assert str(folder / "policy.json") in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("algo", "field", "value"),
    [("mdn-bc", "components", 10**6), ("gan", "noise_dim", 10**9), ("gan", "action_std", [1.0]),
     ("gail", "hidden", [10**9]), ("air-gail", "log_std_init", "big")],
)  # fmt: skip
def test_each_algorithms_policy_checks_its_own_fields(tmp_path: Path, algo: str, field: str, value) -> None:
    from hdsumo.agents.common import load_policy

    folder = save_tiny_policy(tmp_path / algo)
    extra = {"components": 2, "sigma_floor": 0.02, "stochastic_mode": "sample", "low_noise_scale": 0.1,
             "noise_dim": 4, "action_mean": [0.0, 0.0], "action_std": [1.0, 1.0],
             "log_std_init": -1.0}  # fmt: skip
    edit_policy_json(lambda m: (m.update(algo=algo), m["config"].update(extra | {field: value})))(folder)
    with pytest.raises(ValueError, match=rf"policy\.json: config\.{field}"):
        load_policy(folder)
