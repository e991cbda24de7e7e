"""Files that travel between people (scenario folders, policies, results folders): nothing they name is
followed out of their folder, and a damaged or concurrent results folder is refused by name."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from hdsumo.converters.scenario import SCENARIO_FILE, TRAJECTORY_FILE, ScenarioError, load_scenario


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
    from hdsumo.agents.common import WEIGHTS_FILE, ActionSpec, Normaliser, load_policy
    from hdsumo.agents.gail import GAILPolicy
    from hdsumo.observation import OBS_DIM

    config = {"obs_dim": OBS_DIM, "hidden": [8], "activation": "tanh", "log_std_init": -1.0}
    norm = Normaliser(np.zeros(OBS_DIM, np.float32), np.ones(OBS_DIM, np.float32))
    mine = GAILPolicy(config, norm, ActionSpec()).save(tmp_path / "mine")
    other = GAILPolicy(config, norm, ActionSpec()).save(tmp_path / "other")
    assert load_policy(mine).algo == "gail"
    (mine / WEIGHTS_FILE).unlink()
    (mine / WEIGHTS_FILE).symlink_to(other / WEIGHTS_FILE)  # loadable weights, but someone else's file
    with pytest.raises(ValueError, match="leads out of"):
        load_policy(mine)
