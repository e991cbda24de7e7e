"""The report's figures (:func:`hdsumo.study.report.write_report`): per-recording mean velocity and
acceleration as in the seed paper, the speed / acceleration / jerk / headway distributions, and the collision
rate per recording; PNG files, one colour per policy (Human black and dashed).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from hdsumo.common.atomic import replacing
from hdsumo.eval.metrics import HISTOGRAM_BINS, HUMAN, pooled, summary_table

FIGURE_DPI = 120
AXIS_LABELS = {  # distribution name -> (axis label, unit as printed)
    "speed": ("speed", "km/h"),
    "acc_lon": ("longitudinal acceleration", "m/s²"),
    "jerk_lon": ("longitudinal jerk", "m/s³"),
    "thw": ("time headway to the preceding vehicle", "s"),
}


def _colours(order: list[str]) -> dict[str, object]:
    import matplotlib

    cmap = matplotlib.colormaps["tab10"]
    return {p: "black" if p == HUMAN else cmap(i % 10) for i, p in enumerate(order)}


def _per_recording_figure(per_rec: pd.DataFrame, order: list[str], panels, path: Path, title: str) -> Path:
    import matplotlib.pyplot as plt

    recs = sorted(per_rec["recording"].unique())
    x = np.arange(len(recs))
    colours = _colours(order)
    fig, axes = plt.subplots(len(panels), 1, figsize=(max(6.0, 0.45 * len(recs) + 3), 3.2 * len(panels)),
                             squeeze=False, sharex=True)  # fmt: skip
    for ax, (metric, ylabel) in zip(axes[:, 0], panels, strict=True):
        for p in order:
            sub = per_rec[per_rec["policy"] == p].set_index("recording").reindex(recs)
            ax.plot(x, sub[metric].to_numpy(dtype=float), marker="o", ms=4, lw=1.5 if p == HUMAN else 1.0,
                    ls="--" if p == HUMAN else "-", color=colours[p], label=p)  # fmt: skip
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xticks(x, [r.replace("track_", "") for r in recs])
    axes[-1, 0].set_xlabel("recording")
    axes[0, 0].set_title(title)
    axes[0, 0].legend(fontsize=8, ncols=min(len(order), 4), loc="best")
    fig.tight_layout()
    with replacing(path) as tmp:
        fig.savefig(tmp, dpi=FIGURE_DPI)
    plt.close(fig)
    return path


def _distributions_figure(episodes: pd.DataFrame, order: list[str], path: Path) -> Path:
    import matplotlib.pyplot as plt

    colours = _colours(order)
    names = list(HISTOGRAM_BINS)
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5))
    for ax, name in zip(axes.ravel(), names, strict=True):
        bins = HISTOGRAM_BINS[name]
        lo, hi = bins[0], bins[-1]
        values = {p: pooled(episodes[episodes["policy"] == p], name) for p in order}
        both = np.concatenate([v for v in values.values() if len(v)] or [np.zeros(1)])
        # zoom on where the data is (the fixed bins span every plausible value), keeping the bin edges
        q_lo, q_hi = np.quantile(both, [0.005, 0.995])
        edges = bins[(bins >= q_lo - (bins[1] - bins[0])) & (bins <= q_hi + (bins[1] - bins[0]))]
        if len(edges) < 3:
            edges = bins
        for p in order:
            v = np.clip(values[p], lo, hi)
            if len(v):
                ax.hist(v, bins=edges, density=True, histtype="step", lw=1.8 if p == HUMAN else 1.2,
                        ls="--" if p == HUMAN else "-", color=colours[p], label=p)  # fmt: skip
        label, unit = AXIS_LABELS[name]
        ax.set_xlabel(f"{label} [{unit}]")
        ax.set_ylabel(f"density [1/({unit})]")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("Distributions over all decision steps")
    fig.tight_layout()
    with replacing(path) as tmp:
        fig.savefig(tmp, dpi=FIGURE_DPI)
    plt.close(fig)
    return path


def _collision_figure(per_rec: pd.DataFrame, order: list[str], path: Path) -> Path:
    import matplotlib.pyplot as plt

    policies = [p for p in order if p != HUMAN]
    recs = sorted(per_rec["recording"].unique())
    x = np.arange(len(recs))
    colours = _colours(order)
    width = 0.8 / max(len(policies), 1)
    fig, ax = plt.subplots(figsize=(max(6.0, 0.45 * len(recs) + 3), 3.5))
    for i, p in enumerate(policies):
        sub = per_rec[per_rec["policy"] == p].set_index("recording").reindex(recs)
        ax.bar(x + (i - (len(policies) - 1) / 2) * width, 100 * sub["collision_rate"].to_numpy(dtype=float),
               width, color=colours[p], label=p)  # fmt: skip
    ax.set_xticks(x, [r.replace("track_", "") for r in recs])
    ax.set_xlabel("recording")
    ax.set_ylabel("collision rate [% of episodes]")
    ax.set_title("Collision rate per recording (recorded drivers: 0 by construction)")
    ax.grid(alpha=0.3, axis="y")
    if policies:
        ax.legend(fontsize=8)
    fig.tight_layout()
    with replacing(path) as tmp:
        fig.savefig(tmp, dpi=FIGURE_DPI)
    plt.close(fig)
    return path


def figures(episodes: pd.DataFrame, order: list[str], out_dir: Path) -> list[Path]:
    """Write the report's PNG figures into ``out_dir``."""
    import matplotlib

    matplotlib.use("Agg")  # headless: reports are written on servers and in CI
    per_rec = summary_table(episodes, by_recording=True)
    return [
        _per_recording_figure(per_rec, order, [("speed_mean", "mean velocity [km/h]")],
                              out_dir / "velocity_per_recording.png", "Mean velocity per recording"),
        _per_recording_figure(per_rec, order, [("acc_lon_mean", "mean acceleration [m/s²]"),
                                               ("acc_lon_abs_mean", "mean |acceleration| [m/s²]")],
                              out_dir / "acceleration_per_recording.png",
                              "Mean longitudinal acceleration per recording"),
        _distributions_figure(episodes, order, out_dir / "distributions.png"),
        _collision_figure(per_rec, order, out_dir / "collision_rate_per_recording.png"),
    ]  # fmt: skip
