"""The comparison report: the paper-style table in Markdown/CSV/JSON, its figures, several runs merged, and
the ``hdsumo evaluate`` / ``hdsumo report`` entry points."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from conftest import EGOS, _config
from hdsumo.cli import app
from hdsumo.data.synth import SYNTH_FORMAT_VERSION
from hdsumo.eval.evaluate import evaluate
from hdsumo.eval.metrics import HUMAN, TABLE_ROWS, summary_table
from hdsumo.study.report import BROKEN_RATE, ReportError, write_report


@pytest.fixture(scope="module")
def run(nets: Path, policies: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> Path:  # noqa: F811
    out = tmp_path_factory.mktemp("report") / "run"
    evaluate(_config(nets, [policies["replay"], policies["brake"]]), out)
    return out


def test_table_and_figures(run: Path, tmp_path: Path) -> None:
    files = write_report([run], tmp_path / "rep")
    names = {f.name for f in files}
    assert {"report.md", "comparison.csv", "comparison.json", "per_recording.csv"} <= names
    md = (tmp_path / "rep" / "report.md").read_text()
    assert "| metric | unit | Human | replay | brake |" in md
    assert f"Data: synthetic recordings of hdsumo.data.synth version {SYNTH_FORMAT_VERSION}." in md
    table = pd.read_csv(tmp_path / "rep" / "comparison.csv", index_col="metric")
    assert list(table.index) == list(TABLE_ROWS) and list(table.columns) == ["unit", HUMAN, "replay", "brake"]
    episodes = pd.concat([pd.read_parquet(p) for p in sorted((run / "episodes").glob("*.parquet"))])
    summary = summary_table(episodes).set_index("policy")
    data = json.loads((tmp_path / "rep" / "comparison.json").read_text())["table"]
    for policy in (HUMAN, "replay", "brake"):
        assert data[policy]["episodes"] == EGOS
        assert data[policy]["speed_mean"] == pytest.approx(summary.loc[policy, "speed_mean"])
        assert table.loc["collisions", policy] == summary.loc[policy, "collisions"]
    for png in (f for f in files if f.suffix == ".png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000, png


def test_a_broken_column_is_flagged_and_a_good_one_is_not(run: Path, tmp_path: Path) -> None:
    # the hard-braking ego is run into by the log-replayed followers, which cannot see it
    warned: list[str] = []
    write_report([run], tmp_path / "rep", warn=warned.append)
    data = json.loads((tmp_path / "rep" / "comparison.json").read_text())
    assert data["table"]["brake"]["collision_rate"] > BROKEN_RATE, "the fixture no longer collides"
    assert data["table"]["replay"]["collision_rate"] <= BROKEN_RATE
    assert [(f["column"], f["metric"]) for f in data["flags"]] == [("brake", "collision_rate")]
    flag = data["flags"][0]
    assert flag["threshold"] == BROKEN_RATE and flag["rate"] == data["table"]["brake"]["collision_rate"]
    assert warned == [flag["message"]] and "a broken run, not a result" in flag["message"]
    md = (tmp_path / "rep" / "report.md").read_text()
    head = md.split("## ")[0]  # before the first table
    assert f"**Warning:** {flag['message']}" in head and head.count("**Warning:**") == 1
    res = CliRunner().invoke(app, ["report", str(run), "--out", str(tmp_path / "cli")])
    assert res.exit_code == 0 and f"warning: {flag['message']}" in res.stderr, res.output


def test_several_runs_are_merged(run: Path, nets: Path, policies, tmp_path: Path) -> None:  # noqa: F811
    # another run: the same replay policy (its Human rows repeat), and a different folder named "brake"
    other = tmp_path / "other" / "brake"
    other.parent.mkdir()
    import shutil

    shutil.copytree(policies["brake"], other)
    second = tmp_path / "second"
    evaluate(_config(nets, [policies["replay"], other]), second)
    write_report([run, second], tmp_path / "rep")
    table = pd.read_csv(tmp_path / "rep" / "comparison.csv", index_col="metric")
    assert list(table.columns) == ["unit", HUMAN, "replay", "brake", "brake (second)"]
    assert table.loc["episodes", HUMAN] == EGOS and table.loc["episodes", "replay"] == EGOS


def test_one_policy_in_two_traffic_modes_is_two_columns(
    run: Path,
    nets: Path,
    policies,  # noqa: F811
    tmp_path: Path,
) -> None:
    reactive = tmp_path / "reactive"
    evaluate(_config(nets, [policies["replay"], policies["brake"]], traffic="reactive"), reactive)
    write_report([run, reactive], tmp_path / "rep")
    table = pd.read_csv(tmp_path / "rep" / "comparison.csv", index_col="metric")
    assert list(table.columns) == [
        "unit", HUMAN, "replay (traffic=replay)", "brake (traffic=replay)",
        "replay (traffic=reactive)", "brake (traffic=reactive)",
    ]  # fmt: skip
    # every column keeps all of its own episodes (none dropped as a duplicate of the other folder's)
    assert (table.loc["episodes"].drop("unit").astype(float) == EGOS).all()
    md = (tmp_path / "rep" / "report.md").read_text()
    assert "### run: traffic replay" in md and "### reactive: traffic reactive" in md


def test_report_refuses_a_folder_without_results(tmp_path: Path) -> None:
    with pytest.raises(ReportError, match="not a results folder"):
        write_report([tmp_path])


def test_cli_evaluate_and_report(nets: Path, tmp_path: Path) -> None:
    """The real entry point, as a subprocess: the Human baseline of two egos, then its report."""
    out = tmp_path / "human"
    cmd = [
        sys.executable,
        "-m",
        "hdsumo",
        "evaluate",
        "-r",
        "7",
        "--scenario-root",
        str(nets),
        "-n",
        "2",
        "-o",
        str(out),
    ]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "2 episodes run" in done.stdout and (out / "summary.csv").is_file()
    done = subprocess.run(
        [sys.executable, "-m", "hdsumo", "report", str(out)], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    assert (out / "report" / "report.md").is_file()


def test_cli_with_a_policy_and_bad_input(nets: Path, policies, tmp_path: Path) -> None:  # noqa: F811
    runner = CliRunner()
    out = tmp_path / "cli"
    args = [
        "evaluate",
        "-p",
        str(policies["brake"]),
        "-r",
        "7",
        "--scenario-root",
        str(nets),
        "-n",
        "1",
        "-o",
        str(out),
    ]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    assert "2 episodes run" in res.output and "brake" in res.output
    res = runner.invoke(app, [*args[:-2], "-o", str(out), "--seed", "3"])  # other settings, same folder
    assert res.exit_code == 2 and "seed" in res.output
    for bad in (["evaluate", "-r", "0"], ["evaluate", "-p", str(tmp_path), "-r", "7"],
                ["evaluate", "--backend", "spark", "-r", "7"], ["report", str(tmp_path)]):  # fmt: skip
        res = runner.invoke(app, bad)
        assert res.exit_code == 2 and "error" in res.output and "Traceback" not in res.output, (
            bad,
            res.output,
        )


def test_labels_name_the_settings_that_fix_what_episodes_mean() -> None:
    from hdsumo.eval.results import FIXED_SETTINGS
    from hdsumo.study.report import SETTINGS

    assert sorted(SETTINGS) == sorted(FIXED_SETTINGS)
