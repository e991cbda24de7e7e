"""The command line as a user meets it: help texts, version, and `hdsumo synth`."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from hdsumo.converters.highd import load_recording


def hdsumo(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "hdsumo", *args], capture_output=True, text=True, cwd=cwd, check=False
    )


@pytest.mark.parametrize("command", ["synth", "convert", "replay"])
def test_help_texts(command: str) -> None:
    proc = hdsumo(command, "--help")
    assert proc.returncode == 0 and "Usage" in proc.stdout and len(proc.stdout.splitlines()) > 8


def test_top_level_help_and_version() -> None:
    proc = hdsumo("--help")
    assert proc.returncode == 0 and all(c in proc.stdout for c in ("synth", "convert", "replay"))
    assert hdsumo("--version").stdout.startswith("hdsumo ")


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
