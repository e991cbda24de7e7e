"""Shared fixtures: short synthetic highD recordings, generated once per test session with real SUMO."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from hdsumo.converters.highd import load_recording, recording_files
from hdsumo.synth import recording_plan, synthesize_recording

SHORT_DURATION = 40.0  # [s]: a few hundred vehicles' worth of frames; enough for geometry and format checks


def first_recording_with(lanes: int) -> int:
    """The smallest built-in recording id whose location has ``lanes`` lanes per direction."""
    for rid in range(1, 61):
        if len(recording_plan(rid).location.upper_lane_widths) == lanes:
            return rid
    raise LookupError(f"no built-in location with {lanes} lanes")


@pytest.fixture(scope="session", autouse=True)
def _private_cache(tmp_path_factory: pytest.TempPathFactory) -> None:
    """Keep built-in recordings that tests generate out of the user's cache."""
    mp = pytest.MonkeyPatch()
    mp.setenv("HDSUMO_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))
    mp.setenv("HDSUMO_BUILTIN_DURATION", "20")
    mp.delenv("HDSUMO_HIGHD_DIR", raising=False)
    yield
    mp.undo()


@pytest.fixture(scope="session")
def highd_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A highD-like download root (``<root>/data/NN_*.csv``) with a 3+3 (07) and a 2+2 recording."""
    root = tmp_path_factory.mktemp("highd")
    data = root / "data"
    for rid in sorted({7, first_recording_with(2)}):
        synthesize_recording(rid, data, duration=SHORT_DURATION)
    return root


@pytest.fixture
def recording_copy(highd_dir: Path, tmp_path: Path):
    """Copy one recording's files into a fresh folder (to corrupt them); returns (folder, files)."""

    def copy(rid: int = 7) -> tuple[Path, dict[str, Path]]:
        files = recording_files(tmp_path, rid)
        for kind, src in recording_files(highd_dir / "data", rid).items():
            shutil.copy(src, files[kind])
        return tmp_path, files

    return copy


@pytest.fixture(scope="session")
def nets(highd_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Scenario root with track_07 converted from the short recording."""
    from hdsumo.converters.scenario import convert_recording

    root = tmp_path_factory.mktemp("sumo_nets")
    convert_recording(load_recording(highd_dir, 7), root)
    return root
