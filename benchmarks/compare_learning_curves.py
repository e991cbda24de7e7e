"""Two studies' GAIL-family learning curves side by side: is a change of the learner within seed noise?

    python benchmarks/compare_learning_curves.py BEFORE/ AFTER/ [--algos GAIL,AIR-GAIL] [--windows 5]

BEFORE and AFTER are ``hdsumo experiment`` output folders (their ``runs/NAME-sK/tb`` TensorBoard logs and
``validation.json``), the same protocol run by two versions of the code. For each learner and each rollout
/ discriminator scalar (the ones ``run_progress.py`` prints), the decisions are cut into ``--windows``
equal windows; each run's value in a window is the mean of its iterations there. Per window it prints the
mean over seeds of each version with the seeds' range, and the verdict: *within* when the two versions'
means differ by at most twice the standard error of that difference (Welch's standard error
sqrt(s_b^2/n_b + s_a^2/n_a), s the seeds' sample standard deviation; a fixed 2, not a t quantile: with 3
seeds a side, about one window in eight reads outside where nothing changed), *outside* otherwise; and a
two-sided permutation test's p of the difference of the means (exact over every split of the seeds up to
20,000 splits). Neither is evidence of equality with so few seeds; the yardsticks beside them are.
Beside them, as the yardstick of seed noise:
the mean absolute difference between two seeds of one version (all pairs, both versions) and between the
two versions of one seed. Then the same for each run's validation figures (offline RMSE, closed-loop
rates and distance), the share outside the environments at the last iteration, and the evaluation
(``report/per_recording.csv``: each run's mean over the test recordings of each per-recording figure).
"""

from __future__ import annotations

import argparse
import csv
import itertools
import json
import math
from pathlib import Path

import numpy as np
from run_progress import TAGS as PROGRESS_TAGS
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

TAGS = (*PROGRESS_TAGS, "disc/loss")  # run_progress.py's, and the discriminator's loss
VALIDATION = (
    ("offline", "rmse_lon"),
    ("offline", "rmse_lat"),
    ("closed_loop", "collision_rate"),
    ("closed_loop", "off_road_rate"),
    ("closed_loop", "mean_distance_m"),
)


EVALUATION = (
    "collision_rate",
    "collisions_per_1000km",
    "speed_mean",
    "acc_lon_mean",
    "acc_lon_abs_mean",
    "jerk_lon_abs_mean",
    "lane_changes_per_episode",
    "log_div_mean",
    "comfortable_rate",
)


def evaluation(study: Path, algo: str) -> dict[str, dict[int, float]]:
    """Each EVALUATION figure's mean over the test recordings, per seed of ``algo``."""
    path = study / "report" / "per_recording.csv"
    if not path.is_file():
        return {}
    rows: dict[int, list[dict[str, str]]] = {}
    with path.open(newline="") as f:
        for r in csv.DictReader(f):
            if (seed := seed_of(r.get("policy", ""), algo)) is not None:
                rows.setdefault(seed, []).append(r)
    return {
        key: {s: float(np.mean([float(r[key]) for r in rs])) for s, rs in rows.items() if key in rs[0]}
        for key in EVALUATION
    }


def scalars(run: Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """(decisions, values) of each logged scalar of a run's main TensorBoard log."""
    if not sorted((run / "tb").glob("events.*")):
        raise SystemExit(f"{run}/tb: no TensorBoard events")
    acc = EventAccumulator(str(run / "tb"), size_guidance={"scalars": 0})  # every events file (a resume)
    acc.Reload()
    out = {}
    for tag in acc.Tags()["scalars"]:
        ev = sorted(acc.Scalars(tag), key=lambda e: (e.step, e.wall_time))
        out[tag] = (np.array([e.step for e in ev], dtype=float), np.array([e.value for e in ev]))
    return out


def seed_of(name: str, algo: str) -> int | None:
    """K of a run named ``{algo}-sK``, else None."""
    tail = name[len(algo) + 2 :]
    return int(tail) if name.startswith(f"{algo}-s") and tail.isdigit() else None


def seeds_of(study: Path, algo: str) -> dict[int, Path]:
    runs = {}
    for run in sorted((study / "runs").glob(f"{algo}-s*")):
        if (seed := seed_of(run.name, algo)) is not None:
            runs[seed] = run
    if not runs:
        raise SystemExit(f"{study}/runs: no {algo}-sK runs")
    return runs


MAX_SPLITS = 20_000  # exact permutation test up to this many splits, sampled beyond


def permutation_p(before: list[float], after: list[float]) -> float:
    """Two-sided permutation test of the difference of means: the share of the splits of the pooled
    values into groups of these sizes whose |difference| is at least the observed one (every split up to
    MAX_SPLITS of them, a seeded sample of that many beyond)."""
    pooled, n = np.array(before + after), len(before)
    observed = abs(np.mean(after) - np.mean(before))
    if math.comb(len(pooled), n) <= MAX_SPLITS:
        splits = [list(c) for c in itertools.combinations(range(len(pooled)), n)]
    else:
        rng = np.random.default_rng(0)
        splits = [rng.permutation(len(pooled))[:n].tolist() for _ in range(MAX_SPLITS)]
    hits = 0
    for first in splits:
        m = np.zeros(len(pooled), bool)
        m[first] = True
        hits += abs(pooled[~m].mean() - pooled[m].mean()) >= observed - 1e-12
    return hits / len(splits)


def verdict(before: list[float], after: list[float]) -> str:
    b, a = np.array(before), np.array(after)
    if len(b) < 2 or len(a) < 2:
        return "n/a"
    se = math.sqrt(b.var(ddof=1) / len(b) + a.var(ddof=1) / len(a))
    diff = abs(a.mean() - b.mean())
    return "within" if diff <= 2 * se else "outside"


def yardsticks(before: dict[int, float], after: dict[int, float]) -> tuple[float, float]:
    """(mean |difference| between two seeds of one version, mean |difference| between the versions of one
    seed)."""
    pairs = [abs(v[i] - v[j]) for v in (before, after) for i, j in itertools.combinations(sorted(v), 2)]
    same = [abs(before[s] - after[s]) for s in sorted(set(before) & set(after))]
    return (float(np.mean(pairs)) if pairs else math.nan, float(np.mean(same)) if same else math.nan)


def row(label: str, before: dict[int, float], after: dict[int, float]) -> tuple[str, str]:
    """The printed line and its verdict."""
    b, a = list(before.values()), list(after.values())
    seeds, versions = yardsticks(before, after)

    def cell(v: list[float]) -> str:
        return f"{np.mean(v):9.3f} [{min(v):8.3f}, {max(v):8.3f}]"

    said = verdict(b, a)
    p = permutation_p(b, a)
    return f"  {label:<28} {cell(b)}  {cell(a)}  {said:>7}  {seeds:9.3f} {versions:9.3f}  {p:6.3f}", said


HEADER = (
    f"  {'':<28} {'before: mean [seeds range]':>30}  {'after: mean [seeds range]':>30}  {'':>7}"
    f"  {'2 seeds':>9} {'2 versions':>9}  {'perm. p':>6}"
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before", type=Path)
    parser.add_argument("after", type=Path)
    parser.add_argument("--algos", default="GAIL,AIR-GAIL")
    parser.add_argument("--windows", type=int, default=5)
    args = parser.parse_args()
    if not 1 <= args.windows <= 100:
        raise SystemExit(f"--windows: expected 1 to 100, got {args.windows}")
    counts = {"within": 0, "outside": 0}
    for algo in args.algos.split(","):
        runs = {v: seeds_of(study, algo) for v, study in (("before", args.before), ("after", args.after))}
        logs = {v: {s: scalars(r) for s, r in rs.items()} for v, rs in runs.items()}
        end = max(float(log[t][0].max()) for rs in logs.values() for log in rs.values() for t in log)
        edges = np.linspace(0.0, end, args.windows + 1)
        print(f"{algo}: {len(runs['before'])} seeds before, {len(runs['after'])} after; windows of "
              f"{end / args.windows:,.0f} decisions")  # fmt: skip
        print(HEADER)
        for tag in TAGS:
            print(f" {tag}")
            for a, b in itertools.pairwise(edges):
                cells = {}
                for v, rs in logs.items():
                    cells[v] = {}
                    for s, log in rs.items():
                        if tag in log:
                            steps, values = log[tag]
                            m = (steps > a) & (steps <= b)
                            if m.any():
                                cells[v][s] = float(values[m].mean())
                if cells["before"] and cells["after"]:
                    line, said = row(f"{a / 1000:.0f}k-{b / 1000:.0f}k", cells["before"], cells["after"])
                    counts[said] = counts.get(said, 0) + 1
                    print(line)
        print(" validation.json, and the share outside the environments at the last iteration")
        for section, key in VALIDATION:
            vals = {}
            for v, rs in runs.items():
                vals[v] = {}
                for s, r in rs.items():
                    if not (r / "validation.json").is_file():
                        continue
                    doc = json.loads((r / "validation.json").read_text())
                    if isinstance(doc.get(section), dict) and isinstance(doc[section].get(key), (int, float)):
                        vals[v][s] = float(doc[section][key])
            if vals["before"] and vals["after"]:
                print(row(f"{section}.{key}"[:28], vals["before"], vals["after"])[0])
        share = {v: {s: float(log["time/outside_env_fraction"][1][-1]) for s, log in rs.items()
                     if "time/outside_env_fraction" in log} for v, rs in logs.items()}  # fmt: skip
        if share["before"] and share["after"]:
            print(row("outside_env_fraction", share["before"], share["after"])[0])
        ev = {v: evaluation(study, algo) for v, study in (("before", args.before), ("after", args.after))}
        if ev["before"] and ev["after"]:
            print(" evaluation (report/per_recording.csv), each seed's mean over the test recordings")
            for key in EVALUATION:
                if ev["before"].get(key) and ev["after"].get(key):
                    line, said = row(key, ev["before"][key], ev["after"][key])
                    counts[f"eval {said}"] = counts.get(f"eval {said}", 0) + 1
                    print(line)
    evals = ", ".join(f"{k[5:]} {v}" for k, v in counts.items() if k.startswith("eval "))
    print(f"evaluation figures: {evals}" if evals else "evaluation figures: none compared")
    print(f"curve windows within seed noise: {counts['within']}, outside: {counts['outside']}"
          + (f", too few seeds: {counts['n/a']}" if counts.get("n/a") else ""))  # fmt: skip


if __name__ == "__main__":
    main()
