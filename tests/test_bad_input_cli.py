"""Malformed inputs through the command line: exit status 2, the file named, no traceback, nothing written.

The tables of corruptions are the ones the readers' own tests use (highD files, scenario folders, policy
folders); here each goes through the command a user would run.
"""

from __future__ import annotations

import json
import shutil
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from typer.testing import CliRunner

from conftest import save_tiny_policy
from hdsumo.cli import app
from helpers import BAD_BYTES, BAD_CELLS, BAD_POLICIES, BAD_SCENARIOS, column, corrupt_bytes, edit_csv


def _run(*args: str) -> str:
    """Run ``hdsumo ARGS`` in this process; assert the contract of a refused input; return its output."""
    result = CliRunner().invoke(app, list(args))
    assert isinstance(result.exception, SystemExit), result.exception  # not an uncaught exception
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    return result.output


def _files_under(folder: Path) -> list[Path]:
    return [p for p in folder.rglob("*") if p.is_file()] if folder.exists() else []


def _poison_cell(name: str, row: int, value) -> Callable[[dict[str, Path]], None]:
    def poison(files: dict[str, Path]) -> None:
        def change(rows):
            i = column(rows, name)
            rows[row][i] = value(rows[row][i]) if callable(value) else value

        edit_csv(files["tracks"], change)

    return poison


CSV_CASES = [
    pytest.param(kind, _poison_cell(name, row, value), id=f"{name}={str(value)[:10]}")
    for kind, name, row, value, _ in BAD_CELLS
] + [
    pytest.param(kind, lambda files, k=kind, n=line, b=raw: corrupt_bytes(files[k], n, b), id=f"bytes-{kind}")
    for kind, line, raw in BAD_BYTES
]


@pytest.mark.parametrize(("kind", "corrupt"), CSV_CASES)
def test_convert_refuses_malformed_csv(recording_copy, tmp_path: Path, kind: str, corrupt) -> None:
    folder, files = recording_copy()
    corrupt(files)
    out = tmp_path / "nets"
    output = _run("convert", "7", "--highd-dir", str(folder), "--scenario-root", str(out))
    assert files[kind].name in output
    assert _files_under(out) == [] and not any(out.glob(".track_07*"))


@pytest.fixture
def bad_scenario_root(nets: Path, tmp_path: Path) -> Callable[[Callable[[Path], None]], Path]:
    def make(corrupt: Callable[[Path], None]) -> Path:
        root = tmp_path / "nets"
        shutil.copytree(nets / "track_07", root / "track_07")
        corrupt(root / "track_07")
        return root

    return make


@pytest.mark.parametrize(
    ("corrupt", "file"), [c[1:3] for c in BAD_SCENARIOS], ids=[c[0] for c in BAD_SCENARIOS]
)
def test_replay_and_evaluate_refuse_a_scenario_that_disagrees_with_itself(
    bad_scenario_root, tmp_path: Path, corrupt, file: str
) -> None:
    root = bad_scenario_root(corrupt)
    assert file in _run("replay", "track_07", "--scenario-root", str(root))
    results = tmp_path / "results"
    assert file in _run("evaluate", "-r", "7", "-n", "1", "--scenario-root", str(root), "--out", str(results))
    assert not results.exists()


@pytest.mark.parametrize(
    ("corrupt", "file"), [c[1:3] for c in BAD_POLICIES], ids=[c[0] for c in BAD_POLICIES]
)
def test_evaluate_refuses_a_corrupt_policy(tmp_path: Path, corrupt, file: str) -> None:
    policy = save_tiny_policy(tmp_path / "bc")
    corrupt(policy)
    results = tmp_path / "results"
    output = _run(
        "evaluate", "-p", str(policy), "-r", "7", "--scenario-root", str(tmp_path), "--out", str(results)
    )
    assert str(policy / file) in output.replace("\n", "")
    assert not results.exists()


# ------------------------------------------------------------------------------------------ bounds

HUGE = str(10**9)


def _refused_at_once(tmp_path: Path, named: str, *args: str, env: dict[str, str] | None = None) -> None:
    """``hdsumo ARGS`` (run in ``tmp_path``) is refused before any work: exit status 2, one line naming
    ``named``, within seconds (no SUMO started, no memory asked for), and nothing written."""
    t0 = time.perf_counter()
    result = CliRunner().invoke(app, list(args), env=env)
    assert time.perf_counter() - t0 < 10.0
    assert isinstance(result.exception, SystemExit), result.exception
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and named in lines[0], result.output
    assert "Traceback" not in result.output
    assert _files_under(tmp_path) == []


@pytest.mark.parametrize(
    ("named", "args"),
    [
        ("rollouts", ["--rollouts", HUGE]),
        ("rollouts", ["--rollouts", HUGE, "--constant-velocity"]),  # not even the reference is saved
        ("egos_per_recording", ["--egos-per-recording", HUGE]),
        ("egos_at_once", ["--egos-at-once", HUGE]),
        ("workers", ["--workers", HUGE]),
        ("videos", ["--videos", HUGE]),
        ("not a recording id", ["--recordings", "7" * 5000]),
        ("not a recording id", ["--recordings", "1-100"]),
    ],
    ids=lambda v: v if isinstance(v, str) else "-".join(a[:12] for a in v),
)
def test_evaluate_bounds(tmp_path: Path, named: str, args: list[str]) -> None:
    out = tmp_path / "results"
    _refused_at_once(
        tmp_path, named, "evaluate", "-r", "7", *args, "--scenario-root", str(tmp_path), "-o", str(out)
    )


@pytest.mark.parametrize(
    ("named", "args"),
    [
        ("epochs", ["--algo", "bc", "--epochs", HUGE]),
        ("timesteps", ["--algo", "gail", "--timesteps", str(10**12)]),
        ("n_envs", ["--algo", "gail", "--workers", HUGE]),
        ("val_episodes", ["--algo", "bc", "--val-episodes", HUGE]),
    ],
    ids=lambda v: v if isinstance(v, str) else v[1] + "-" + v[2],
)
def test_train_bounds(tmp_path: Path, named: str, args: list[str]) -> None:
    out = tmp_path / "run"
    _refused_at_once(tmp_path, named, "train", *args, "--scenario-root", str(tmp_path), "-o", str(out))


@pytest.mark.parametrize(
    ("named", "config"),
    [
        ("hidden[0]", {"algo": {"hidden": [10**9]}}),
        ("batch_size", {"algo": {"batch_size": 10**12}}),
        ("lr", {"algo": {"lr": "fast"}}),  # a wrong type, compared with its bound
        ("threads", {"run": {"threads": 10**6}}),
    ],
    ids=lambda v: v if isinstance(v, str) else json.dumps(v)[:30],
)
def test_train_config_file_bounds(tmp_path: Path, named: str, config: dict) -> None:
    config_file = tmp_path.parent / f"{tmp_path.name}-config.json"  # outside tmp_path, which stays empty
    config_file.write_text(json.dumps(config))
    out = tmp_path / "run"
    args = [
        "train",
        "--algo",
        "bc",
        "--config",
        str(config_file),
        "--scenario-root",
        str(tmp_path),
        "-o",
        str(out),
    ]
    _refused_at_once(tmp_path, named, *args)


def test_synth_and_builtin_durations_are_bounded(tmp_path: Path) -> None:
    _refused_at_once(
        tmp_path, "--duration", "synth", "-r", "7", "--duration", "1e12", "-o", str(tmp_path / "d")
    )
    for value in ("1e12", "nan", "-5", "soon"):
        env = {"HDSUMO_BUILTIN_DURATION": value}
        _refused_at_once(
            tmp_path, "HDSUMO_BUILTIN_DURATION", "convert", "7", "--scenario-root", str(tmp_path), env=env
        )
