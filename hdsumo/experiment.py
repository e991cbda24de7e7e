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

Folder written (``--out``)::

    protocol.json        the resolved protocol; a rerun with another one is refused, naming what changed
    expert/              train.npz, val.npz (+ .json): the expert pairs every run trains on
    runs/LABEL-sSEED/    one training run each (``hdsumo train``'s run folder)
    eval/TRAFFIC/        one evaluation per traffic mode (``hdsumo evaluate``'s results folder)
    report/              ``hdsumo report`` of every evaluation, with the seed paper's Table 3

Every stage is resumable: finished runs and episodes are skipped, an interrupted run resumes from its last
checkpoint.
"""

from __future__ import annotations

import json
import re
import shutil
import time
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from hdsumo.control import ControlConfig
from hdsumo.converters.highd import parse_recording_spec
from hdsumo.paths import SCENARIO_ROOT

PROTOCOL_FILE = "protocol.json"
TRAFFIC_MODES = ("replay", "reactive")
QUICK_BUDGETS = ("epochs", "timesteps")  # --quick keys applied to every driver with that budget
_LABEL = re.compile(r"^[A-Za-z][A-Za-z0-9_.+-]*$")


class ProtocolError(ValueError):
    """A protocol file is malformed, or a study folder was made with another protocol."""


@dataclass(frozen=True)
class Driver:
    """One learner of a study."""

    label: str  # its column in the report; its runs are LABEL-sSEED
    algo: str  # hdsumo train --algo
    config: dict[str, Any] = field(default_factory=dict)  # the algorithm config's overrides
    stochastic: bool = False  # evaluated sampling its actions (MDN mixture, GAN z, PPO Gaussian)

    def __post_init__(self) -> None:
        if not _LABEL.match(self.label) or re.search(r"-s\d+$", self.label):
            raise ProtocolError(
                f"driver label {self.label!r}: letters, digits and _.+- only, starting with a letter, "
                "and not ending in -sN (run folders add that)"
            )
        from hdsumo.agents.train import get_trainer, make_config

        try:
            make_config(get_trainer(self.algo).config_class, self.config)
        except (ValueError, TypeError) as e:
            raise ProtocolError(f"driver {self.label!r}: {e}") from None


@dataclass(frozen=True)
class Protocol:
    """A study: what to train on, which drivers and seeds, what to test on and how."""

    name: str
    train_recordings: tuple[int, ...]
    test_recordings: tuple[int, ...]
    drivers: tuple[Driver, ...]
    val_recordings: tuple[int, ...] = ()
    description: str = ""
    seeds: tuple[int, ...] = (0,)
    egos_per_recording: int | None = 50  # None: every eligible ego
    traffic: tuple[str, ...] = ("replay",)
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
        if not self.drivers:
            raise ProtocolError("a protocol needs at least one [[drivers]] entry")
        labels = [d.label for d in self.drivers]
        if len(set(labels)) != len(labels):
            raise ProtocolError(f"driver labels must differ: {labels}")
        if not self.train_recordings or not self.test_recordings:
            raise ProtocolError("train_recordings and test_recordings must name recordings")
        for a, b in (("val", "test"), ("train", "test"), ("train", "val")):
            both = set(getattr(self, f"{a}_recordings")) & set(getattr(self, f"{b}_recordings"))
            if both:
                raise ProtocolError(
                    f"{a}_recordings and {b}_recordings share {sorted(both)}: they must be disjoint"
                )
        if not self.seeds or len(set(self.seeds)) != len(self.seeds):
            raise ProtocolError(f"seeds must be distinct and at least one, got {list(self.seeds)}")
        if not self.traffic or not set(self.traffic) <= set(TRAFFIC_MODES):
            raise ProtocolError(f"traffic must list some of {TRAFFIC_MODES}, got {list(self.traffic)}")
        if self.egos_per_recording is not None and self.egos_per_recording < 1:
            raise ProtocolError('egos_per_recording must be >= 1 or "all"')
        if self.workers < 1:
            raise ProtocolError("workers must be >= 1")
        if not isinstance(self.rollouts, int) or isinstance(self.rollouts, bool) or self.rollouts < 1:
            raise ProtocolError(f"rollouts must be a whole number >= 1, got {self.rollouts!r}")
        values = self.reference.get("values", {})
        if not isinstance(values, Mapping) or not all(isinstance(v, Mapping) for v in values.values()):
            raise ProtocolError("reference.values must be tables of figures per driver")
        from hdsumo.paper_table import ROW

        for driver, rows in values.items():
            if unknown := sorted(set(rows) - set(ROW)):
                raise ProtocolError(
                    f"reference.values.{driver}: unknown rows {unknown} (known: {sorted(ROW)})"
                )
        self.train_config(self.drivers[0], self.seeds[0])  # validates the run fields

    def train_config(self, driver: Driver, seed: int, scenario_root: str = SCENARIO_ROOT, highd_dir=None):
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
            )
        except ValueError as e:
            raise ProtocolError(str(e)) from None

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


def _recordings(value: Any, key: str) -> tuple[int, ...]:
    if isinstance(value, list):
        value = ",".join(str(v) for v in value)
    try:
        return tuple(parse_recording_spec(str(value))) if str(value).strip() else ()
    except ValueError as e:
        raise ProtocolError(f"{key}: {e}") from None


def load_protocol(path: Path | str, quick: bool = False) -> Protocol:
    """Read a protocol TOML file; with ``quick``, its ``[quick]`` table overrides keys and budgets.

    Raises:
        ProtocolError: the file is missing or malformed (the message names it and the key).
    """
    path = Path(path)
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
    quick_table = dict(raw.pop("quick", {}))
    budgets = {k: quick_table.pop(k) for k in QUICK_BUDGETS if k in quick_table}
    if quick:
        raw |= quick_table
    known = {f.name for f in fields(Protocol)}
    if unknown := sorted(set(raw) - known):
        raise ProtocolError(f"unknown keys {unknown} (known: {sorted(known)}, and [quick])")
    drivers = []
    for i, d in enumerate(raw.pop("drivers", [])):
        if (
            not isinstance(d, dict)
            or not {"label", "algo"} <= set(d)
            or not set(d) <= {f.name for f in fields(Driver)}
        ):
            raise ProtocolError(f"drivers[{i}]: expected label, algo and optionally config, stochastic")
        d = dict(d)
        if quick:
            from hdsumo.agents.train import get_trainer

            try:
                budget = get_trainer(d["algo"]).budget_field
            except ValueError as e:
                raise ProtocolError(f"drivers[{i}]: {e}") from None
            if budget in budgets:
                d["config"] = {**d.get("config", {}), budget: budgets[budget]}
        drivers.append(Driver(**d))
    for key in ("train_recordings", "val_recordings", "test_recordings"):
        if key in raw:
            raw[key] = _recordings(raw[key], key)
    if raw.get("egos_per_recording") == "all":
        raw["egos_per_recording"] = None
    for key in ("seeds", "traffic", "expert_classes"):
        if key in raw:
            if not isinstance(raw[key], list):
                raise ProtocolError(f"{key} must be a list")
            raw[key] = tuple(raw[key])
    if "name" not in raw:
        raise ProtocolError("a protocol needs a name")
    try:
        return Protocol(drivers=tuple(drivers), **raw)
    except TypeError as e:
        raise ProtocolError(str(e)) from None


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
            old = json.loads(file.read_text())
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
        tmp = file.with_name(file.name + ".tmp")
        tmp.write_text(json.dumps(saved, indent=2))
        tmp.replace(file)


def _human_all_vehicles(paths: StudyPaths, recordings: list[int], k: int, root: str, status) -> Any:
    """Every recorded vehicle of the study's recordings as episode rows (cached in ``expert/``)."""
    import pandas as pd

    from hdsumo.converters.highd import recording_name
    from hdsumo.converters.scenario import load_scenario
    from hdsumo.paper_table import all_vehicle_episodes

    file = paths.expert / "human_all_vehicles.parquet"
    if file.is_file():
        return pd.read_parquet(file)
    t0 = time.perf_counter()
    rows = pd.concat(
        [all_vehicle_episodes(load_scenario(recording_name(r), root), k) for r in recordings],
        ignore_index=True,
    )
    tmp = file.with_name(file.name + ".tmp")
    rows.to_parquet(tmp)
    tmp.replace(file)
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
            jobs run there too, one task per run (:mod:`hdsumo.ray_training`). Not part of what is
            compared on resume.
    """
    from hdsumo.agents.train import STATE_FILE, VALIDATION_FILE, expert_data, run_training
    from hdsumo.backends import BACKENDS
    from hdsumo.builtin import ensure_scenarios
    from hdsumo.dataset import ExpertDataset
    from hdsumo.evaluate import EvalConfig, evaluate
    from hdsumo.ray_training import TrainJob
    from hdsumo.report import Reference, write_report

    if backend not in BACKENDS:  # before any stage: a typo must not train every run here first
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    paths = StudyPaths(Path(out))
    _check_protocol(paths, {"protocol": protocol.to_json(), "quick": quick, "highd_dir": highd_dir})
    stages = 5

    t0 = time.perf_counter()
    every = sorted({*protocol.train_recordings, *protocol.val_recordings, *protocol.test_recordings})
    status(f"[1/{stages}] scenarios: {len(every)} recordings ...")
    ensure_scenarios(every, highd_dir, scenario_root)
    status(f"[1/{stages}] scenarios ready under {scenario_root}/ ({time.perf_counter() - t0:.1f} s)")

    t0 = time.perf_counter()
    first = protocol.train_config(protocol.drivers[0], protocol.seeds[0], scenario_root, highd_dir)
    files = {"train": paths.expert / "train.npz", "val": paths.expert / "val.npz"}
    if files["train"].is_file() and (files["val"].is_file() or not protocol.val_recordings):
        train = ExpertDataset.load(files["train"])
        val = ExpertDataset.load(files["val"]) if protocol.val_recordings else None
        status(f"[2/{stages}] expert data: {len(train)} training pairs (built before)")
    else:
        status(f"[2/{stages}] expert data: building ...")
        train, val = expert_data(first, workers or protocol.workers, backend, ray_address)
        if val is not None:
            val.save(files["val"])
        train.save(files["train"])  # last: its presence says the stage is done
        held = len(val) if val is not None else 0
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
        cfg = protocol.train_config(driver, seed, scenario_root, highd_dir)
        jobs.append((head, TrainJob(cfg, dict(driver.config), run_dir)))
    if backend == "ray":  # one job per run on the cluster, each on one node
        from hdsumo.ray_training import train_on_ray

        t0 = time.perf_counter()
        heads = {job.label: head for head, job in jobs}
        for head, job in jobs:
            status(f"{head}: {'resuming' if (job.out / STATE_FILE).is_file() else 'training'} "
                   f"{job.cfg.algo} on Ray ...")  # fmt: skip
        trained = train_on_ray([job for _, job in jobs], (train, val), workers or protocol.workers,
                               ray_address, status=lambda m: status(f"[3/{stages}] {m}"))  # fmt: skip
        for job, summary in trained:
            status(_trained_line(heads[job.label], time.perf_counter() - t0, summary))
    else:
        for head, job in jobs:
            t0 = time.perf_counter()
            resume = (job.out / STATE_FILE).is_file()
            if not resume and job.out.exists():  # killed before its first checkpoint: nothing to keep
                shutil.rmtree(job.out)
            status(f"{head}: {'resuming' if resume else 'training'} {job.cfg.algo} ...")
            summary = run_training(job.cfg, job.overrides, job.out, resume=resume, status=lambda m: None,
                                   expert=(train, val))  # fmt: skip
            status(_trained_line(head, time.perf_counter() - t0, summary))

    folders = []
    for traffic in protocol.traffic:
        t0 = time.perf_counter()
        folder = paths.evaluation(traffic)
        policies = [str(paths.run(d, s)) for d, s in runs]
        stochastic = [str(paths.run(d, s)) for d, s in runs if d.stochastic]
        if protocol.rollouts > 1:  # a realism study: its floor beside the drivers
            from hdsumo.agents.constant import save_reference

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
        )
        status(f"[4/{stages}] evaluate, {traffic} traffic: {len(policies)} policies + Human ...")
        result = evaluate(config, folder, on_progress, warn=lambda m: status(f"warning: {m}"))
        took = time.perf_counter() - t0
        status(f"[4/{stages}] evaluate, {traffic} traffic: {result.ran} episodes run "
               f"({result.failed} failed), {result.skipped} done before ({took:.1f} s)")  # fmt: skip
        folders.append(folder)

    human_all = None
    if protocol.human_all_vehicles:
        human_all = _human_all_vehicles(paths, every, protocol.frames_per_action, scenario_root, status)
    ref = protocol.reference
    reference = Reference(dict(ref.get("values", {})), str(ref.get("source", "")), str(ref.get("note", "")))
    if quick:
        reference = replace(reference, note=(reference.note + " " if reference.note else "")
                            + "**A --quick study: every budget shrunk; not the result.**")  # fmt: skip
    written = write_report(folders, paths.report, reference, human_all, lambda m: status(f"warning: {m}"))
    status(f"[5/{stages}] report: {paths.report / 'report.md'}")
    return written
