"""Print the statistics published highD analyses report, for the built-in recordings, beside highD's figures.

Usage: ``python benchmarks/bench_realism_stats.py [--recordings 1-15]``

Sources and their keys are listed in ``benchmarks/README.md`` ("Realism statistics"). A highD figure is
printed only where a source gives it; "—" otherwise. "inside?" is "yes" when the built-in value lies in
the published range, or within ±25 % of a published single value (our tolerance, not the source's).

Lane change (see :func:`lane_changes`): a run of consecutive frames of one vehicle with |yVelocity| above
:data:`LATERAL_ACTIVE` that contains a laneId switch; its duration is the run's length, its peak lateral
speed the run's largest |yVelocity|. Runs that touch the first or last frame of the track are left out
(the manoeuvre is not complete in view, as highD's "complete lane changes" require).
"""

from __future__ import annotations

import argparse

import numpy as np
import pandas as pd

from hdsumo.converters.highd import load_recording, parse_recording_spec
from hdsumo.data.builtin import builtin_data_dir

LATERAL_ACTIVE = 0.1
"""|yVelocity| [m/s] above which a vehicle counts as moving sideways (the brief's threshold)."""

TOLERANCE = 0.25
"""Relative band around a published single value that counts as "inside" (our choice, stated in the table)."""

# statistic -> (low, high, source key): a published range, or low == high for a single figure; the keys are
# explained in benchmarks/README.md.
PUBLISHED: dict[str, tuple[float, float, str]] = {
    # highD paper, abstract: 110,000 vehicles, 45,000 km, 5,600 *complete* lane changes (ratios ours), so
    # they compare with the complete lane changes found here, not with numLaneChanges (which counts any).
    "complete lane changes per vehicle": (5600 / 110000, 5600 / 110000, "KBKE18"),
    "complete lane changes per km": (5600 / 45000, 5600 / 45000, "KBKE18"),
    # Tactics2D's highD page: each vehicle is visible for a median 13.6 s (over a ~420 m segment).
    "visible duration median [s]": (13.6, 13.6, "T2D"),
}


def lane_from_median(tracks: pd.DataFrame, direction: pd.Series) -> pd.Series:
    """Lane number counted from the median (1 = the fast lane, next to the median), per row.

    highD numbers lanes from the top of the image; the upper carriageway (direction 1) has its median lane
    at its highest laneId, the lower one (direction 2) at its lowest, so the raw ids do not compare."""
    lane = tracks["laneId"].astype(int)
    upper = direction.to_numpy() == 1
    hi = lane[upper].max() if upper.any() else 0
    lo = lane[~upper].min() if (~upper).any() else 0
    return pd.Series(np.where(upper, hi - lane + 1, lane - lo + 1), index=tracks.index)


def lane_changes(tracks: pd.DataFrame, frame_rate: float) -> pd.DataFrame:
    """One row per complete lane change: id, duration [s], peak |yVelocity| [m/s], and with a ``lane``
    column (:func:`lane_from_median`) whether it went towards the right. Vectorised over rows."""
    t = tracks.sort_values(["id", "frame"], kind="stable")
    vid = t["id"].to_numpy()
    lane = t["laneId"].to_numpy()
    vy = np.abs(t["yVelocity"].to_numpy())
    active = vy > LATERAL_ACTIVE
    first = np.r_[True, vid[1:] != vid[:-1]]
    last = np.r_[vid[1:] != vid[:-1], True]
    # A new run starts at each vehicle's first row and wherever "active" flips.
    run = np.cumsum(first | np.r_[True, active[1:] != active[:-1]])
    switch = ~first & np.r_[False, lane[1:] != lane[:-1]]
    from_median = t["lane"].to_numpy() if "lane" in t else np.zeros(len(t))
    runs = pd.DataFrame({"run": run, "id": vid, "active": active, "switch": switch, "vy": vy,
                         "edge": first | last, "lane": from_median})  # fmt: skip
    g = runs.groupby("run", sort=False).agg(
        id=("id", "first"), active=("active", "first"), switch=("switch", "any"), edge=("edge", "any"),
        frames=("vy", "size"), peak=("vy", "max"), lane_in=("lane", "first"), lane_out=("lane", "last"),
    )  # fmt: skip
    g = g[g["active"] & g["switch"] & ~g["edge"]]
    out = pd.DataFrame({"id": g["id"].to_numpy(), "duration": g["frames"].to_numpy() / frame_rate,
                        "peak_vy": g["peak"].to_numpy()})  # fmt: skip
    if "lane" in t:  # lanes counted from the median: a larger number is further right
        out["towards_right"] = (g["lane_out"] > g["lane_in"]).to_numpy()
    return out


def load(ids: list[int]) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """(rows, vehicles, lane changes) of the recordings, with a recording column and class/lane joined."""
    data_dir = builtin_data_dir(ids)
    rows, metas, changes = [], [], []
    for rid in ids:
        rec = load_recording(data_dir, rid)
        tm, tr = rec.tracks_meta, rec.tracks
        fr = float(rec.meta.frame_rate)
        by_id = tm.set_index("id")
        cls = tr["id"].map(by_id["class"])
        direction = tr["id"].map(by_id["drivingDirection"])
        tr = tr.assign(recording=rid, cls=cls.to_numpy(), lane=lane_from_median(tr, direction))
        lc = lane_changes(tr, fr)
        rows.append(
            tr[["recording", "id", "cls", "lane", "xVelocity", "xAcceleration", "yAcceleration", "thw"]]
        )
        metas.append(tm.assign(recording=rid, frame_rate=fr))
        changes.append(lc.assign(recording=rid, cls=lc["id"].map(by_id["class"]).to_numpy()))
    return pd.concat(rows, ignore_index=True), pd.concat(metas, ignore_index=True), pd.concat(changes)


def statistics(rows: pd.DataFrame, meta: pd.DataFrame, lc: pd.DataFrame) -> list[tuple[str, float]]:
    """(name, built-in value) in printing order."""
    out: list[tuple[str, float]] = []
    speed = rows["xVelocity"].abs() * 3.6
    for (cls, lane), s in speed.groupby([rows["cls"], rows["lane"]]):
        q = s.quantile([0.05, 0.5, 0.95]).to_numpy()
        for name, v in (("mean", s.mean()), ("p5", q[0]), ("p50", q[1]), ("p95", q[2])):
            out.append((f"speed {cls} lane {lane} {name} [km/h]", float(v)))
    thw = rows["thw"].to_numpy()
    ok = np.isfinite(thw) & (thw > 0)  # 0 is highD's "no vehicle ahead"
    for cls in ("Car", "Truck"):
        h = thw[ok & (rows["cls"].to_numpy() == cls)]
        out.append((f"THW {cls} median [s]", float(np.median(h)) if len(h) else np.nan))
        out.append((f"THW {cls} share < 1 s", float((h < 1).mean()) if len(h) else np.nan))
    km = meta["traveledDistance"].sum() / 1e3
    out.append(("numLaneChanges per vehicle", float(meta["numLaneChanges"].mean())))
    out.append(("numLaneChanges per km", float(meta["numLaneChanges"].sum() / km)))
    out.append(("complete lane changes per vehicle", len(lc) / len(meta)))
    out.append(("complete lane changes per km", len(lc) / km))
    # keep-right: on a road without ramps whose lanes' shares have settled, as many go right as left
    out.append(("complete lane changes towards the right, share", float(lc["towards_right"].mean())))
    for name, col in (("lane-change duration", "duration"), ("lane-change peak abs yVelocity", "peak_vy")):
        unit = "s" if col == "duration" else "m/s"
        q = lc[col].quantile([0.05, 0.5, 0.95]).to_numpy() if len(lc) else np.full(3, np.nan)
        for label, v in (("p5", q[0]), ("p50", q[1]), ("p95", q[2])):
            out.append((f"{name} {label} [{unit}]", float(v)))
    seconds = meta["numFrames"] / meta["frame_rate"]
    out.append(("visible duration median [s]", float(seconds.median())))
    ax, ay = rows["xAcceleration"].abs(), rows["yAcceleration"].abs()
    out.append(("abs xAcceleration p50 [m/s²]", float(ax.quantile(0.5))))
    out.append(("abs xAcceleration p95 [m/s²]", float(ax.quantile(0.95))))
    out.append(("abs yAcceleration p95 [m/s²]", float(ay.quantile(0.95))))
    return out


def inside(value: float, low: float, high: float) -> str:
    if low == high:
        low, high = low * (1 - TOLERANCE), high * (1 + TOLERANCE)
    return "yes" if low <= value <= high else "no"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--recordings", default="1-15", help="built-in recording ids, e.g. 1-15 or 1,4,6")
    args = parser.parse_args()
    ids = parse_recording_spec(args.recordings)
    rows, meta, lc = load(ids)
    print(f"built-in recordings {args.recordings}: {len(meta)} vehicles, {len(rows)} rows, "
          f"{meta['traveledDistance'].sum() / 1e3:.0f} km, {len(lc)} complete lane changes\n")  # fmt: skip
    print(
        f"| statistic | built-in | highD published | source | inside? (±{TOLERANCE:.0%} of a single value) |"
    )
    print("|---|---:|---:|---|---|")
    for name, value in statistics(rows, meta, lc):
        pub = PUBLISHED.get(name)
        if pub is None:
            print(f"| {name} | {value:.3g} | — | — | — |")
            continue
        low, high, key = pub
        shown = f"{low:.3g}" if low == high else f"{low:.3g}-{high:.3g}"
        print(f"| {name} | {value:.3g} | {shown} | {key} | {inside(value, low, high)} |")


if __name__ == "__main__":
    main()
