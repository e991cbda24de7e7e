"""A whole study from one protocol file: convert, build expert data, train every driver for every seed,
evaluate them and the Human baseline on the test recordings in every traffic mode, and write the report.

A protocol is a small TOML file (see ``experiments/yildirim2023.toml``)::

    name = "yildirim2023"
    train_recordings = "1-15"        # recording specs, as on the command line
    val_recordings = "31-32"         # held out for validation: disjoint from the test recordings
    test_recordings = "16-30"
    seeds = [0, 1, 2]                # training seeds of every driver
    egos_per_recording = 50          # or "all"
    traffic = ["replay"]             # "replay" and/or "reactive"
    rollouts = 1                     # episodes per (stochastic driver, ego) for the realism score; above 1
                                     #   the constant-velocity reference (its floor) is evaluated too
    action_type = "continuous"       # or "discrete" (a grid fitted to the expert labels)
    [[drivers]]
    label = "BC"                     # its column; run folders are LABEL-sSEED
    algo = "bc"
    stochastic = false               # evaluated acting on its mode (false) or sampling (true)
    config = { epochs = 20 }         # algorithm config overrides
    [quick]                          # what --quick changes: any top-level key, and the budgets
    epochs = 1                       #   (every offline driver's) and timesteps (every GAIL's)
    [reference]                      # published figures, printed beside the measured ones
    source = "Table 3"
    values.BC = { collisions_per_recording = 11.43 }

Every key is checked before anything is written (a :class:`ProtocolError` names the file and the key):
``name`` is a plain folder name (letters, digits and ``_.-``, starting with a letter or digit, at most
:data:`MAX_NAME` characters); ``seeds`` and ``eval_seed`` are whole numbers in 0..:data:`SEED_MAX`, at most
:data:`MAX_SEEDS` seeds; ``egos_per_recording`` is 1..:data:`MAX_EGOS_PER_RECORDING` or "all"; ``workers``
1..:data:`MAX_WORKERS`; ``rollouts`` 1..:data:`MAX_ROLLOUTS`; ``val_episodes`` 0..the runs'
``MAX_VAL_EPISODES``; ``frames_per_action`` 1..:data:`MAX_FRAMES_PER_ACTION`; ``traffic``,
``action_type``, ``discrete_grid`` and ``expert_classes`` name known values; at most :data:`MAX_DRIVERS`
drivers. Whole numbers are TOML integers (not ``true``, not ``1.5``). The ``[quick]`` table is checked
too, with or without ``--quick``, and every driver x seed run's training config is built.

Folder written (``--out``)::

    .lock                held (flock) by the ``hdsumo experiment`` running in it: a second one is refused
    protocol.json        the resolved protocol; a rerun with another one is refused, naming what changed
    expert/              train.npz, val.npz (+ .json): the expert pairs every run trains on
    runs/LABEL-sSEED/    one training run each (``hdsumo train``'s run folder)
    eval/TRAFFIC/        one evaluation per traffic mode (``hdsumo evaluate``'s results folder)
    report/              ``hdsumo report`` of every evaluation, with the seed paper's Table 3, and
                         stage_times.csv: this run's wall time per stage (:class:`StageTimes`)

Every stage is resumable: finished runs and episodes are skipped, an interrupted run resumes from its last
checkpoint.
"""

from __future__ import annotations

import json
import math
import re
import time
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import MISSING, asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hdsumo.agents.registry import BUDGETS
from hdsumo.common.atomic import replacing, write_text
from hdsumo.common.checks import is_whole
from hdsumo.common.defaults import EGOS_PER_RECORDING
from hdsumo.common.paths import SCENARIO_ROOT, finite_json
from hdsumo.converters.highd import parse_recording_spec
from hdsumo.data.dataset import VEHICLE_CLASSES
from hdsumo.env.config import TRAFFIC_MODES, EnvConfig
from hdsumo.env.control import ACTION_TYPES, MAX_FRAMES_PER_ACTION, ControlConfig
from hdsumo.eval.evaluate import MAX_EGOS_PER_RECORDING, MAX_ROLLOUTS, MAX_WORKERS

if TYPE_CHECKING:
    from importlib.resources.abc import Traversable

PROTOCOL_FILE = "protocol.json"
DISCRETE_GRIDS = ("fitted", "fixed")  # hdsumo.agents.train.TrainConfig.discrete_grid
QUICK_BUDGETS = BUDGETS  # --quick keys applied to every driver with that budget (a Trainer's budget_field)
_LABEL = re.compile(r"^[A-Za-z][A-Za-z0-9_.+-]*$")
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")  # a folder name: no separator, not "." or ".."

# Bounds of a protocol's numbers: wide enough for any study, narrow enough that a slip (an extra zero, a
# timestamp pasted as a seed) is refused before the first stage rather than found hours into it.
SEED_MAX = 2**32 - 1  # seeds and eval_seed: numpy's seeds are unsigned 32-bit
MAX_SEEDS = 100  # training seeds: each is one training run per driver
MAX_DRIVERS = 100
# MAX_EGOS_PER_RECORDING, MAX_WORKERS, MAX_ROLLOUTS (hdsumo.eval.evaluate), MAX_FRAMES_PER_ACTION
# (hdsumo.env.control) and MAX_VAL_EPISODES (hdsumo.agents.train) are the evaluation's and the runs' own: a
# protocol they would refuse is refused up front
MAX_NAME = 64  # characters of a protocol name or a driver label (folder names)


class ProtocolError(ValueError):
    """A protocol file is malformed, or a study folder was made with another protocol."""


def _shown(value: Any) -> str:
    """``value`` as TOML writes it (true, "a", 1.5), shortened: for messages."""
    text = json.dumps(value, default=str, ensure_ascii=False)
    return text if len(text) <= 60 else text[:57] + "..."


def _whole(key: str, value: Any, lo: int | None = None, hi: int | None = None) -> int:
    # bool is an int in Python: true must not run as seed 1
    if not is_whole(value) or (lo is not None and value < lo) or (hi is not None and value > hi):
        want = f" in {lo}..{hi}" if hi is not None else f" >= {lo}" if lo is not None else ""
        raise ProtocolError(f"{key}: expected a whole number{want}, got {_shown(value)}")
    return int(value)


def _text(key: str, value: Any) -> str:
    if not isinstance(value, str):
        raise ProtocolError(f"{key}: expected a string, got {_shown(value)}")
    return value


def _flag(key: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ProtocolError(f"{key}: expected true or false, got {_shown(value)}")
    return value


def _choice(choices: Sequence[str]) -> Callable[[str, Any], str]:
    def check(key: str, value: Any) -> str:
        if value not in choices or not isinstance(value, str):
            raise ProtocolError(f"{key}: expected one of {', '.join(choices)}, got {_shown(value)}")
        return value

    return check


def _items(check: Callable[[str, Any], Any], most: int) -> Callable[[str, Any], tuple[Any, ...]]:
    """A check of a list of at least one and at most ``most`` distinct items, each passing ``check``."""

    def check_list(key: str, value: Any) -> tuple[Any, ...]:
        if not isinstance(value, list | tuple) or not 1 <= len(value) <= most:
            raise ProtocolError(f"{key}: expected a list of 1 to {most} items, got {_shown(value)}")
        items = tuple(check(f"{key}[{i}]", v) for i, v in enumerate(value))
        if len(set(items)) != len(items):
            raise ProtocolError(f"{key}: the items must differ, got {_shown(list(items))}")
        return items

    return check_list


def _name(key: str, value: Any) -> str:
    if not isinstance(value, str) or not _NAME.match(value) or len(value) > MAX_NAME:
        raise ProtocolError(
            f"{key}: expected a plain name (letters, digits and _.-, starting with a letter or digit, at "
            f"most {MAX_NAME} characters: it names the folder results/NAME), got {_shown(value)}"
        )
    return value


def _recordings(key: str, value: Any) -> tuple[int, ...]:
    if isinstance(value, list | tuple) and all(isinstance(v, str) or is_whole(v) for v in value):
        value = ",".join(str(v) for v in value)
    elif is_whole(value):
        value = str(value)
    if not isinstance(value, str):
        raise ProtocolError(f'{key}: expected recordings like "1-15" or [1, 2], got {_shown(value)}')
    try:
        return tuple(parse_recording_spec(value)) if value.strip() else ()
    except ValueError as e:
        raise ProtocolError(f"{key}: {e}") from None


def _egos(key: str, value: Any) -> int | None:
    if value is None or value == "all":  # None: how "all" is held
        return None
    if not is_whole(value) or not 1 <= value <= MAX_EGOS_PER_RECORDING:
        raise ProtocolError(
            f'{key}: expected a whole number in 1..{MAX_EGOS_PER_RECORDING} or "all", got {_shown(value)}'
        )
    return int(value)


def _val_episodes(key: str, value: Any) -> int:
    # the run's own bound; agents.train (torch) is imported by then: every Driver checks its algo there
    from hdsumo.agents.train import MAX_VAL_EPISODES

    return _whole(key, value, 0, MAX_VAL_EPISODES)


def _reference(key: str, value: Any) -> dict[str, Any]:
    """The ``[reference]`` table's shape; its driver labels and rows are checked against the protocol."""
    if not isinstance(value, Mapping):
        raise ProtocolError(f"{key}: expected a table, got {_shown(value)}")
    if unknown := sorted(set(value) - {"source", "note", "values"}):
        raise ProtocolError(f"{key}: unknown keys {unknown} (known: source, note, values)")
    for k in ("source", "note"):
        if k in value:
            _text(f"{key}.{k}", value[k])
    values = value.get("values", {})
    if not isinstance(values, Mapping):
        raise ProtocolError(f"{key}.values: expected tables of figures per driver, got {_shown(values)}")
    for driver, rows in values.items():
        if not isinstance(rows, Mapping):
            raise ProtocolError(f"{key}.values.{driver}: expected a table of figures, got {_shown(rows)}")
        for row, figure in rows.items():
            if not isinstance(figure, int | float) or isinstance(figure, bool) or not math.isfinite(figure):
                raise ProtocolError(f"{key}.values.{driver}.{row}: expected a number, got {_shown(figure)}")
    return value  # as given: protocol.json holds it unchanged


def _drivers(key: str, value: Any) -> tuple[Driver, ...]:
    if not value:
        raise ProtocolError(f"{key}: a protocol needs at least one [[drivers]] table")
    if not isinstance(value, list | tuple) or len(value) > MAX_DRIVERS:
        raise ProtocolError(f"{key}: expected 1 to {MAX_DRIVERS} [[drivers]] tables, got {_shown(value)}")
    if not all(isinstance(d, Driver) for d in value):
        raise ProtocolError(f"{key}: expected Driver objects")
    return tuple(value)


# Protocol field -> its check: the value as given (TOML's, or a Python caller's) -> the value held
_FIELDS: dict[str, Callable[[str, Any], Any]] = {
    "name": _name,
    "train_recordings": _recordings,
    "test_recordings": _recordings,
    "drivers": _drivers,
    "val_recordings": _recordings,
    "description": _text,
    "seeds": _items(lambda k, v: _whole(k, v, 0, SEED_MAX), MAX_SEEDS),
    "egos_per_recording": _egos,
    "traffic": _items(_choice(TRAFFIC_MODES), len(TRAFFIC_MODES)),
    "action_type": _choice(ACTION_TYPES),
    "discrete_grid": _choice(DISCRETE_GRIDS),
    "frames_per_action": lambda k, v: _whole(k, v, 1, MAX_FRAMES_PER_ACTION),
    "expert_classes": _items(_choice(VEHICLE_CLASSES), len(VEHICLE_CLASSES)),
    "val_episodes": _val_episodes,
    "human_all_vehicles": _flag,
    "workers": lambda k, v: _whole(k, v, 1, MAX_WORKERS),
    "eval_seed": lambda k, v: _whole(k, v, 0, SEED_MAX),
    "rollouts": lambda k, v: _whole(k, v, 1, MAX_ROLLOUTS),
    "reference": _reference,
}


def _config_types(config_class: type, config: Mapping[str, Any]) -> None:
    """Each override of the type of its field's default (the config classes do not check types: a
    string of epochs would fail only in training)."""
    defaults = {f.name: f.default for f in fields(config_class)}
    for name, value in config.items():
        default = defaults.get(name)  # unknown names (and MISSING): make_config names them
        if isinstance(default, bool):
            _flag(f"config.{name}", value)
        elif isinstance(default, int):
            _whole(f"config.{name}", value)  # its range: the config class checks it
        elif isinstance(default, float) and (not isinstance(value, int | float) or isinstance(value, bool)):
            raise ProtocolError(f"config.{name}: expected a number, got {_shown(value)}")
        elif isinstance(default, str):
            _text(f"config.{name}", value)
        elif isinstance(default, tuple) and not isinstance(value, list | tuple):
            raise ProtocolError(f"config.{name}: expected a list, got {_shown(value)}")


@dataclass(frozen=True)
class Driver:
    """One learner of a study."""

    label: str  # its column in the report; its runs are LABEL-sSEED
    algo: str  # hdsumo train --algo
    config: dict[str, Any] = field(default_factory=dict)  # the algorithm config's overrides
    stochastic: bool = False  # evaluated sampling its actions (MDN mixture, GAN z, PPO Gaussian)

    def __post_init__(self) -> None:
        if (
            not isinstance(self.label, str)
            or not _LABEL.match(self.label)
            or len(self.label) > MAX_NAME
            or re.search(r"-s\d+$", self.label)
        ):
            raise ProtocolError(
                f"label: letters, digits and _.+- only, starting with a letter, at most {MAX_NAME} "
                f"characters, and not ending in -sN (run folders add that), got {_shown(self.label)}"
            )
        from hdsumo.agents.constant import LABEL as FLOOR
        from hdsumo.eval.metrics import HUMAN

        if self.label in (HUMAN, FLOOR):  # the report's own columns: a driver named so would merge into one
            raise ProtocolError(f"label: {self.label!r} is the report's own column; choose another")
        _flag("stochastic", self.stochastic)
        if not isinstance(self.config, Mapping):
            raise ProtocolError(f"config: expected a table, got {_shown(self.config)}")
        from hdsumo.agents.train import get_trainer, make_config

        _text("algo", self.algo)
        try:
            trainer = get_trainer(self.algo)
        except ValueError as e:
            raise ProtocolError(f"algo: {e}") from None
        _config_types(trainer.config_class, self.config)
        try:
            make_config(trainer.config_class, dict(self.config))
        except (ValueError, TypeError) as e:
            raise ProtocolError(f"config: {e}") from None


@dataclass(frozen=True)
class Protocol:
    """A study: what to train on, which drivers and seeds, what to test on and how.

    Every field is checked on construction (:data:`_FIELDS`); a :class:`ProtocolError` names the key.
    """

    name: str
    train_recordings: tuple[int, ...]
    test_recordings: tuple[int, ...]
    drivers: tuple[Driver, ...]
    val_recordings: tuple[int, ...] = ()
    description: str = ""
    seeds: tuple[int, ...] = (0,)
    egos_per_recording: int | None = EGOS_PER_RECORDING  # None: every eligible ego
    traffic: tuple[str, ...] = (EnvConfig.traffic,)
    action_type: str = ControlConfig.action_type
    discrete_grid: str = "fitted"
    frames_per_action: int = ControlConfig.frames_per_action  # [frames] every driver's (and Human's)
    expert_classes: tuple[str, ...] = ("Car",)
    val_episodes: int = 10
    human_all_vehicles: bool = False  # also report Human over every vehicle of every listed recording
    workers: int = 2  # evaluation workers
    eval_seed: int = 0  # ego selection and episode seeds
    rollouts: int = 1  # episodes per (stochastic driver, ego): the realism score's rollouts
    reference: dict[str, Any] = field(default_factory=dict)  # source, note, values[driver][row]

    def __post_init__(self) -> None:
        for f in fields(self):  # in field order: the first bad key is the one named
            object.__setattr__(self, f.name, _FIELDS[f.name](f.name, getattr(self, f.name)))
        labels = [d.label for d in self.drivers]
        if len(set(labels)) != len(labels):
            raise ProtocolError(f"drivers: labels must differ, got {labels}")
        for key in ("train_recordings", "test_recordings"):
            if not getattr(self, key):
                raise ProtocolError(f"{key}: must name recordings")
        for a, b in (("val", "test"), ("train", "test"), ("train", "val")):
            both = set(getattr(self, f"{a}_recordings")) & set(getattr(self, f"{b}_recordings"))
            if both:
                raise ProtocolError(
                    f"{a}_recordings and {b}_recordings share {sorted(both)}: they must be disjoint"
                )
        from hdsumo.eval.metrics import HUMAN
        from hdsumo.study.paper_table import HUMAN_ALL, ROW

        for driver, rows in self.reference.get("values", {}).items():
            if driver not in (*labels, HUMAN, HUMAN_ALL):
                raise ProtocolError(
                    f"reference.values.{driver}: not a driver of this protocol "
                    f"(drivers: {', '.join(labels)}; and {HUMAN}, {HUMAN_ALL})"
                )
            if unknown := sorted(set(rows) - set(ROW)):
                raise ProtocolError(
                    f"reference.values.{driver}: unknown rows {unknown} (known: {sorted(ROW)})"
                )
        from hdsumo.agents.train import get_trainer

        for i, driver in enumerate(self.drivers):  # every run's config, as the training stage builds it
            if self.action_type not in (algo_types := get_trainer(driver.algo).action_types):
                raise ProtocolError(
                    f"drivers[{i}].algo: {driver.algo} trains for {', '.join(algo_types)} actions, "
                    f"not action_type {self.action_type!r}"
                )
            for seed in self.seeds:
                try:
                    self.train_config(driver, seed)
                except ProtocolError as e:
                    raise ProtocolError(f"drivers[{i}] ({driver.label}), seed {seed}: {e}") from None

    def train_config(
        self, driver: Driver, seed: int, scenario_root: str = SCENARIO_ROOT, highd_dir=None, device="cpu"
    ):
        """The :class:`~hdsumo.agents.train.TrainConfig` of one run."""
        from hdsumo.agents.train import TrainConfig

        try:
            return TrainConfig(
                algo=driver.algo,
                train_recordings=self.train_recordings,
                val_recordings=self.val_recordings,
                highd_dir=highd_dir,
                scenario_root=scenario_root,
                action_type=self.action_type,
                discrete_grid=self.discrete_grid,
                expert_classes=self.expert_classes,
                frames_per_action=self.frames_per_action,
                seed=seed,
                val_episodes=self.val_episodes,
                device=device,
            )
        except ValueError as e:
            raise ProtocolError(str(e)) from None

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


SHIPPED = "hdsumo.protocols"
"""The package holding the protocols shipped with hdsumo: the repository's ``experiments/*.toml``, mapped
into the installed package (pyproject's ``package-dir``), so that an installed hdsumo has them too."""


def shipped_protocols() -> dict[str, Traversable]:
    """The protocols shipped with hdsumo, by name (file name without ``.toml``)."""
    from importlib.resources import files

    found = {p.name.removesuffix(".toml"): p for p in files(SHIPPED).iterdir() if p.name.endswith(".toml")}
    return dict(sorted(found.items()))


def find_protocol(name: Path | str) -> Path | Traversable:
    """``name`` as a path where something of that name exists (a path wins), else the shipped protocol of
    that name (``yildirim2023`` or ``yildirim2023.toml``).

    Raises:
        ProtocolError: neither, naming the shipped protocols.
    """
    path = Path(name)
    if path.exists():
        return path
    shipped = shipped_protocols()
    key = str(name).removesuffix(".toml")
    if path.name == str(name) and key in shipped:  # a bare name: a path with folders is a path
        return shipped[key]
    raise ProtocolError(
        f"{name}: no such file, and no protocol of that name is shipped with hdsumo "
        f"(shipped: {', '.join(shipped)}; `hdsumo experiment --list` describes them)"
    )


def shipped_descriptions() -> dict[str, str]:
    """Each shipped protocol's ``description``, by name: read, not checked (listing builds no driver)."""
    return {
        name: str(tomllib.loads(res.read_text(encoding="utf-8")).get("description", ""))
        for name, res in shipped_protocols().items()
    }


def load_protocol(path: Path | str | Traversable, quick: bool = False) -> Protocol:
    """Read a protocol TOML file, or a shipped protocol by name (:func:`find_protocol`); with ``quick``,
    its ``[quick]`` table overrides keys and budgets.

    Every key is checked, the ``[quick]`` table's too (with or without ``quick``), and every run's
    training config is built, before this returns: nothing of a study starts on a malformed protocol.

    Raises:
        ProtocolError: the file is missing or malformed (the message names it and the key).
    """
    if isinstance(path, Path | str):
        path = find_protocol(path)
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise ProtocolError(f"{path}: {e}") from None
    try:
        return _protocol(raw, quick)
    except ProtocolError as e:
        raise ProtocolError(f"{path}: {e}") from None


def _protocol(raw: dict[str, Any], quick: bool) -> Protocol:
    raw = dict(raw)
    known = {f.name for f in fields(Protocol)}
    quick_table = raw.pop("quick", {})
    if not isinstance(quick_table, dict):
        raise ProtocolError(f"quick: expected a table, got {_shown(quick_table)}")
    quick_table = dict(quick_table)
    if unknown := sorted(set(quick_table) - (known - {"drivers"}) - set(QUICK_BUDGETS)):
        raise ProtocolError(f"quick: unknown keys {unknown} (known: {sorted(known - {'drivers'})}, "
                            f"and the budgets {', '.join(QUICK_BUDGETS)})")  # fmt: skip
    for key, value in quick_table.items():  # checked even without --quick: the file is malformed
        if key in QUICK_BUDGETS:
            _whole(f"quick.{key}", value, 0)
        else:
            _FIELDS[key](f"quick.{key}", value)
    budgets = {k: quick_table.pop(k) for k in QUICK_BUDGETS if k in quick_table}
    if quick:
        raw |= quick_table
    if unknown := sorted(set(raw) - known):
        raise ProtocolError(f"unknown keys {unknown} (known: {sorted(known)}, and [quick])")
    for f in fields(Protocol):
        if f.default is MISSING and f.default_factory is MISSING and f.name not in raw:
            need = "at least one [[drivers]] table" if f.name == "drivers" else f"a {f.name}"
            raise ProtocolError(f"{f.name}: missing (a protocol needs {need})")
    tables = raw.pop("drivers")
    if not isinstance(tables, list):
        raise ProtocolError(f"drivers: expected [[drivers]] tables, got {_shown(tables)}")
    drivers = []
    for i, d in enumerate(tables):
        if not isinstance(d, dict):
            raise ProtocolError(f"drivers[{i}]: expected a table, got {_shown(d)}")
        if unknown := sorted(set(d) - {f.name for f in fields(Driver)}):
            raise ProtocolError(
                f"drivers[{i}]: unknown keys {unknown} (known: label, algo, config, stochastic)"
            )
        if missing := [k for k in ("label", "algo") if k not in d]:
            raise ProtocolError(f"drivers[{i}]: missing {' and '.join(missing)}")
        d = dict(d)
        if quick and budgets and isinstance(d.get("config", {}), dict):
            from hdsumo.agents.train import get_trainer

            try:
                budget = get_trainer(d["algo"]).budget_field
            except (ValueError, TypeError):  # not a known algo: Driver names it
                budget = None
            if budget in budgets:
                d["config"] = {**d.get("config", {}), budget: budgets[budget]}
        try:
            drivers.append(Driver(**d))
        except ProtocolError as e:
            raise ProtocolError(f"drivers[{i}].{e}") from None
    return Protocol(drivers=tuple(drivers), **raw)


# ---------------------------------------------------------------------------------------------- running


@dataclass(frozen=True)
class StudyPaths:
    root: Path

    @property
    def expert(self) -> Path:
        return self.root / "expert"

    def run(self, driver: Driver, seed: int) -> Path:
        return self.root / "runs" / f"{driver.label}-s{seed}"

    def evaluation(self, traffic: str) -> Path:
        return self.root / "eval" / traffic

    @property
    def report(self) -> Path:
        return self.root / "report"


def _differences(old: Any, new: Any, prefix: str = "") -> list[str]:
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for k in sorted(set(old) | set(new)):
            out += _differences(old.get(k), new.get(k), f"{prefix}{k}.")
        return out
    return [] if old == new else [f"{prefix[:-1]}: {old!r} -> {new!r}"]


def _check_protocol(paths: StudyPaths, saved: dict[str, Any]) -> None:
    file = paths.root / PROTOCOL_FILE
    saved = json.loads(json.dumps(saved))  # as it reads back: tuples are lists
    if file.is_file():
        try:
            old = finite_json(file.read_text())
        except ValueError as e:
            raise ProtocolError(f"{file}: {e}") from None
        if isinstance(old, dict) and isinstance(old.get("protocol"), dict):
            old["protocol"].setdefault("rollouts", 1)  # studies from before the key: one episode each
        if changed := _differences(old, saved):
            raise ProtocolError(
                f"{paths.root} holds a study made with another protocol ({'; '.join(changed)}): "
                "use another --out, or the same protocol"
            )
    else:
        paths.root.mkdir(parents=True, exist_ok=True)
        write_text(file, json.dumps(saved, indent=2))


def _human_all_vehicles(paths: StudyPaths, recordings: list[int], k: int, root: str, status) -> Any:
    """Every recorded vehicle of the study's recordings as episode rows (cached in ``expert/``)."""
    import pandas as pd

    from hdsumo.datatypes.scenario import load_scenario, recording_name
    from hdsumo.study.paper_table import all_vehicle_episodes

    file = paths.expert / "human_all_vehicles.parquet"
    if file.is_file():
        return pd.read_parquet(file)
    t0 = time.perf_counter()
    rows = pd.concat(
        [all_vehicle_episodes(load_scenario(recording_name(r), root), k) for r in recordings],
        ignore_index=True,
    )
    with replacing(file) as tmp:
        rows.to_parquet(tmp)
    status(f"[5/5] Human over all {len(rows)} vehicles of {len(recordings)} recordings "
           f"({time.perf_counter() - t0:.1f} s)")  # fmt: skip
    return rows


def _trained_line(head: str, seconds: float, summary: dict[str, Any]) -> str:
    """The status line of a finished run: its time and held-out error beside the constant baseline's."""
    line = f"{head}: {seconds:.1f} s"
    if off := summary.get("offline", {}):
        line += f", held-out rmse lon {off['rmse_lon']:.3f} (constant {off['baseline_rmse_lon']:.3f}) m/s²"
    return line


def run_experiment(
    protocol: Protocol,
    out: Path | str,
    *,
    quick: bool = False,
    workers: int | None = None,
    scenario_root: str = SCENARIO_ROOT,
    highd_dir: str | None = None,
    status: Callable[[str], None] = print,
    on_progress: Callable[[int, int], None] | None = None,
    backend: str = "local",
    ray_address: str | None = None,
    device: str = "cpu",
) -> list[Path]:
    """Run (or resume) a study into ``out``; returns the report's files. See the module docstring.

    Args:
        protocol: the study.
        out: the study folder.
        quick: recorded with the protocol (a quick study is not the result).
        workers: evaluation workers (default: the protocol's); not part of what is compared on resume.
        scenario_root: where scenarios are converted to (shared with other commands).
        highd_dir: highD data (None: ``$HDSUMO_HIGHD_DIR``, else the built-in recordings).
        status: receives one line per stage and per finished step.
        on_progress: the evaluations' ``on_progress(episodes_done_now, episodes_to_run)``.
        backend, ray_address: where the expert pairs and the evaluations are computed ("local": a pool of
            ``workers``; "ray": the cluster at ``ray_address``, or a local Ray); on Ray the training
            jobs run there too, one task per run (:mod:`hdsumo.study.ray_training`). Not part of what is
            compared on resume.
        device: where every run trains and every policy acts (``hdsumo train --device``); not part of
            what is compared on resume either.
    """
    from hdsumo.data.backends import BACKENDS
    from hdsumo.eval.results import results_lock

    if backend not in BACKENDS:  # before any stage: a typo must not train every run here first
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if workers is not None:
        _whole("--workers", workers, 1, MAX_WORKERS)
    from hdsumo.agents.common import check_device

    check_device(device)  # its form: where it runs, run_training and the workers resolve it
    if highd_dir is not None:
        from hdsumo.converters.highd import resolve_data_dir

        resolve_data_dir(highd_dir)  # raises HighDFormatError naming it
    paths = StudyPaths(Path(out))
    for folder in (paths.root, Path(scenario_root)):
        if folder.exists() and not folder.is_dir():
            raise ProtocolError(f"{folder}: exists and is not a folder")
    # one run per study folder: a second would resume a run the first is still writing, or train it twice
    with results_lock(paths.root, holder="hdsumo experiment"):
        _check_protocol(paths, {"protocol": protocol.to_json(), "quick": quick, "highd_dir": highd_dir})
        return _stages(protocol, paths, quick, workers, scenario_root, highd_dir, status, on_progress,
                       backend, ray_address, device)  # fmt: skip


STAGE_TIMES_FILE = "stage_times.csv"  # beside the report: where a study's wall time went


class StageTimes:
    """Wall time per stage of one :func:`run_experiment` call: what it prints at its end and writes beside
    the report (``report/stage_times.csv``: stage, runs, seconds, share). "runs" counts the work the call
    did (recordings, runs trained, episodes driven); work found done before counts 0."""

    def __init__(self) -> None:
        self.rows: list[tuple[str, int, float]] = []

    def add(self, stage: str, runs: int, seconds: float) -> None:
        self.rows.append((stage, runs, seconds))

    def lines(self) -> list[str]:
        total = sum(s for _, _, s in self.rows) or 1.0
        out = [f"{'stage':<28} {'runs':>7} {'seconds':>9} {'share':>6}"]
        out += [f"{stage:<28} {runs:>7} {s:>9.1f} {s / total:>6.1%}" for stage, runs, s in self.rows]
        return [*out, f"{'total':<28} {'':>7} {total:>9.1f} {1:>6.0%}"]

    def csv(self) -> str:
        total = sum(s for _, _, s in self.rows) or 1.0
        rows = [f"{stage},{runs},{s:.3f},{s / total:.4f}" for stage, runs, s in self.rows]
        return "\n".join(["stage,runs,seconds,share", *rows]) + "\n"


def _stages(
    protocol: Protocol,
    paths: StudyPaths,
    quick: bool,
    workers: int | None,
    scenario_root: str,
    highd_dir: str | None,
    status: Callable[[str], None],
    on_progress: Callable[[int, int], None] | None,
    backend: str,
    ray_address: str | None,
    device: str,
) -> list[Path]:
    """:func:`run_experiment`'s five stages, in a checked and locked study folder."""
    from hdsumo.agents.train import STATE_FILE, VALIDATION_FILE, expert_data, run_training
    from hdsumo.data.builtin import ensure_scenarios
    from hdsumo.data.dataset import ExpertDataset
    from hdsumo.eval.evaluate import EvalConfig, evaluate
    from hdsumo.study.ray_training import TrainJob
    from hdsumo.study.report import Reference, write_report

    stages = 5
    times = StageTimes()

    t0 = time.perf_counter()
    every = sorted({*protocol.train_recordings, *protocol.val_recordings, *protocol.test_recordings})
    status(f"[1/{stages}] scenarios: {len(every)} recordings ...")
    ensure_scenarios(every, highd_dir, scenario_root)
    times.add("scenarios", len(every), time.perf_counter() - t0)
    status(f"[1/{stages}] scenarios ready under {scenario_root}/ ({time.perf_counter() - t0:.1f} s)")

    t0 = time.perf_counter()
    first = protocol.train_config(protocol.drivers[0], protocol.seeds[0], scenario_root, highd_dir, device)
    files = {"train": paths.expert / "train.npz", "val": paths.expert / "val.npz"}
    if files["train"].is_file() and (files["val"].is_file() or not protocol.val_recordings):
        train = ExpertDataset.load(files["train"])
        val = ExpertDataset.load(files["val"]) if protocol.val_recordings else None
        status(f"[2/{stages}] expert data: {len(train)} training pairs (built before)")
        times.add("expert data", 0, time.perf_counter() - t0)
    else:
        status(f"[2/{stages}] expert data: building ...")
        train, val = expert_data(first, workers or protocol.workers, backend, ray_address)
        if val is not None:
            val.save(files["val"])
        train.save(files["train"])  # last: its presence says the stage is done
        held = len(val) if val is not None else 0
        times.add("expert data", 1, time.perf_counter() - t0)
        status(f"[2/{stages}] expert data: {len(train)} training / {held} held-out pairs "
               f"({time.perf_counter() - t0:.1f} s)")  # fmt: skip

    runs = [(d, s) for d in protocol.drivers for s in protocol.seeds]
    jobs: list[tuple[str, TrainJob]] = []
    for i, (driver, seed) in enumerate(runs, 1):
        run_dir = paths.run(driver, seed)
        head = f"[3/{stages}] train {i}/{len(runs)} {run_dir.name}"
        if (run_dir / VALIDATION_FILE).is_file():
            status(f"{head}: done before")
            continue
        cfg = protocol.train_config(driver, seed, scenario_root, highd_dir, device)
        jobs.append((head, TrainJob(cfg, dict(driver.config), run_dir)))
    t_train = time.perf_counter()
    if backend == "ray":  # one job per run on the cluster, each on one node
        from hdsumo.study.ray_training import train_on_ray

        t0 = time.perf_counter()
        heads = {job.label: head for head, job in jobs}
        for head, job in jobs:
            status(f"{head}: {'resuming' if (job.out / STATE_FILE).is_file() else 'training'} "
                   f"{job.cfg.algo} on Ray ...")  # fmt: skip
        trained = train_on_ray([job for _, job in jobs], (train, val), workers or protocol.workers,
                               ray_address, status=lambda m: status(f"[3/{stages}] {m}"))  # fmt: skip
        for job, summary in trained:
            status(_trained_line(heads[job.label], time.perf_counter() - t0, summary))
        times.add("train (Ray)", len(jobs), time.perf_counter() - t_train)
    else:
        per_algo: dict[str, list[float]] = {}
        for head, job in jobs:
            t0 = time.perf_counter()
            resume = (job.out / STATE_FILE).is_file()  # else run_training starts over what is there
            status(f"{head}: {'resuming' if resume else 'training'} {job.cfg.algo} ...")
            summary = run_training(job.cfg, job.overrides, job.out, resume=resume, status=lambda m: None,
                                   expert=(train, val))  # fmt: skip
            per_algo.setdefault(job.cfg.algo, []).append(time.perf_counter() - t0)
            status(_trained_line(head, time.perf_counter() - t0, summary))
        for algo, seconds in per_algo.items():
            times.add(f"train {algo}", len(seconds), sum(seconds))
        if not jobs:
            times.add("train", 0, time.perf_counter() - t_train)

    folders = []
    for traffic in protocol.traffic:
        t0 = time.perf_counter()
        folder = paths.evaluation(traffic)
        policies = [str(paths.run(d, s)) for d, s in runs]
        stochastic = [str(paths.run(d, s)) for d, s in runs if d.stochastic]
        if protocol.rollouts > 1:  # a realism study: its floor beside the drivers
            from hdsumo.eval.evaluate import save_reference

            policies.append(str(save_reference(paths.root / "reference", policies)))
        config = EvalConfig(
            policies=tuple(policies),
            recordings=protocol.test_recordings,
            egos_per_recording=protocol.egos_per_recording,
            seed=protocol.eval_seed,
            workers=workers or protocol.workers,
            scenario_root=scenario_root,
            highd_dir=highd_dir,
            traffic=traffic,
            stochastic=tuple(stochastic),
            rollouts=protocol.rollouts,
            backend=backend,
            ray_address=ray_address,
            device=device,
        )
        status(f"[4/{stages}] evaluate, {traffic} traffic: {len(policies)} policies + Human ...")
        result = evaluate(config, folder, on_progress, warn=lambda m: status(f"warning: {m}"))
        took = time.perf_counter() - t0
        times.add(f"evaluate {traffic}", result.ran, took)
        status(f"[4/{stages}] evaluate, {traffic} traffic: {result.ran} episodes run "
               f"({result.failed} failed), {result.skipped} done before ({took:.1f} s)")  # fmt: skip
        folders.append(folder)

    human_all = None
    if protocol.human_all_vehicles:
        t0 = time.perf_counter()
        human_all = _human_all_vehicles(paths, every, protocol.frames_per_action, scenario_root, status)
        times.add("Human over all vehicles", len(every), time.perf_counter() - t0)
    t0 = time.perf_counter()
    ref = protocol.reference
    reference = Reference(dict(ref.get("values", {})), str(ref.get("source", "")), str(ref.get("note", "")))
    if quick:
        reference = replace(reference, note=(reference.note + " " if reference.note else "")
                            + "**A --quick study: every budget shrunk; not the result.**")  # fmt: skip
    written = write_report(folders, paths.report, reference, human_all, lambda m: status(f"warning: {m}"))
    times.add("report", 1, time.perf_counter() - t0)
    status(f"[5/{stages}] report: {paths.report / 'report.md'}")
    write_text(paths.report / STAGE_TIMES_FILE, times.csv())
    for line in times.lines():
        status(line)
    return [*written, paths.report / STAGE_TIMES_FILE]
