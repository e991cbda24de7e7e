"""Python names that moved in 0.2 still answer for one release, with a DeprecationWarning naming the new."""

from __future__ import annotations

import importlib
import re
import subprocess
import sys
from pathlib import Path

import pytest

from hdsumo.datatypes.scenario import load_scenario

MOVED = [  # (old module, name, new module, the release that removes the old name)
    ("hdsumo.env", "register_envs", "hdsumo", "0.3"),
    ("hdsumo.sim.replay", "VEHICLE_TYPES", "hdsumo.sim.sumo_setup", "0.3"),
    ("hdsumo.sim.replay", "GUI_COLOURS", "hdsumo.sim.sumo_setup", "0.3"),
    ("hdsumo.sim.replay", "GUI_WINDOW", "hdsumo.sim.sumo_setup", "0.3"),
    # 0.2's moves out of hdsumo.evaluate go through the same shim as 0.3's: one release more
    ("hdsumo.eval.evaluate", "recorded_pairs", "hdsumo.eval.human", "0.4"),
    ("hdsumo.eval.evaluate", "INPUTS_CACHE", "hdsumo.data.backends", "0.4"),
    ("hdsumo.eval.evaluate", "RAY_CONNECT_TIMEOUT_S", "hdsumo.data.backends", "0.4"),
    ("hdsumo.eval.evaluate", "RAY_RETRIES", "hdsumo.data.backends", "0.4"),
    ("hdsumo.eval.evaluate", "REQUIRED", "hdsumo.eval.results", "0.4"),
    # 0.3: the layer folders
    ("hdsumo.env.collision", "Others", "hdsumo.datatypes.road_log", "0.4"),
    ("hdsumo.env.collision", "OTHERS_COLUMNS", "hdsumo.datatypes.road_log", "0.4"),
    ("hdsumo.env.collision", "half_extents", "hdsumo.datatypes.geometry", "0.4"),
    ("hdsumo.converters.scenario", "load_scenario", "hdsumo.datatypes.scenario", "0.4"),
    ("hdsumo.converters.scenario", "Scenario", "hdsumo.datatypes.scenario", "0.4"),
    ("hdsumo.converters.scenario", "ScenarioError", "hdsumo.datatypes.scenario", "0.4"),
    ("hdsumo.converters.network", "route_id", "hdsumo.datatypes.scenario", "0.4"),
    ("hdsumo.converters.highd", "check_recording_ids", "hdsumo.datatypes.scenario", "0.4"),
    ("hdsumo.eval.results", "fingerprint", "hdsumo.common.paths", "0.4"),
    ("hdsumo.eval.results", "scenario_files", "hdsumo.datatypes.scenario", "0.4"),
    ("hdsumo.study.paper_table", "SEED_LABEL", "hdsumo.eval.results", "0.4"),
    ("hdsumo.agents.constant", "save_reference", "hdsumo.eval.evaluate", "0.4"),
    ("hdsumo.eval.metrics", "episode_record", "hdsumo.eval.episodes", "0.4"),
    ("hdsumo.study.experiment", "load_protocol", "hdsumo.study.protocol", "0.4"),
    ("hdsumo.study.experiment", "TRAFFIC_MODES", "hdsumo.env.config", "0.4"),
    ("hdsumo.agents.common", "check_device", "hdsumo.agents.nets", "0.4"),
    ("hdsumo.eval.evaluate", "MAX_WORKERS", "hdsumo.eval.plan", "0.4"),
]


@pytest.mark.parametrize(("old", "name", "new", "gone"), MOVED, ids=[f"{m}.{n}" for m, n, _, _ in MOVED])
def test_a_moved_name_is_the_new_one_and_warns(old: str, name: str, new: str, gone: str) -> None:
    removed = rf"{old}\.{name} will be removed in {re.escape(gone)}$"
    with pytest.warns(
        DeprecationWarning, match=rf"{old}\.{name} is deprecated, use {new}\.{name}; {removed}"
    ):
        value = getattr(importlib.import_module(old), name)
    assert value is getattr(importlib.import_module(new), name)


def test_the_warning_points_at_the_line_that_names_the_old_name() -> None:
    with pytest.warns(DeprecationWarning) as caught:
        from hdsumo.env import register_envs  # noqa: F401
    assert caught[0].filename == __file__


def test_unknown_names_still_raise_attribute_error() -> None:
    for module in {old for old, _, _, _ in MOVED}:
        with pytest.raises(AttributeError, match="no_such_name"):
            _ = importlib.import_module(module).no_such_name


def test_geometry_road_of_is_scenario_road(nets: Path) -> None:
    from hdsumo.datatypes.geometry import road_of

    scenario = load_scenario("track_07", nets)
    new = r"hdsumo\.datatypes\.scenario\.Scenario\.road;"
    with pytest.warns(
        DeprecationWarning, match=rf"hdsumo\.datatypes\.geometry\.road_of is deprecated, use {new}"
    ):
        road = road_of(scenario, 2, (0.0, 400.0))
    assert repr(road) == repr(scenario.road(2, (0.0, 400.0)))


@pytest.mark.parametrize("old", ["hdsumo.replay", "hdsumo.metrics", "hdsumo.synth", "hdsumo.results"])
def test_a_module_that_moved_into_a_layer_imports_by_its_old_name_with_a_warning(old: str) -> None:
    from hdsumo.common.deprecation import MOVED_MODULES

    code = (
        "import importlib, sys, warnings\n"
        "warnings.simplefilter('error')\n"
        f"try:\n    importlib.import_module({old!r})\nexcept DeprecationWarning as w:\n    print(w)\n"
        "warnings.simplefilter('ignore')\n"
        f"print(importlib.import_module({old!r}).__name__)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    package = next(o for o in MOVED_MODULES if old == o or old.startswith(o + "."))
    new = MOVED_MODULES[package] + old[len(package) :]
    warning = f"module {old} is deprecated, use {new}; the old name will be removed in 0.4"
    assert out.splitlines() == [warning, new]
