"""``hdsumo evaluate``'s options as an evaluation: its config and folders, and the lines and table it prints.

The command line only parses its options and prints; what they mean is decided here.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from hdsumo.converters.highd import parse_recording_spec
from hdsumo.eval.evaluate import EvalConfig, save_reference
from hdsumo.eval.metrics import HEADLINE, summary_table

SHORT_HEADERS = {  # metrics.HEADLINE column -> its header where shorter (the full table: `hdsumo report`)
    "collision_rate": "coll./ep",
    "speed_mean": "v (km/h)",
    "acc_lon_mean": "a (m/s²)",
    "lane_changes_per_episode": "LC/ep",
}


@dataclass(frozen=True)
class EvaluateOptions:
    """The values of ``hdsumo evaluate``'s options that make its config (None: not given)."""

    policies: tuple[Path, ...]
    recordings: str  # a recording spec, e.g. "16-30"
    egos_per_recording: int
    all_egos: bool  # every eligible ego, whatever egos_per_recording says
    seed: int
    workers: int
    backend: str
    ray_address: str | None
    scenario_root: Path
    highd_dir: Path | None
    traffic: str
    egos_at_once: int
    stochastic: bool
    rollouts: int
    device: str
    constant_velocity: bool
    out_dir: Path | None


def plan_evaluation(o: EvaluateOptions) -> tuple[EvalConfig, Path]:
    """The evaluation's config and its results folder (default ``results/<policies>``, ``results/human``);
    with ``--constant-velocity``, once every option is checked, saves that driver in OUT/reference
    (:func:`hdsumo.eval.evaluate.save_reference`), which the config evaluates too.

    Raises:
        ValueError: a bad option. EvaluationError, OSError: the reference driver could not be saved.
    """
    out_dir = o.out_dir or Path("results") / ("-".join(p.resolve().name for p in o.policies) or "human")
    folders = [str(p) for p in o.policies]
    reference = None
    if o.constant_velocity:
        from hdsumo.agents.constant import LABEL

        reference = out_dir / "reference"
    config = EvalConfig(
        policies=(*folders, *([str(reference / LABEL)] if reference else [])),
        recordings=tuple(parse_recording_spec(o.recordings)),
        egos_per_recording=None if o.all_egos else o.egos_per_recording,
        seed=o.seed,
        workers=o.workers,
        backend=o.backend,
        ray_address=o.ray_address,
        scenario_root=str(o.scenario_root),
        highd_dir=str(o.highd_dir) if o.highd_dir else None,
        traffic=o.traffic,
        egos_at_once=o.egos_at_once,
        deterministic=not o.stochastic,
        rollouts=o.rollouts,
        device=o.device,
    )
    if reference is not None:
        save_reference(reference, folders)
    return config, out_dir


def result_line(out_dir: Path, result: Any) -> str:
    """An evaluation's :class:`hdsumo.eval.evaluate.EvalResult` in one line."""
    return (
        f"{out_dir}: {result.ran} episodes run ({result.failed} failed), {result.skipped} already done; "
        f"policies drove {result.km:.1f} km; {result.wall_s:.1f} s"
        + (f"; {result.retried} Ray task(s) retried" if result.retried else "")
    )


def headline_table(episodes: pd.DataFrame) -> tuple[list[str], list[list[str]]]:
    """The headers and rows of the headline metrics per policy (first rollouts), 3 significant digits."""
    summary = summary_table(episodes[episodes["rollout"] == 0])
    headers = ["policy", *(SHORT_HEADERS.get(n, n) for n in HEADLINE)]
    rows = [[str(row["policy"]), *(f"{row[n]:.3g}" for n in HEADLINE)] for _, row in summary.iterrows()]
    return headers, rows
