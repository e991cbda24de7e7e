"""Load-and-validate and convert timings on full-size recordings (a typical and a dense one).

    python benchmarks/bench_convert.py [--data DIR] [--duration S]

Generates the two recordings with ``hdsumo synth`` into DIR (default ``.cache/bench-highd``) on first use,
then prints, for each: rows, seconds of a bare ``pyarrow.csv.read_csv`` of tracks.csv, seconds of
``load_recording`` (read + validate) and their ratio, and seconds of ``convert_recording`` (netconvert
included). Targets: load <= 5 s and <= 2x the bare read; convert <= 30 s.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import pyarrow.csv as pacsv

from benchdata import BENCH_DIR, full_size_data
from hdsumo.converters.highd import load_recording, recording_files
from hdsumo.converters.scenario import convert_recording
from hdsumo.data.synth import DEFAULT_DURATION


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=BENCH_DIR)
    parser.add_argument("--duration", type=float, default=DEFAULT_DURATION)
    args = parser.parse_args()
    print(f"{'recording':>10} {'vehicles':>9} {'rows':>9} {'MB':>6} {'pyarrow s':>10} {'load s':>7} "
          f"{'ratio':>6} {'convert s':>10}")  # fmt: skip
    for label, dense in (("typical", False), ("dense", True)):
        rid, data = full_size_data(dense, args.duration, args.data)
        files = recording_files(data, rid)
        pacsv.read_csv(files["tracks"])  # warm the page cache, so both timings read from memory
        t0 = time.perf_counter()
        pacsv.read_csv(files["tracks"])
        bare = time.perf_counter() - t0
        t0 = time.perf_counter()
        rec = load_recording(data, rid)
        load = time.perf_counter() - t0
        with tempfile.TemporaryDirectory() as out:
            t0 = time.perf_counter()
            convert_recording(rec, Path(out))
            conv = time.perf_counter() - t0
        mb = files["tracks"].stat().st_size / 1e6
        print(f"{label + ' ' + str(rid):>10} {len(rec.tracks_meta):>9} {len(rec.tracks):>9} {mb:>6.1f} "
              f"{bare:>10.2f} {load:>7.2f} {load / bare:>6.2f} {conv:>10.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
