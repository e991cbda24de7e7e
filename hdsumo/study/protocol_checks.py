"""The checks of a study protocol's values (:mod:`hdsumo.study.protocol`): each key's type and bounds, and
:class:`ProtocolError`, which names the key at fault.

A check takes the key (as messages name it: ``seeds[1]``, ``quick.workers``) and the value as given (TOML's,
or a Python caller's) and returns the value held, or raises :class:`ProtocolError`.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import fields
from typing import Any

from hdsumo.agents.registry import BUDGETS
from hdsumo.common.checks import is_whole
from hdsumo.converters.highd import parse_recording_spec
from hdsumo.eval.plan import MAX_EGOS_PER_RECORDING

DISCRETE_GRIDS = ("fitted", "fixed")  # hdsumo.agents.train.TrainConfig.discrete_grid
QUICK_BUDGETS = BUDGETS  # --quick keys applied to every driver with that budget (a Trainer's budget_field)
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")  # a folder name: no separator, not "." or ".."

# Bounds of a protocol's numbers: wide enough for any study, narrow enough that a slip (an extra zero, a
# timestamp pasted as a seed) is refused before the first stage rather than found hours into it.
SEED_MAX = 2**32 - 1  # seeds and eval_seed: numpy's seeds are unsigned 32-bit
MAX_SEEDS = 100  # training seeds: each is one training run per driver
MAX_DRIVERS = 100
# MAX_EGOS_PER_RECORDING, MAX_WORKERS, MAX_ROLLOUTS (hdsumo.eval.plan), MAX_FRAMES_PER_ACTION
# (hdsumo.env.control) and MAX_VAL_EPISODES (hdsumo.agents.train) are the evaluation's and the runs' own: a
# protocol they would refuse is refused up front
MAX_NAME = 64  # characters of a protocol name or a driver label (folder names)


class ProtocolError(ValueError):
    """A protocol file is malformed, or a study folder was made with another protocol."""


def shown(value: Any) -> str:
    """``value`` as TOML writes it (true, "a", 1.5), shortened: for messages."""
    out = json.dumps(value, default=str, ensure_ascii=False)
    return out if len(out) <= 60 else out[:57] + "..."


def whole(key: str, value: Any, lo: int | None = None, hi: int | None = None) -> int:
    """A whole number (not a bool) in lo..hi, either bound optional; raises ProtocolError naming ``key``."""
    # bool is an int in Python: true must not run as seed 1
    if not is_whole(value) or (lo is not None and value < lo) or (hi is not None and value > hi):
        want = f" in {lo}..{hi}" if hi is not None else f" >= {lo}" if lo is not None else ""
        raise ProtocolError(f"{key}: expected a whole number{want}, got {shown(value)}")
    return int(value)


def text(key: str, value: Any) -> str:
    """A string; raises ProtocolError naming ``key``."""
    if not isinstance(value, str):
        raise ProtocolError(f"{key}: expected a string, got {shown(value)}")
    return value


def flag(key: str, value: Any) -> bool:
    """true or false; raises ProtocolError naming ``key``."""
    if not isinstance(value, bool):
        raise ProtocolError(f"{key}: expected true or false, got {shown(value)}")
    return value


def choice(choices: Sequence[str]) -> Callable[[str, Any], str]:
    """A check of one of ``choices`` (strings)."""

    def check(key: str, value: Any) -> str:
        if value not in choices or not isinstance(value, str):
            raise ProtocolError(f"{key}: expected one of {', '.join(choices)}, got {shown(value)}")
        return value

    return check


def items(check: Callable[[str, Any], Any], most: int) -> Callable[[str, Any], tuple[Any, ...]]:
    """A check of a list of at least one and at most ``most`` distinct items, each passing ``check``."""

    def check_list(key: str, value: Any) -> tuple[Any, ...]:
        if not isinstance(value, list | tuple) or not 1 <= len(value) <= most:
            raise ProtocolError(f"{key}: expected a list of 1 to {most} items, got {shown(value)}")
        held = tuple(check(f"{key}[{i}]", v) for i, v in enumerate(value))
        if len(set(held)) != len(held):
            raise ProtocolError(f"{key}: the items must differ, got {shown(list(held))}")
        return held

    return check_list


def name(key: str, value: Any) -> str:
    """A plain folder name (:data:`MAX_NAME` characters at most); raises ProtocolError naming ``key``."""
    if not isinstance(value, str) or not _NAME.match(value) or len(value) > MAX_NAME:
        raise ProtocolError(
            f"{key}: expected a plain name (letters, digits and _.-, starting with a letter or digit, at "
            f"most {MAX_NAME} characters: it names the folder results/NAME), got {shown(value)}"
        )
    return value


def recordings(key: str, value: Any) -> tuple[int, ...]:
    """Recording ids from a spec ("1-15", [1, 2], 7) as a tuple; raises ProtocolError naming ``key``."""
    if isinstance(value, list | tuple) and all(isinstance(v, str) or is_whole(v) for v in value):
        value = ",".join(str(v) for v in value)
    elif is_whole(value):
        value = str(value)
    if not isinstance(value, str):
        raise ProtocolError(f'{key}: expected recordings like "1-15" or [1, 2], got {shown(value)}')
    try:
        return tuple(parse_recording_spec(value)) if value.strip() else ()
    except ValueError as e:
        raise ProtocolError(f"{key}: {e}") from None


def egos(key: str, value: Any) -> int | None:
    """Egos per recording: 1..MAX_EGOS_PER_RECORDING, or None for "all"; raises ProtocolError otherwise."""
    if value is None or value == "all":  # None: how "all" is held
        return None
    if not is_whole(value) or not 1 <= value <= MAX_EGOS_PER_RECORDING:
        raise ProtocolError(
            f'{key}: expected a whole number in 1..{MAX_EGOS_PER_RECORDING} or "all", got {shown(value)}'
        )
    return int(value)


def val_episodes(key: str, value: Any) -> int:
    """Validation episodes: 0..the runs' MAX_VAL_EPISODES; raises ProtocolError naming ``key``."""
    # the run's own bound; agents.train (torch) is imported by then: every Driver checks its algo there
    from hdsumo.agents.train import MAX_VAL_EPISODES

    return whole(key, value, 0, MAX_VAL_EPISODES)


def reference(key: str, value: Any) -> dict[str, Any]:
    """The ``[reference]`` table's shape; its driver labels and rows are checked against the protocol."""
    if not isinstance(value, Mapping):
        raise ProtocolError(f"{key}: expected a table, got {shown(value)}")
    if unknown := sorted(set(value) - {"source", "note", "values"}):
        raise ProtocolError(f"{key}: unknown keys {unknown} (known: source, note, values)")
    for k in ("source", "note"):
        if k in value:
            text(f"{key}.{k}", value[k])
    values = value.get("values", {})
    if not isinstance(values, Mapping):
        raise ProtocolError(f"{key}.values: expected tables of figures per driver, got {shown(values)}")
    for driver, rows in values.items():
        if not isinstance(rows, Mapping):
            raise ProtocolError(f"{key}.values.{driver}: expected a table of figures, got {shown(rows)}")
        for row, figure in rows.items():
            if not isinstance(figure, int | float) or isinstance(figure, bool) or not math.isfinite(figure):
                raise ProtocolError(f"{key}.values.{driver}.{row}: expected a number, got {shown(figure)}")
    return value  # as given: protocol.json holds it unchanged


def config_types(config_class: type, config: Mapping[str, Any]) -> None:
    """Each override of the type of its field's default (the config classes do not check types: a
    string of epochs would fail only in training)."""
    defaults = {f.name: f.default for f in fields(config_class)}
    for name, value in config.items():
        default = defaults.get(name)  # unknown names (and MISSING): make_config names them
        if isinstance(default, bool):
            flag(f"config.{name}", value)
        elif isinstance(default, int):
            whole(f"config.{name}", value)  # its range: the config class checks it
        elif isinstance(default, float) and (not isinstance(value, int | float) or isinstance(value, bool)):
            raise ProtocolError(f"config.{name}: expected a number, got {shown(value)}")
        elif isinstance(default, str):
            text(f"config.{name}", value)
        elif isinstance(default, tuple) and not isinstance(value, list | tuple):
            raise ProtocolError(f"config.{name}: expected a list, got {shown(value)}")
