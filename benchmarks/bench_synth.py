"""Time the synthesis of a free-flowing and a dense recording, and the scenario stage of a study.

Usage: ``python benchmarks/bench_synth.py [--duration S] [--free ID] [--dense ID] [--profile]``
       ``python benchmarks/bench_synth.py --study-set 32 [--workers 2]``

The first form generates each recording twice: once timed, once under cProfile, whose time inside SUMO's
own calls (``simulationStep`` and the position getters, libsumo's C functions) is the bound beside the
figure: no generator that steps the same SUMO run and reads the same positions can take less. ``--profile``
also prints the profile's top functions. Targets (issue 25): the dense 17-minute recording <= 30 s.

The second form times what a study's first stage does from an empty cache: generate and convert the
built-in recordings 1..N (300 s each) on ``--workers`` processes (``hdsumo.data.builtin.ensure_scenarios``).
Target: 32 recordings <= 120 s on 2 workers.
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import tempfile
import time
from pathlib import Path

import numpy as np

from hdsumo.converters.highd import load_recording
from hdsumo.data import synth


def _sumo_seconds(stats: pstats.Stats) -> float:
    """Seconds spent inside libsumo's C functions (the SWIG layer ``libsumo._libsumo``)."""
    return sum(
        row[2]  # tottime
        for (_, _, name), row in stats.stats.items()  # type: ignore[attr-defined]
        if "libsumo._libsumo" in name
    )


def one_recording(label: str, rid: int, duration: float, profile: bool) -> None:
    plan = synth.recording_plan(rid, duration)
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        synth.synthesize_recording(rid, Path(tmp), duration=duration)
        elapsed = time.perf_counter() - start
        rec = load_recording(Path(tmp), rid)
    with tempfile.TemporaryDirectory() as tmp:
        profiler = cProfile.Profile()
        profiler.enable()
        synth.synthesize_recording(rid, Path(tmp), duration=duration)
        profiler.disable()
    stats = pstats.Stats(profiler)
    tm, tracks = rec.tracks_meta, rec.tracks
    cars = tm["class"] == "Car"
    thw = tracks["thw"][tracks["thw"] > 0]
    print(
        f"{label:5s} recording {rid:02d} (location {plan.location.id}, {duration:.0f} s): "
        f"{elapsed:6.1f} s, SUMO's own calls {_sumo_seconds(stats):.1f} s (the bound)  "
        f"vehicles {len(tm)} (trucks {1 - cars.mean():.0%})  rows {len(tracks)}  "
        f"car speed {np.abs(tm.loc[cars, 'meanXVelocity']).mean():.1f} m/s  "
        f"truck speed {np.abs(tm.loc[~cars, 'meanXVelocity']).mean():.1f} m/s  "
        f"lane changes/vehicle {tm['numLaneChanges'].mean():.3f}  "
        f"max |yVelocity| {tracks['yVelocity'].abs().max():.2f} m/s  median THW {thw.median():.2f} s",
        flush=True,
    )
    if profile:
        stats.sort_stats("tottime").print_stats(15)


def study_set(count: int, workers: int) -> None:
    """Generate and convert built-in recordings 1..count from an empty cache, as a study's first stage."""
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["HDSUMO_CACHE_DIR"] = str(Path(tmp) / "cache")
        from hdsumo.data.builtin import builtin_duration, ensure_scenarios

        start = time.perf_counter()
        ensure_scenarios(list(range(1, count + 1)), None, Path(tmp) / "nets", workers=workers)
        elapsed = time.perf_counter() - start
    dense = sum(synth.is_dense(rid) for rid in range(1, count + 1))
    print(f"built-in recordings 1-{count} ({dense} dense, {builtin_duration():g} s each) generated and "
          f"converted on {workers} workers: {elapsed:.1f} s")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=synth.DEFAULT_DURATION, help="recorded length [s]")
    parser.add_argument("--free", type=int, default=7, help="a free-flowing recording id")
    parser.add_argument("--dense", type=int, default=9, help="a dense recording id")
    parser.add_argument("--profile", action="store_true", help="print each profile's top functions")
    parser.add_argument("--study-set", type=int, default=0, metavar="N", help="time recordings 1..N instead")
    parser.add_argument("--workers", type=int, default=2, help="processes for --study-set")
    args = parser.parse_args()
    if args.study_set:
        study_set(args.study_set, args.workers)
        return
    for label, rid in (("free", args.free), ("dense", args.dense)):
        if synth.recording_plan(rid, args.duration).dense != (label == "dense"):
            parser.error(f"recording {rid} is not {label}")
        one_recording(label, rid, args.duration, args.profile)


if __name__ == "__main__":
    main()
