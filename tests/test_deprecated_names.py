"""Python names that moved in 0.2 still answer for one release, with a DeprecationWarning naming the new."""

from __future__ import annotations

import importlib
from pathlib import Path

import pytest

from hdsumo.converters.scenario import load_scenario

MOVED = [  # (old module, name, new module)
    ("hdsumo.env", "register_envs", "hdsumo"),
    ("hdsumo.evaluate", "recorded_pairs", "hdsumo.human"),
    ("hdsumo.evaluate", "INPUTS_CACHE", "hdsumo.backends"),
    ("hdsumo.evaluate", "RAY_CONNECT_TIMEOUT_S", "hdsumo.backends"),
    ("hdsumo.evaluate", "RAY_RETRIES", "hdsumo.backends"),
    ("hdsumo.evaluate", "REQUIRED", "hdsumo.results"),
    ("hdsumo.replay", "VEHICLE_TYPES", "hdsumo.sumo_setup"),
    ("hdsumo.replay", "GUI_COLOURS", "hdsumo.sumo_setup"),
    ("hdsumo.replay", "GUI_WINDOW", "hdsumo.sumo_setup"),
]


@pytest.mark.parametrize(("old", "name", "new"), MOVED, ids=[f"{m}.{n}" for m, n, _ in MOVED])
def test_a_moved_name_is_the_new_one_and_warns(old: str, name: str, new: str) -> None:
    with pytest.warns(DeprecationWarning, match=rf"{old}\.{name} is deprecated, use {new}\.{name}; .* 0\.3"):
        value = getattr(importlib.import_module(old), name)
    assert value is getattr(importlib.import_module(new), name)


def test_the_warning_points_at_the_line_that_names_the_old_name() -> None:
    with pytest.warns(DeprecationWarning) as caught:
        from hdsumo.env import register_envs  # noqa: F401
    assert caught[0].filename == __file__


def test_unknown_names_still_raise_attribute_error() -> None:
    for module in {old for old, _, _ in MOVED}:
        with pytest.raises(AttributeError, match="no_such_name"):
            _ = importlib.import_module(module).no_such_name


def test_geometry_road_of_is_scenario_road(nets: Path) -> None:
    from hdsumo.geometry import road_of

    scenario = load_scenario("track_07", nets)
    new = r"hdsumo\.converters\.scenario\.Scenario\.road;"
    with pytest.warns(DeprecationWarning, match=rf"hdsumo\.geometry\.road_of is deprecated, use {new}"):
        road = road_of(scenario, 2, (0.0, 400.0))
    assert repr(road) == repr(scenario.road(2, (0.0, 400.0)))
