"""Time the synthesis of a free-flowing and a dense recording (target: <= 3 min each for 17 min).

Usage: ``python benchmarks/bench_synth.py [--duration S] [--free ID] [--dense ID]``
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from hdsumo.converters.highd import load_recording
from hdsumo.data import synth


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=synth.DEFAULT_DURATION, help="recorded length [s]")
    parser.add_argument("--free", type=int, default=7, help="a free-flowing recording id")
    parser.add_argument("--dense", type=int, default=9, help="a dense recording id")
    args = parser.parse_args()
    for label, rid in (("free", args.free), ("dense", args.dense)):
        plan = synth.recording_plan(rid, args.duration)
        if plan.dense != (label == "dense"):
            parser.error(f"recording {rid} is not {label}")
        with tempfile.TemporaryDirectory() as tmp:
            start = time.perf_counter()
            synth.synthesize_recording(rid, Path(tmp), duration=args.duration)
            elapsed = time.perf_counter() - start
            rec = load_recording(Path(tmp), rid)
        tm, tracks = rec.tracks_meta, rec.tracks
        cars = tm["class"] == "Car"
        thw = tracks["thw"][tracks["thw"] > 0]
        print(
            f"{label:5s} recording {rid:02d} (location {plan.location.id}, {args.duration:.0f} s): "
            f"{elapsed:6.1f} s  vehicles {len(tm)} (trucks {1 - cars.mean():.0%})  rows {len(tracks)}  "
            f"car speed {np.abs(tm.loc[cars, 'meanXVelocity']).mean():.1f} m/s  "
            f"truck speed {np.abs(tm.loc[~cars, 'meanXVelocity']).mean():.1f} m/s  "
            f"lane changes/vehicle {tm['numLaneChanges'].mean():.3f}  "
            f"max |yVelocity| {tracks['yVelocity'].abs().max():.2f} m/s  median THW {thw.median():.2f} s"
        )


if __name__ == "__main__":
    main()
