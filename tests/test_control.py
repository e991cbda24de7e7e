"""The control config: one mapping of actions to accelerations, its validation, and the decision rule."""

from __future__ import annotations

from dataclasses import asdict, replace

import numpy as np
import pytest

from hdsumo.env import EnvConfig
from hdsumo.env.control import ControlConfig, decision_frames


def test_single_and_batched_mappings_agree() -> None:
    rng = np.random.default_rng(0)
    continuous = ControlConfig()
    actions = rng.uniform(-1.5, 1.5, size=(50, 2))  # some beyond the range: clipped alike
    batch = continuous.from_env(actions)
    for a, acc in zip(actions, batch, strict=True):
        np.testing.assert_allclose(continuous.to_acceleration(a), acc, rtol=1e-6)
    discrete = ControlConfig("discrete")
    for i in range(discrete.n_discrete):
        assert discrete.to_acceleration(i) == tuple(discrete.grid()[i])
        assert discrete.to_env(discrete.grid()[i][None])[0] == i  # every cell snaps to itself
    assert discrete.action_space().n == discrete.n_discrete == 18
    assert continuous.action_space().shape == (2,)


@pytest.mark.parametrize(
    ("control", "action", "pattern"),
    [
        (ControlConfig(), [0.0], r"shape \(2,\)"),
        (ControlConfig(), [np.nan, 0.0], "finite"),
        (ControlConfig("discrete"), 18, r"integer in \[0, 18\)"),
        (ControlConfig("discrete"), 1.0, "integer"),
    ],
)
def test_malformed_actions_are_refused(control: ControlConfig, action, pattern: str) -> None:
    with pytest.raises(ValueError, match=pattern):
        control.to_acceleration(action)


@pytest.mark.parametrize(
    ("fields", "pattern"),
    [
        ({"action_type": "binary"}, "action_type"),
        ({"max_acc_lon": 0.0}, "positive"),
        ({"discrete_acc_lat": ()}, "must hold 1 to"),
        ({"frames_per_action": 0}, "whole number >= 1, got 0"),
        ({"frames_per_action": True}, "whole number"),
        ({"frames_per_action": 2.5}, "whole number"),
    ],
)
def test_bad_controls_are_refused(fields: dict, pattern: str) -> None:
    with pytest.raises(ValueError, match=pattern):
        ControlConfig(**fields)
    with pytest.raises(ValueError, match=pattern):  # the environment validates through it
        EnvConfig().override(**fields)


def test_env_config_holds_its_control() -> None:
    control = ControlConfig.fitted(np.random.default_rng(0).normal(size=(200, 2)), frames_per_action=3)
    env = EnvConfig(control=control)
    assert env.control == control and env.control.frames_per_action == 3
    assert env.override(frames_per_action=np.int64(2)).control == replace(control, frames_per_action=2)
    assert EnvConfig().override(**control.env_kwargs) == env  # an environment's keywords, by name
    assert EnvConfig().control == ControlConfig()  # the defaults are the control's
    assert asdict(env)["control"] == asdict(control)  # one field, not copies of the control's
    assert not set(control.env_kwargs) & set(asdict(env))
    assert EnvConfig(**asdict(env)) == env  # a saved config (control as a dict) loads


def test_flat_control_fields_of_0_2_still_work_and_warn() -> None:
    control = ControlConfig("discrete", frames_per_action=3)
    with pytest.warns(
        DeprecationWarning, match=r"EnvConfig\(action_type, frames_per_action=\.\.\.\) is deprecated"
    ):
        env = EnvConfig(action_type="discrete", frames_per_action=3)
    assert env == EnvConfig(control=control)
    with pytest.warns(DeprecationWarning, match="use EnvConfig.control.frames_per_action; .* 0.4") as caught:
        assert env.frames_per_action == 3
    assert caught[0].filename == __file__  # the line that reads it
    with pytest.warns(DeprecationWarning):  # 0.2's replace of a flat field changes the control
        assert replace(env, max_acc_lon=2.0).control == replace(control, max_acc_lon=2.0)
    with pytest.warns(DeprecationWarning), pytest.raises(ValueError, match="whole number >= 1, got 0"):
        EnvConfig(frames_per_action=0)
    with pytest.raises(AttributeError, match="no attribute 'frames'"):
        env.frames  # noqa: B018


def test_decisions_every_k_frames_while_an_interval_remains() -> None:
    frame = np.arange(10, 31)
    decides = decision_frames(frame, np.full_like(frame, 10), np.full_like(frame, 30), 5)
    assert frame[decides].tolist() == [10, 15, 20, 25]  # 25 + 5 <= 30; 30 has no interval left
