"""The comparison of one or more evaluations, laid out like the seed paper's table: one column per policy
plus Human, one row per metric; and its figures (per-recording mean velocity and acceleration as in the
paper, speed / acceleration / jerk / headway distributions, collision rate per recording).

Written into the report folder: ``report.md``, ``comparison.csv``, ``comparison.json``, ``table3.json``
(the seed paper's Table 3 of each results folder, with intervals: :mod:`hdsumo.study.paper_table`),
``realism.csv`` (the realism score per driver: :mod:`hdsumo.eval.realism`), ``pairwise.json`` (each driver
against the others: :mod:`hdsumo.study.pairwise`), ``per_recording.csv`` and ``*.png``
(:mod:`hdsumo.study.report_figures`).

Every table but the realism score counts one episode per (policy, ego): rollout 0 (``--rollouts`` adds
episodes of the same egos for the realism score's distributions, which would otherwise be counted R times).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass
from pathlib import Path
from urllib.parse import quote

import numpy as np
import pandas as pd

import hdsumo
from hdsumo.common.atomic import replacing, write_text
from hdsumo.common.deprecation import moved_attributes
from hdsumo.common.errors import ResultsError
from hdsumo.common.paths import finite_json
from hdsumo.eval.metrics import AGGREGATES, HUMAN, TABLE_ROWS, summary_table
from hdsumo.eval.realism import FEATURES, REALISM, driver_table, score_table
from hdsumo.eval.results import MANIFEST, MANIFEST_DEFAULTS, load_episodes, read_manifest
from hdsumo.study.pairwise import PAIRWISE_FILE, pairwise, pairwise_json, pairwise_lines
from hdsumo.study.paper_table import HUMAN_ALL, escape_markdown, paper_table
from hdsumo.study.paper_table import figure as paper_figure
from hdsumo.study.paper_table import markdown as paper_markdown
from hdsumo.study.report_figures import figures
from hdsumo.study.videos import video_links

BROKEN_RATE = 0.25
"""A column that leaves the road or collides in more than this share of its episodes is flagged as a
broken run, and a table must not let one pass for a result: the recorded drivers do neither, and the
trained drivers of docs/results.md leave the road in at most 3 % of their episodes."""
FLAGGED_METRICS = {"off_road_rate": "left the road", "collision_rate": "collided"}
"""The per-episode rates (rows of :data:`hdsumo.eval.metrics.TABLE_ROWS`) a column is flagged on, and what
they say it did."""


@dataclass(frozen=True)
class Flag:
    """A column whose ``metric`` (a :data:`FLAGGED_METRICS` rate) exceeds :data:`BROKEN_RATE`."""

    column: str
    metric: str
    rate: float

    @property
    def message(self) -> str:
        return (
            f"{self.column} {FLAGGED_METRICS[self.metric]} in {100 * self.rate:.0f} % of its episodes; "
            "treat its figures as a broken run, not a result."
        )


def broken_columns(table: pd.DataFrame) -> list[Flag]:
    """The columns of a :func:`comparison_table` that leave the road or collide in more than
    :data:`BROKEN_RATE` of their episodes, in column order."""
    flags = []
    for column in (c for c in table.columns if c != "unit"):
        for metric in FLAGGED_METRICS:
            rate = float(table.loc[metric, column])
            if np.isfinite(rate) and rate > BROKEN_RATE:
                flags.append(Flag(str(column), metric, rate))
    return flags


class ReportError(ValueError):
    """A results folder is missing or holds no episodes."""


@dataclass(frozen=True)
class Reference:
    """Published figures to print beside the measured ones: ``values[driver][row]`` (rows of
    :data:`hdsumo.study.paper_table.ROWS`), where they come from, and a note on how to read them."""

    values: dict[str, dict[str, float]]
    source: str = ""
    note: str = ""


SETTINGS = ("traffic", "egos_at_once", "seed", "egos_per_recording", "human_frames_per_action")
"""Manifest settings that change what a policy's episodes mean (with the policy's own ``deterministic``),
in the order a label names them: :data:`hdsumo.eval.results.FIXED_SETTINGS`, traffic first."""


def _setting(manifest: dict, key: str) -> object:
    """A manifest's setting; older manifests lack some, which meant the default."""
    return manifest.get(key, MANIFEST_DEFAULTS.get(key))


def _settings(manifest: dict, policy: dict | None) -> dict[str, object]:
    out = {k: _setting(manifest, k) for k in SETTINGS}
    if policy is not None:
        out["deterministic"] = policy.get("deterministic", manifest.get("deterministic", True))
    return out


def data_source(results: Iterable[Path | str]) -> str:
    """What the evaluated recordings are, from their scenarios' ``generator`` record: built-in recordings of
    a generator version, highD files (no record), or scenario folders no longer where the manifest says."""
    from hdsumo.datatypes.scenario import SCENARIO_FILE

    kinds: set[str] = set()
    for folder in results:
        manifest = read_manifest(folder)
        root = Path(str(manifest.get("scenario_root", "")))
        for name in manifest.get("recordings", []):
            try:
                generator = finite_json((root / str(name) / SCENARIO_FILE).read_text()).get("generator")
            except (OSError, ValueError, AttributeError):
                kinds.add("scenario folders not found")
                continue
            if isinstance(generator, dict):
                kinds.add(
                    f"synthetic recordings of {escape_markdown(generator.get('generator'))} "
                    f"version {escape_markdown(generator.get('version'))}"
                )
            else:
                kinds.add(
                    "recordings without a generator record (highD files, or built-in ones of version < 3)"
                )
    return "; ".join(sorted(kinds)) or "no recordings"


def distinct_names(folders: Iterable[Path]) -> dict[Path, str]:
    """Each folder's shortest trailing path that no other of ``folders`` ends in (``replay`` alone, or
    ``demo/eval/replay`` beside ``other/eval/replay``): what tells two studies' evaluations apart."""
    folders = list(dict.fromkeys(folders))
    parts = {f: f.resolve().parts for f in folders}
    names: dict[Path, str] = {}
    for f in folders:
        for n in range(1, len(parts[f]) + 1):
            tail = parts[f][-n:]
            if not any(g != f and parts[g][-n:] == tail for g in folders):
                break
        names[f] = Path(*tail).as_posix() if tail else str(f)
    return names


def _human_identity(manifest: dict) -> tuple[None, dict[str, object]]:
    # the recorded drivers depend only on the decision interval they are scored at (older manifests lack it)
    return None, {"human_frames_per_action": _setting(manifest, "human_frames_per_action")}


def load_runs(folders: Iterable[Path | str]) -> tuple[pd.DataFrame, list[str]]:
    """Episodes of several results folders, and the policy labels in order (Human first).

    One label in two folders is one column when it is the same policy folder evaluated with the same
    settings (its episodes are the same); otherwise each is labelled by what differs (``mdn-bc
    (traffic=reactive)``), or by its results folder's name when only the policy folders differ. The Human
    rows of the same (recording, ego) are kept once while they are scored at the same decision interval.
    """
    loaded = []
    for folder in map(Path, folders):
        if not (folder / MANIFEST).is_file():
            raise ReportError(f"{folder}: not a results folder (no {MANIFEST}; run `hdsumo evaluate` first)")
        try:
            manifest = read_manifest(folder)
            episodes = load_episodes(folder, manifest=manifest)  # only what the manifest declares
        except ResultsError as e:  # a damaged file, named
            raise ReportError(str(e)) from None
        loaded.append((folder, manifest, episodes))
    names = distinct_names(folder for folder, _, _ in loaded)
    # every (label, folder) an identity: the policy folder (None for Human) and its settings
    seen: dict[str, list[tuple[str | None, dict]]] = {}
    for _, manifest, _ in loaded:
        for p in manifest.get("policies", []):
            seen.setdefault(p["label"], []).append((p["folder"], _settings(manifest, p)))
        seen.setdefault(HUMAN, []).append(_human_identity(manifest))

    def label_of(label: str, folder: Path, identity: tuple[str | None, dict]) -> str:
        variants = [v for i, v in enumerate(seen[label]) if v not in seen[label][:i]]
        if len(variants) == 1:
            return label
        differ = [k for k in identity[1] if len({repr(v[1].get(k)) for v in variants}) > 1]
        if differ:
            return f"{label} ({', '.join(f'{k}={identity[1][k]}' for k in differ)})"
        return label if identity == variants[0] else f"{label} ({names[folder]})"

    frames, order = [], [HUMAN]
    for folder, manifest, episodes in loaded:
        if not len(episodes):
            continue
        rename = {p["label"]: label_of(p["label"], folder, (p["folder"], _settings(manifest, p)))
                  for p in manifest.get("policies", [])}  # fmt: skip
        rename[HUMAN] = label_of(HUMAN, folder, _human_identity(manifest))
        episodes = episodes.assign(policy=episodes["policy"].replace(rename))
        for label in [rename[HUMAN], *(rename[p["label"]] for p in manifest.get("policies", []))]:
            if label not in order:
                order.append(str(label))
        frames.append(episodes)
    if not frames:
        raise ReportError("no finished episodes in " + ", ".join(map(str, folders)))
    df = pd.concat(frames, ignore_index=True)
    # the same label is now the same policy with the same settings: its episodes are the same
    df = df.drop_duplicates(["policy", "recording", "ego_id", "rollout"], keep="first").reset_index(drop=True)
    order = [p for p in order if p in set(df["policy"])]
    return df, order


def first_rollouts(episodes: pd.DataFrame) -> pd.DataFrame:
    """One episode per (policy, ego): rollout 0, what every table but the realism score counts."""
    return episodes[episodes["rollout"] == 0].reset_index(drop=True) if "rollout" in episodes else episodes


def realism_lines(
    episodes: pd.DataFrame, order: list[str], per_rec: pd.DataFrame | None = None
) -> tuple[list[str], pd.DataFrame]:
    """The realism section of the report (Markdown lines) and its table; none without ``realism_*``.
    ``per_rec``: :func:`hdsumo.eval.realism.score_table` of ``episodes``, where computed already."""
    from hdsumo.agents.constant import LABEL as FLOOR

    table = driver_table(episodes, order, per_rec)
    if not len(table):
        return [], table
    names = [f.name for f in FEATURES]
    lines = [
        "## Realism: how likely are the human logs under each driver's rollouts?",
        "",
        "WOSAC's realism meta-metric adapted to highway driving (`hdsumo/eval/realism.py`, where the "
        "features, bins and weights are tabled): per ego a histogram of each feature over the driver's "
        "rollouts, the human's logged values scored by their likelihood under it, a weighted sum of the "
        "features' likelihoods, between 0 and 1; mean over test recordings (and a driver's seeds), with a "
        "95 % bootstrap interval over them. "
        f"`{HUMAN}` is the logs scored against themselves (the upper bound: even the logs score below 1); "
        f"`{FLOOR}` (where evaluated, `--constant-velocity`) holds its speed and lane: a floor. A "
        "deterministic driver has one rollout per ego; `--rollouts R --stochastic` gives a sampler R.",
        "",
        "| driver | rollouts per ego | realism [95 % CI] | " + " | ".join(names) + " |",
        "|---|---:|---|" + "---:|" * len(names),
    ]
    for _, row in table.iterrows():
        who = f"{row['driver']} (upper bound)" if row["driver"] == HUMAN else str(row["driver"])
        who = f"{who} (floor)" if row["driver"] == FLOOR else who
        who = escape_markdown(f"{who} ({row['seeds']} seeds)" if row["seeds"] > 1 else who)
        cells = " | ".join(f"{row[n]:.3f}" if np.isfinite(row[n]) else "–" for n in names)
        interval = f"{row[REALISM]:.3f} [{row['low']:.3f}, {row['high']:.3f}]"
        lines.append(f"| {who} | {row['rollouts']:.3g} | {interval} | {cells} |")
    return [*lines, ""], table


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
    head = " | ".join(map(escape_markdown, cols))
    lines = [f"| metric | unit | {head} |", "|---|---|" + "---:|" * len(cols)]
    for name, row in table.iterrows():
        cells = " | ".join(_fmt(float(row[c])) for c in cols)
        lines.append(f"| {name} | {row['unit']} | {cells} |")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------- report


def _describe(manifest: dict) -> str:
    sampled = [p["label"] for p in manifest.get("policies", []) if not p.get("deterministic", True)]
    parts = [f"traffic {manifest.get('traffic', 'replay')}"]
    if manifest.get("egos_at_once", 1) > 1:
        parts.append(f"{manifest['egos_at_once']} egos at once")
    parts.append(f"stochastic acting: {', '.join(sampled)}" if sampled else "deterministic acting")
    return ", ".join(parts)


def paper_sections(
    results: list[Path], out: Path, reference: Reference | None = None, human_all: pd.DataFrame | None = None
) -> tuple[list[str], list[Path], dict]:
    """The seed paper's Table 3 of each results folder (one setting each): Markdown lines, figures, JSON;
    ``human_all`` (:func:`hdsumo.study.paper_table.all_vehicle_episodes` rows) adds the every-vehicle
    Human."""
    lines, pngs, data = ["## The seed paper's Table 3", ""], [], {}
    names = distinct_names(results)  # two studies' eval/replay are two sections, two figures
    if reference is not None and reference.note:
        lines += [escape_markdown(reference.note), ""]
    for folder in results:
        episodes, order = load_runs([folder])
        episodes = first_rollouts(episodes)
        if human_all is not None and len(human_all):
            episodes = pd.concat([episodes, human_all], ignore_index=True)
            order = [HUMAN, HUMAN_ALL, *(p for p in order if p != HUMAN)]
        manifest = read_manifest(folder)  # load_runs read it safely just before
        name = names[folder]
        table = paper_table(episodes, order)
        published = reference.values if reference is not None else None
        source = reference.source if reference is not None else ""
        lines += [
            f"### {escape_markdown(name)}: {escape_markdown(_describe(manifest))}",
            "",
            paper_markdown(table, published, source),
            "",
        ]
        png = paper_figure(
            table, out / f"table3_{name.replace('/', '_')}.png", published, f"{name}: {_describe(manifest)}"
        )
        lines += [f"![table3 {escape_markdown(name)}]({quote(png.name)})", ""]
        pngs.append(png)
        data[name] = {"settings": _describe(manifest), **table.to_dict()}
    return lines, pngs, data


def write_report(
    results: Iterable[Path | str],
    out_dir: Path | str | None = None,
    reference: Reference | None = None,
    human_all: pd.DataFrame | None = None,
    warn: Callable[[str], None] | None = None,
) -> list[Path]:
    """Write the table (Markdown, CSV, JSON), the seed paper's Table 3 of each folder (``table3.json``, with
    ``reference``'s published figures beside where given), the per-recording CSV and the figures; returns
    the files. Each column :func:`broken_columns` flags gets a warning at the top of ``report.md``, an
    entry in ``comparison.json``'s ``flags`` and a call of ``warn`` with its message."""
    results = [Path(r) for r in results]
    if not results:
        raise ReportError("give at least one results folder")
    every, order = load_runs(results)
    episodes = first_rollouts(every)
    out = Path(out_dir) if out_dir is not None else results[0] / "report"
    out.mkdir(parents=True, exist_ok=True)
    # written last, as the mark of a whole report: until then the folder holds none (not the last one's,
    # which the files rewritten before it would no longer match)
    (out / "report.md").unlink(missing_ok=True)
    scores = score_table(every)  # the realism score per (policy, recording): the costly part, once
    realism, realism_table = realism_lines(every, order, scores)
    with replacing(out / "realism.csv") as tmp:
        realism_table.to_csv(tmp, index=False)
    compared = pairwise(episodes, scores, order)
    write_text(out / PAIRWISE_FILE, json.dumps(pairwise_json(compared), indent=2))
    table = comparison_table(episodes, order)
    with replacing(out / "comparison.csv") as tmp:
        table.to_csv(tmp)
    flags = broken_columns(table)
    for flag in flags:
        if warn is not None:
            warn(flag.message)
    json_table = {
        p: {m: (None if not np.isfinite(v) else float(v)) for m, v in table[p].items()} for p in order
    }
    write_text(
        out / "comparison.json",
        json.dumps(
            {
                "hdsumo_version": hdsumo.__version__,
                "results": [str(r) for r in results],
                "units": table["unit"].to_dict(),
                "table": json_table,
                "flags": [asdict(f) | {"threshold": BROKEN_RATE, "message": f.message} for f in flags],
            },
            indent=2,
        ),  # fmt: skip
    )
    per_rec = summary_table(episodes, by_recording=True)
    with replacing(out / "per_recording.csv") as tmp:
        per_rec.to_csv(tmp, index=False)
    pngs = figures(episodes, order, out)
    paper_lines, paper_pngs, paper_json = paper_sections(results, out, reference, human_all)
    write_text(out / "table3.json", json.dumps(paper_json, indent=2))
    recs = sorted(episodes["recording"].unique())
    lines = [
        "# hdsumo evaluation",
        "",
        f"Results: {', '.join(escape_markdown(r) for r in results)}; {len(recs)} recording(s) "
        f"({', '.join(escape_markdown(r.replace('track_', '')) for r in recs)}); "
        f"hdsumo {hdsumo.__version__}.",
        "",
        f"Data: {data_source(results)}.",
        "",
        *(line for f in flags for line in (f"**Warning:** {escape_markdown(f.message)}", "")),
        *paper_lines,
        *realism,
        *pairwise_lines(compared, escape_markdown),
        "## Every metric",
        "",
        "Pooled over every episode of a column (a driver's seeds are separate columns here).",
        "",
        markdown(table),
        "",
        "Metric definitions:",
        "",
        *(f"- `{n}` [{AGGREGATES[n].unit}]: {AGGREGATES[n].description}" for n in TABLE_ROWS),
        "",
        *(f"![{p.stem}]({p.name})" for p in pngs),
        "",
        *video_links(results, out),
    ]
    write_text(out / "report.md", "\n".join(lines))  # last: a report.md says the report is whole
    return [
        out / "report.md",
        out / "comparison.csv",
        out / "comparison.json",
        out / "table3.json",
        out / "realism.csv",
        out / PAIRWISE_FILE,
        out / "per_recording.csv",
        *paper_pngs,
        *pngs,
    ]


# the figures moved to hdsumo.study.report_figures in 0.3
__getattr__ = moved_attributes(
    __name__, dict.fromkeys(("FIGURE_DPI", "AXIS_LABELS"), "hdsumo.study.report_figures")
)
