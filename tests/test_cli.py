"""The command line as a user meets it (`python -m hdsumo`): help texts, version, and `hdsumo synth`."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from hdsumo import __version__
from hdsumo.converters.highd import load_recording


def hdsumo(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "hdsumo", *args], capture_output=True, text=True, cwd=cwd, check=False
    )


@pytest.mark.parametrize("command", ["synth", "convert", "replay"])
def test_help_texts(command: str) -> None:
    proc = hdsumo(command, "--help")
    assert proc.returncode == 0 and f"Usage: hdsumo {command}" in proc.stdout, proc.stderr
    assert len(proc.stdout.splitlines()) > 8


def test_top_level_help_and_version() -> None:
    proc = hdsumo("--help")
    assert proc.returncode == 0 and all(c in proc.stdout for c in ("synth", "convert", "replay"))
    proc = hdsumo("--version")
    assert proc.returncode == 0 and proc.stdout.strip() == f"hdsumo {__version__}", proc.stderr


def test_synth_writes_valid_recordings(tmp_path: Path) -> None:
    proc = hdsumo("synth", "--recordings", "7,12", "--out", str(tmp_path), "--duration", "10")
    assert proc.returncode == 0, proc.stderr
    for rid in (7, 12):
        rec = load_recording(tmp_path, rid)
        assert rec.meta.duration == pytest.approx(10.0, abs=0.05)
        assert (tmp_path / f"{rid:02d}_highway.png").is_file()


def test_synth_bad_arguments(tmp_path: Path) -> None:
    proc = hdsumo("synth", "--recordings", "1-x", "--out", str(tmp_path))
    assert proc.returncode == 2 and "--recordings" in proc.stderr and "Traceback" not in proc.stderr
    proc = hdsumo("synth", "--recordings", "7", "--duration", "-3", "--out", str(tmp_path))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert not any(tmp_path.iterdir())


# ---------------------------------------------------------- options renamed in 0.2, kept for one release


def _deprecation(old: str) -> str:
    return f"warning: {old} is deprecated, use --scenario-root; {old} will be removed in 0.3"


def test_convert_out_is_a_deprecated_alias_of_scenario_root(highd_dir: Path, tmp_path: Path) -> None:
    nets = str(tmp_path / "nets")
    proc = hdsumo("convert", "7", "--highd-dir", str(highd_dir), "--out", nets, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "nets" / "track_07" / "scenario.json").is_file()
    assert not (tmp_path / "sumo_nets").exists()
    assert proc.stderr.splitlines().count(_deprecation("--out")) == 1


def test_convert_refuses_out_beside_scenario_root(highd_dir: Path, tmp_path: Path) -> None:
    proc = hdsumo(
        "convert", "7", "--highd-dir", str(highd_dir), "--out", str(tmp_path / "a"),
        "--scenario-root", str(tmp_path / "b"), cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 2 and "not both" in proc.stderr and "Traceback" not in proc.stderr
    assert not any(tmp_path.iterdir())


def test_replay_root_is_a_deprecated_alias_of_scenario_root(nets: Path, tmp_path: Path) -> None:
    proc = hdsumo("replay", "track_07", "--root", str(nets), "--end", "1", cwd=tmp_path)
    assert proc.returncode == 0 and proc.stdout.startswith("track_07: "), proc.stderr
    assert proc.stderr.splitlines().count(_deprecation("--root")) == 1


def test_evaluate_root_is_a_deprecated_alias_of_scenario_root(nets: Path, tmp_path: Path) -> None:
    results = tmp_path / "results"
    proc = hdsumo("evaluate", "-r", "7", "-n", "1", "--root", str(nets), "--out", str(results), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (results / "manifest.json").is_file() and not (tmp_path / "sumo_nets").exists()
    assert proc.stderr.splitlines().count(_deprecation("--root")) == 1


def test_experiment_root_is_a_deprecated_alias_of_scenario_root(tmp_path: Path) -> None:
    """The alias is taken and warned about before the protocol is read; both names at once are refused."""
    missing = str(tmp_path / "missing.toml")
    proc = hdsumo("experiment", missing, "--root", str(tmp_path / "nets"), cwd=tmp_path)
    assert proc.returncode == 2 and proc.stderr.splitlines()[0] == _deprecation("--root"), proc.stderr
    both = hdsumo("experiment", missing, "--root", "a", "--scenario-root", "b", cwd=tmp_path)
    assert both.returncode == 2 and "not both" in both.stderr and "Traceback" not in both.stderr
