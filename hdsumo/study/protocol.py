"""A study protocol: what :func:`hdsumo.study.experiment.run_experiment` trains, evaluates and reports, read
from a small TOML file (see ``experiments/yildirim2023.toml``), or one shipped with hdsumo by its name::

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
too, with or without ``--quick``, and every driver x seed run's training config is built. The checks and
bounds of single values are :mod:`hdsumo.study.protocol_checks`.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import MISSING, asdict, dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hdsumo.common.defaults import EGOS_PER_RECORDING
from hdsumo.common.paths import SCENARIO_ROOT
from hdsumo.converters.highd_format import VEHICLE_CLASSES
from hdsumo.env.config import TRAFFIC_MODES, EnvConfig
from hdsumo.env.control import ACTION_TYPES, MAX_FRAMES_PER_ACTION, ControlConfig
from hdsumo.eval.plan import MAX_ROLLOUTS, MAX_WORKERS
from hdsumo.study import protocol_checks as checks
from hdsumo.study.protocol_checks import (
    DISCRETE_GRIDS,
    MAX_DRIVERS,
    MAX_NAME,
    MAX_SEEDS,
    QUICK_BUDGETS,
    SEED_MAX,
    ProtocolError,
)

if TYPE_CHECKING:
    from importlib.resources.abc import Traversable

_LABEL = re.compile(r"^[A-Za-z][A-Za-z0-9_.+-]*$")  # a driver label: its run folders are LABEL-sSEED


def _drivers(key: str, value: Any) -> tuple[Driver, ...]:
    if not value:
        raise ProtocolError(f"{key}: a protocol needs at least one [[drivers]] table")
    if not isinstance(value, list | tuple) or len(value) > MAX_DRIVERS:
        raise ProtocolError(
            f"{key}: expected 1 to {MAX_DRIVERS} [[drivers]] tables, got {checks.shown(value)}"
        )
    if not all(isinstance(d, Driver) for d in value):
        raise ProtocolError(f"{key}: expected Driver objects")
    return tuple(value)


# Protocol field -> its check: the value as given (TOML's, or a Python caller's) -> the value held
_FIELDS: dict[str, Callable[[str, Any], Any]] = {
    "name": checks.name,
    "train_recordings": checks.recordings,
    "test_recordings": checks.recordings,
    "drivers": _drivers,
    "val_recordings": checks.recordings,
    "description": checks.text,
    "seeds": checks.items(lambda k, v: checks.whole(k, v, 0, SEED_MAX), MAX_SEEDS),
    "egos_per_recording": checks.egos,
    "traffic": checks.items(checks.choice(TRAFFIC_MODES), len(TRAFFIC_MODES)),
    "action_type": checks.choice(ACTION_TYPES),
    "discrete_grid": checks.choice(DISCRETE_GRIDS),
    "frames_per_action": lambda k, v: checks.whole(k, v, 1, MAX_FRAMES_PER_ACTION),
    "expert_classes": checks.items(checks.choice(VEHICLE_CLASSES), len(VEHICLE_CLASSES)),
    "val_episodes": checks.val_episodes,
    "human_all_vehicles": checks.flag,
    "workers": lambda k, v: checks.whole(k, v, 1, MAX_WORKERS),
    "eval_seed": lambda k, v: checks.whole(k, v, 0, SEED_MAX),
    "rollouts": lambda k, v: checks.whole(k, v, 1, MAX_ROLLOUTS),
    "reference": checks.reference,
}


@dataclass(frozen=True)
class Driver:
    """One learner of a study."""

    label: str  # its column in the report; its runs are LABEL-sSEED
    algo: str  # hdsumo train --algo
    config: dict[str, Any] = field(default_factory=dict)  # the algorithm config's overrides
    stochastic: bool = False  # evaluated sampling its actions (MDN mixture, GAN z, PPO Gaussian)

    def __post_init__(self) -> None:
        from hdsumo.eval.results import SEED_LABEL

        if (
            not isinstance(self.label, str)
            or not _LABEL.match(self.label)
            or len(self.label) > MAX_NAME
            or SEED_LABEL.match(self.label)  # after _LABEL: a label starts with a letter, so never "-sN"
        ):
            raise ProtocolError(
                f"label: letters, digits and _.+- only, starting with a letter, at most {MAX_NAME} "
                f"characters, and not ending in -sN (run folders add that), got {checks.shown(self.label)}"
            )
        from hdsumo.agents.constant import LABEL as FLOOR
        from hdsumo.eval.metrics import HUMAN

        if self.label in (HUMAN, FLOOR):  # the report's own columns: a driver named so would merge into one
            raise ProtocolError(f"label: {self.label!r} is the report's own column; choose another")
        checks.flag("stochastic", self.stochastic)
        if not isinstance(self.config, Mapping):
            raise ProtocolError(f"config: expected a table, got {checks.shown(self.config)}")
        from hdsumo.agents.train import get_trainer, make_config

        checks.text("algo", self.algo)
        try:
            trainer = get_trainer(self.algo)
        except ValueError as e:
            raise ProtocolError(f"algo: {e}") from None
        checks.config_types(trainer.config_class, self.config)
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
        raise ProtocolError(f"quick: expected a table, got {checks.shown(quick_table)}")
    quick_table = dict(quick_table)
    if unknown := sorted(set(quick_table) - (known - {"drivers"}) - set(QUICK_BUDGETS)):
        raise ProtocolError(f"quick: unknown keys {unknown} (known: {sorted(known - {'drivers'})}, "
                            f"and the budgets {', '.join(QUICK_BUDGETS)})")  # fmt: skip
    for key, value in quick_table.items():  # checked even without --quick: the file is malformed
        if key in QUICK_BUDGETS:
            checks.whole(f"quick.{key}", value, 0)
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
        raise ProtocolError(f"drivers: expected [[drivers]] tables, got {checks.shown(tables)}")
    drivers = []
    for i, d in enumerate(tables):
        if not isinstance(d, dict):
            raise ProtocolError(f"drivers[{i}]: expected a table, got {checks.shown(d)}")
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
