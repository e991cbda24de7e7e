"""``hdsumo train``'s options as a run: the checks, the run and algorithm configs, and the lines it prints.

The command line only parses its options and prints; every rule about what they mean is here. Messages name
the options (``--epochs``, ``--config``) as the command line spells them.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hdsumo.agents.train import TrainConfig, Trainer
from hdsumo.converters.highd import parse_recording_spec


@dataclass(frozen=True)
class TrainOptions:
    """The values of ``hdsumo train``'s options (None: not given)."""

    algo: str
    train_recordings: str  # a recording spec, e.g. "1-15"
    val_recordings: str  # a recording spec, or "none"
    seed: int
    action_type: str
    scenario_root: Path
    device: str  # as given ("auto" stays auto): each --resume resolves it again
    highd_dir: Path | None = None
    epochs: int | None = None
    timesteps: int | None = None
    workers: int | None = None
    val_episodes: int | None = None
    config_file: Path | None = None
    out_dir: Path | None = None  # the run folder (None: runs/ALGO)


def plan_run(o: TrainOptions) -> tuple[type[Trainer], TrainConfig, dict[str, Any], Path]:
    """The trainer, the run config, the algorithm config overrides and the run folder (default
    ``runs/ALGO``) the options ask for.

    Raises:
        ValueError: an unknown ``--algo``, a budget option of the other kind of learner, an unreadable
            ``--config`` file, or a bad run field; the message says which.
    """
    from hdsumo.agents.train import get_trainer

    try:
        trainer_cls = get_trainer(o.algo)
    except ValueError as e:
        raise ValueError(f"--algo: {e}") from None
    offline = trainer_cls.budget_field == "epochs"
    if (o.timesteps is not None or o.workers is not None) and offline:
        raise ValueError(f"{o.algo} trains offline: give --epochs, not --timesteps/--workers")
    if o.epochs is not None and not offline:
        raise ValueError(f"{o.algo} trains in the environment: give --timesteps, not --epochs")
    file_cfg = read_config_file(o.config_file) if o.config_file is not None else {}
    algo_overrides = dict(file_cfg.get("algo", {}))
    for name, value in (("epochs", o.epochs), ("timesteps", o.timesteps), ("n_envs", o.workers)):
        if value is not None:
            algo_overrides[name] = value
    try:
        run_fields = dict(file_cfg.get("run", {})) | {
            "algo": o.algo,
            "train_recordings": parse_recording_spec(o.train_recordings),
            "val_recordings": []
            if o.val_recordings.lower() == "none"
            else parse_recording_spec(o.val_recordings),
            "highd_dir": str(o.highd_dir) if o.highd_dir else None,
            "scenario_root": str(o.scenario_root),
            "action_type": o.action_type,
            "seed": o.seed,
            "device": o.device,
        }
        if o.val_episodes is not None:
            run_fields["val_episodes"] = o.val_episodes
        config = TrainConfig(**run_fields)
    except TypeError as e:  # a --config "run" field TrainConfig does not have
        raise ValueError(str(e)) from None
    return trainer_cls, config, algo_overrides, o.out_dir or Path("runs") / o.algo


def read_config_file(path: Path) -> dict[str, Any]:
    """``--config``'s JSON: an object with ``"run"`` and/or ``"algo"`` (a run's config.json)."""
    try:
        file_cfg = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise ValueError(f"--config {path}: {e}") from None
    if not isinstance(file_cfg, dict) or not set(file_cfg) <= {"run", "algo", "hdsumo_version"}:
        raise ValueError(f'--config {path}: expected an object with "run" and/or "algo"')
    return file_cfg


def progress_line(unit: str, step: int, metrics: dict[str, float]) -> str:
    """One logged step's metrics (the discriminator's left out), e.g. ``epoch 3: loss 0.12``."""
    shown = {
        k.removeprefix("train/").removeprefix("time/").removeprefix("rollout/"): v
        for k, v in metrics.items()
        if not k.startswith("disc/")
    }
    text = ", ".join(f"{k} {v:.4g}" for k, v in shown.items())
    return f"{unit[:-1]} {step}: {text}"


def summary_line(algo: str, summary: dict[str, Any], unit: str, seconds: float, out: Path) -> str:
    """The finished run in one line: its budget, time and folder, and its validation figures."""
    off = summary.get("offline", {})
    line = f"{algo}: {summary['progress'][unit]} {unit} in {seconds:.1f} s -> {out}"
    if off:
        line += (
            f"; held-out rmse lon {off['rmse_lon']:.3f} / lat {off['rmse_lat']:.3f} m/s^2 "
            f"(constant: {off['baseline_rmse_lon']:.3f} / {off['baseline_rmse_lat']:.3f})"
        )
    if cl := summary.get("closed_loop"):
        line += f"; {cl['episodes']} episodes, collision rate {cl['collision_rate']:.2f}"
    return line


def interrupted_line(algo: str, out: Path) -> str:
    """What a Ctrl-C leaves: the command that resumes the run, or that nothing was saved yet."""
    from hdsumo.agents.train import STATE_FILE

    if (out / STATE_FILE).is_file():
        return f"interrupted; resume with: hdsumo train --algo {algo} --out {out} --resume"
    # still building the expert data: no checkpoint to resume from
    return f"interrupted before the first checkpoint; nothing was saved in {out}: rerun without --resume"
