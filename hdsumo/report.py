"""The comparison of one or more evaluations, laid out like the seed paper's table: one column per policy
plus Human, one row per metric; and its figures (per-recording mean velocity and acceleration as in the
paper, speed / acceleration / jerk / headway distributions, collision rate per recording).

Written into the report folder: ``report.md``, ``comparison.csv``, ``comparison.json``,
``per_recording.csv`` and ``*.png``.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import pandas as pd

import hdsumo
from hdsumo.evaluate import MANIFEST, ResultsError, load_episodes, read_manifest
from hdsumo.metrics import AGGREGATES, HISTOGRAM_BINS, HUMAN, pooled, summary_table

TABLE_ROWS = (  # the paper's rows first, then what the field reports now
    "episodes",
    "collisions",
    "collision_rate",
    "collisions_at_fault",
    "collisions_not_at_fault",
    "speed_mean",
    "acc_lon_mean",
    "lane_changes_per_episode",
    "collisions_per_1000km",
    "off_road_rate",
    "km",
    "acc_lon_abs_mean",
    "jerk_lon_abs_mean",
    "near_miss_rate",
    "thw_min_median",
    "log_div_mean",
    "log_div_final",
    "comfortable_rate",
    "kl_speed",
    "kl_acc_lon",
    "kl_jerk_lon",
    "kl_thw",
    "handed_over_per_episode",
)
FIGURE_DPI = 120
AXIS_LABELS = {  # distribution name -> (axis label, unit as printed)
    "speed": ("speed", "km/h"),
    "acc_lon": ("longitudinal acceleration", "m/s²"),
    "jerk_lon": ("longitudinal jerk", "m/s³"),
    "thw": ("time headway to the preceding vehicle", "s"),
}


class ReportError(ValueError):
    """A results folder is missing or holds no episodes."""


def load_runs(folders: Iterable[Path | str]) -> tuple[pd.DataFrame, list[str]]:
    """Episodes of several results folders, and the policy labels in order (Human first).

    A label used by two folders for different policy folders is suffixed with its results folder's name;
    the Human rows of the same (recording, ego) are kept once.
    """
    frames, order, seen_dirs = [], [HUMAN], {}
    for folder in map(Path, folders):
        if not (folder / MANIFEST).is_file():
            raise ReportError(f"{folder}: not a results folder (no {MANIFEST}; run `hdsumo evaluate` first)")
        try:
            manifest, episodes = read_manifest(folder), load_episodes(folder)
        except ResultsError as e:  # a damaged file, named
            raise ReportError(str(e)) from None
        if not len(episodes):
            continue
        rename = {}
        for p in manifest.get("policies", []):
            label = p["label"]
            if seen_dirs.get(label, p["folder"]) != p["folder"]:
                rename[label] = f"{label} ({folder.name})"
            seen_dirs.setdefault(label, p["folder"])
        episodes["policy"] = episodes["policy"].replace(rename)
        labels = [rename.get(p["label"], p["label"]) for p in manifest.get("policies", [])]
        for label in [*labels, *sorted(episodes["policy"].unique())]:  # the order they were given in
            if label not in order:
                order.append(str(label))
        frames.append(episodes)
    if not frames:
        raise ReportError("no finished episodes in " + ", ".join(map(str, folders)))
    df = pd.concat(frames, ignore_index=True)
    df = df.drop_duplicates(["policy", "recording", "ego_id"], keep="first").reset_index(drop=True)
    order = [p for p in order if p in set(df["policy"])]
    return df, order


def comparison_table(episodes: pd.DataFrame, order: list[str]) -> pd.DataFrame:
    """Rows: :data:`TABLE_ROWS` (index ``metric``, column ``unit``); columns: the policies in ``order``."""
    summary = summary_table(episodes).set_index("policy")
    table = summary.loc[order, list(TABLE_ROWS)].T
    table.insert(0, "unit", [AGGREGATES[n].unit for n in TABLE_ROWS])
    table.index.name = "metric"
    return table


def _fmt(value: float) -> str:
    if not np.isfinite(value):
        return "–"
    if float(value).is_integer() and abs(value) < 1e6:
        return f"{int(value)}"
    return f"{value:.3g}" if abs(value) < 1 else f"{value:.2f}"


def markdown(table: pd.DataFrame) -> str:
    cols = [c for c in table.columns if c != "unit"]
    lines = ["| metric | unit | " + " | ".join(cols) + " |", "|---|---|" + "---:|" * len(cols)]
    for name, row in table.iterrows():
        cells = " | ".join(_fmt(float(row[c])) for c in cols)
        lines.append(f"| {name} | {row['unit']} | {cells} |")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------- figures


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
    fig.savefig(path, dpi=FIGURE_DPI)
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
    fig.savefig(path, dpi=FIGURE_DPI)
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
    fig.savefig(path, dpi=FIGURE_DPI)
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


# ---------------------------------------------------------------------------------------------- report


def write_report(results: Iterable[Path | str], out_dir: Path | str | None = None) -> list[Path]:
    """Write the table (Markdown, CSV, JSON), the per-recording CSV and the figures; returns the files."""
    results = [Path(r) for r in results]
    if not results:
        raise ReportError("give at least one results folder")
    episodes, order = load_runs(results)
    out = Path(out_dir) if out_dir is not None else results[0] / "report"
    out.mkdir(parents=True, exist_ok=True)
    table = comparison_table(episodes, order)
    table.to_csv(out / "comparison.csv")
    json_table = {
        p: {m: (None if not np.isfinite(v) else float(v)) for m, v in table[p].items()} for p in order
    }
    (out / "comparison.json").write_text(
        json.dumps(
            {
                "hdsumo_version": hdsumo.__version__,
                "results": [str(r) for r in results],
                "units": table["unit"].to_dict(),
                "table": json_table,
            },
            indent=2,
        )  # fmt: skip
    )
    per_rec = summary_table(episodes, by_recording=True)
    per_rec.to_csv(out / "per_recording.csv", index=False)
    pngs = figures(episodes, order, out)
    recs = sorted(episodes["recording"].unique())
    lines = [
        "# hdsumo evaluation",
        "",
        f"Results: {', '.join(str(r) for r in results)}; {len(recs)} recording(s) "
        f"({', '.join(r.replace('track_', '') for r in recs)}); hdsumo {hdsumo.__version__}.",
        "",
        markdown(table),
        "",
        "Metric definitions:",
        "",
        *(f"- `{n}` [{AGGREGATES[n].unit}]: {AGGREGATES[n].description}" for n in TABLE_ROWS),
        "",
        *(f"![{p.stem}]({p.name})" for p in pngs),
        "",
    ]
    (out / "report.md").write_text("\n".join(lines))
    return [
        out / "report.md",
        out / "comparison.csv",
        out / "comparison.json",
        out / "per_recording.csv",
        *pngs,
    ]
