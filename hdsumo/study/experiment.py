"""A whole study from one protocol file: convert, build expert data, train every driver for every seed,
evaluate them and the Human baseline on the test recordings in every traffic mode, and write the report.

The protocol (its TOML file, every key and its bounds) is :mod:`hdsumo.study.protocol`.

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

import csv
import io
import json
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from hdsumo.common.atomic import replacing, write_text
from hdsumo.common.deprecation import moved_attributes
from hdsumo.common.paths import SCENARIO_ROOT, finite_json
from hdsumo.eval.plan import MAX_WORKERS
from hdsumo.eval.results import seed_label
from hdsumo.study.protocol import Driver, Protocol, ProtocolError
from hdsumo.study.protocol_checks import whole

PROTOCOL_FILE = "protocol.json"


@dataclass(frozen=True)
class StudyPaths:
    root: Path

    @property
    def expert(self) -> Path:
        return self.root / "expert"

    def run(self, driver: Driver, seed: int) -> Path:
        return self.root / "runs" / seed_label(driver.label, seed)

    def evaluation(self, traffic: str) -> Path:
        return self.root / "eval" / traffic

    @property
    def report(self) -> Path:
        return self.root / "report"


def default_out_dir(protocol: Protocol, quick: bool) -> Path:
    """Where ``hdsumo experiment`` writes a study without ``--out``: ``results/NAME``, ``results/NAME-quick``
    with ``--quick``."""
    return Path("results") / (protocol.name + ("-quick" if quick else ""))


def resume_command(
    protocol_file: Path | str, out_dir: Path, scenario_root: Path, highd_dir: Path | None, quick: bool
) -> str:
    """The ``hdsumo experiment`` command that resumes an interrupted study: every option that says where the
    study's inputs are, so that a rerun from elsewhere resumes the same study."""
    return (
        f"hdsumo experiment {protocol_file} --out {out_dir} --scenario-root {scenario_root}"
        + (f" --highd-dir {highd_dir}" if highd_dir else "")
        + (" --quick" if quick else "")
    )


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
        whole("--workers", workers, 1, MAX_WORKERS)
    from hdsumo.agents.nets import check_device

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
        width = max([28, *(len(stage) for stage, _, _ in self.rows)])
        out = [f"{'stage':<{width}} {'runs':>7} {'seconds':>9} {'share':>6}"]
        out += [f"{stage:<{width}} {runs:>7} {s:>9.1f} {s / total:>6.1%}" for stage, runs, s in self.rows]
        return [*out, f"{'total':<{width}} {'':>7} {total:>9.1f} {1:>6.0%}"]

    def csv(self) -> str:
        total = sum(s for _, _, s in self.rows) or 1.0
        out = io.StringIO()
        writer = csv.writer(out, lineterminator="\n")  # quotes a stage name holding a comma
        writer.writerow(["stage", "runs", "seconds", "share"])
        writer.writerows([stage, runs, f"{s:.3f}", f"{s / total:.4f}"] for stage, runs, s in self.rows)
        return out.getvalue()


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
    ensure_scenarios(every, highd_dir, scenario_root, workers=workers or protocol.workers)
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
        from hdsumo.study.local_training import split_jobs, train_on_pool

        pooled, alone = split_jobs(jobs, workers or protocol.workers)
        if pooled:
            t0 = time.perf_counter()
            heads = {job.label: head for head, job in pooled}
            n = min(workers or protocol.workers, len(pooled))
            for head, job in pooled:
                status(f"{head}: {'resuming' if (job.out / STATE_FILE).is_file() else 'training'} "
                       f"{job.cfg.algo} on {n} local workers ...")  # fmt: skip
            val_file = files["val"] if val is not None else None
            for job, summary, seconds in train_on_pool([j for _, j in pooled], files["train"], val_file, n):
                status(_trained_line(heads[job.label], seconds, summary))
            algos = " + ".join(dict.fromkeys(job.cfg.algo for _, job in pooled))  # no comma: a CSV field
            times.add(f"train {algos} ({n} workers)", len(pooled), time.perf_counter() - t0)
        per_algo: dict[str, list[float]] = {}
        for head, job in alone:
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


# the protocol, its checks and its files moved to hdsumo.study.protocol and protocol_checks in 0.3
__getattr__ = moved_attributes(
    __name__,
    {
        **dict.fromkeys(
            ("SHIPPED", "shipped_protocols", "find_protocol", "shipped_descriptions", "load_protocol"),
            "hdsumo.study.protocol",
        ),
        **dict.fromkeys(
            (
                "DISCRETE_GRIDS",
                "QUICK_BUDGETS",
                "SEED_MAX",
                "MAX_SEEDS",
                "MAX_DRIVERS",
                "MAX_NAME",
            ),
            "hdsumo.study.protocol_checks",
        ),
        "TRAFFIC_MODES": "hdsumo.env.config",
    },
)
