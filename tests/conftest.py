"""Shared fixtures: short synthetic highD recordings, generated once per test session with real SUMO; small
test policies and one plain evaluation of them.

The policies are small real :class:`Policy` subclasses (test-only algo names), saved with ``Policy.save``
and loaded by the evaluation through ``load_policy`` like trained ones; worker processes import this module
to have them registered.
"""

from __future__ import annotations

import os
import resource
import shutil
import signal
import subprocess
import sys
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hdsumo.agents.common import ActionSpec, Normaliser, Policy, register_policy
from hdsumo.converters.highd import load_recording, recording_files
from hdsumo.data.dataset import build_dataset
from hdsumo.data.synth import recording_plan, synthesize_recording
from hdsumo.env.observation import OBS_DIM
from hdsumo.eval.evaluate import EvalConfig, evaluate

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


# ------------------------------------------------------------------------------------------ evaluation

EGOS = 4  # egos per recording in the small runs
VOLATILE = ["wall_s"]  # columns that legitimately differ between two runs of the same episodes


def _identity() -> Normaliser:
    return Normaliser(np.zeros(OBS_DIM, np.float32), np.ones(OBS_DIM, np.float32))


@register_policy
class HardBrake(Policy):
    """Full braking, straight ahead: the replayed followers do not react, so they run into the ego."""

    algo = "test-hard-brake"

    def _act(self, obs: np.ndarray, deterministic: bool) -> np.ndarray:
        return np.tile(np.array([[-1.0, 0.0]], dtype=np.float32), (len(obs), 1))

    def _save_weights(self, directory: Path) -> None:
        pass

    def _load_weights(self, directory: Path) -> None:
        pass


@register_policy
class CrashingBrake(HardBrake):
    """:class:`HardBrake` whose worker process dies in its ``crash_at``-th episode while the file
    ``config["marker"]`` exists (the file is removed first, so that a rerun goes through)."""

    algo = "test-crashing-brake"
    crash_at = 3
    episodes = 0

    def seed(self, seed: int) -> None:
        CrashingBrake.episodes += 1

    def _act(self, obs: np.ndarray, deterministic: bool) -> np.ndarray:
        marker = Path(self.config["marker"])
        if CrashingBrake.episodes == self.crash_at and marker.exists():
            marker.unlink()
            os._exit(3)
        return super()._act(obs, deterministic)


@register_policy
class LogReplay(Policy):
    """The logged action of the nearest recorded observation (1-NN over one recording's expert pairs): on
    its own log an ego finds its own next action."""

    algo = "test-log-replay"

    def __init__(self, config, normaliser, action_spec) -> None:
        super().__init__(config, normaliser, action_spec)
        self.obs = np.zeros((0, OBS_DIM), np.float32)
        self.actions = np.zeros((0, 2), np.float32)

    def _act(self, obs: np.ndarray, deterministic: bool) -> np.ndarray:
        d = ((obs[:, None, :] - self.obs[None]) ** 2).sum(axis=2)
        return self.action_spec.to_env(self.actions[d.argmin(axis=1)])

    def _save_weights(self, directory: Path) -> None:
        np.savez(directory / "pairs.npz", obs=self.obs, actions=self.actions)

    def _load_weights(self, directory: Path) -> None:
        with np.load(directory / "pairs.npz") as z:
            self.obs, self.actions = z["obs"], z["actions"]


def save_tiny_policy(folder: Path) -> Path:
    """An untrained BC policy saved as `hdsumo train` saves one (evaluate loads it like any other)."""
    from hdsumo.agents.bc import BCConfig, BCPolicy

    config = asdict(BCConfig(hidden=(8,))) | {"obs_dim": OBS_DIM, "frames_per_action": 5, "seed": 0}
    ones = np.ones(OBS_DIM, dtype=np.float32)
    return BCPolicy(config, Normaliser(0 * ones, ones), ActionSpec()).save(folder)


@pytest.fixture(scope="session")
def policies(nets: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Saved test policies: ``brake`` and ``replay`` (its actions up to 10 m/s^2, never clipped)."""
    root = tmp_path_factory.mktemp("policies")
    brake = HardBrake({}, _identity(), ActionSpec()).save(root / "brake")
    data = build_dataset(["track_07"], root=nets)
    replay = LogReplay({}, _identity(), ActionSpec(max_acc_lon=10.0, max_acc_lat=10.0))
    replay.obs, replay.actions = data.obs, data.actions
    return {"brake": brake, "replay": replay.save(root / "replay")}


def _config(nets: Path, policies: list[Path], **kw) -> EvalConfig:
    kw.setdefault("egos_per_recording", EGOS)
    return EvalConfig(policies=tuple(map(str, policies)), recordings=(7,), scenario_root=str(nets), **kw)


def _stable(df: pd.DataFrame) -> pd.DataFrame:
    return df.drop(columns=VOLATILE).sort_values(["policy", "recording", "ego_id"]).reset_index(drop=True)


@pytest.fixture(scope="session")
def reference(
    nets: Path, policies: dict[str, Path], tmp_path_factory: pytest.TempPathFactory
) -> pd.DataFrame:
    """One plain run (one worker, in-process) of both policies and the Human baseline."""
    out = tmp_path_factory.mktemp("results") / "reference"
    result = evaluate(_config(nets, [policies["replay"], policies["brake"]]), out)
    assert result.failed == 0 and result.ran == 3 * EGOS
    return result.episodes


# ------------------------------------------------------------------------------------------ command line


def hdsumo_cli(
    *args: str, file_limit: int | None = None, timeout: float = 240
) -> subprocess.CompletedProcess:
    """``python -m hdsumo ARGS`` as a user runs it. With ``file_limit``, a write that would take any file
    the command (or SUMO, or ffmpeg) writes past that many bytes fails with a real ``OSError`` (EFBIG,
    RLIMIT_FSIZE), as on a full disk: SIGXFSZ, which would kill the process instead, is ignored."""

    def limit() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (file_limit, file_limit))

    return subprocess.run(
        [sys.executable, "-m", "hdsumo", *args], capture_output=True, text=True, timeout=timeout,
        env=os.environ | {"OMP_NUM_THREADS": "1"}, preexec_fn=limit if file_limit is not None else None,
    )  # fmt: skip


# ------------------------------------------------------------------------------------------ plugins

REPO = Path(__file__).resolve().parents[1]


def install_distribution(
    site: Path, name: str, entry_points: dict[str, str], modules: dict[str, str] | None = None
) -> Path:
    """Install a distribution ``name`` 0.1 into the folder ``site`` as pip would lay it out: its modules
    (module name -> source) and ``NAME-0.1.dist-info/`` with METADATA and the ``hdsumo.drivers`` entry
    points (name -> value), which is what importlib.metadata reads. Returns ``site``, for PYTHONPATH."""
    site.mkdir(parents=True, exist_ok=True)
    for module, source in (modules or {}).items():
        (site / f"{module}.py").write_text(source)
    info = site / f"{name.replace('-', '_')}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1\n")
    lines = "".join(f"{k} = {v}\n" for k, v in entry_points.items())
    (info / "entry_points.txt").write_text(f"[hdsumo.drivers]\n{lines}")
    return site


def with_pythonpath(*sites: Path) -> dict[str, str]:
    """This process's environment with ``sites`` on PYTHONPATH (the CLI's subprocesses and their workers
    see the distributions installed there)."""
    return os.environ | {"PYTHONPATH": os.pathsep.join(map(str, sites)), "OMP_NUM_THREADS": "1"}


def guide_driver() -> str:
    """The example driver of docs/drivers.md (its first Python block): tested as written there."""
    text = (REPO / "docs" / "drivers.md").read_text()
    return text.split("```python\n", 1)[1].split("```", 1)[0]
