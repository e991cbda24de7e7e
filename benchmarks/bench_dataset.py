"""Expert-dataset building time on full-size recordings.

    python benchmarks/bench_dataset.py

Prints seconds to build the expert pairs of a typical and a dense full-size recording (17 min), and the
projection for 15 such recordings (target: minutes, not hours).
"""

from __future__ import annotations

import time

from benchdata import full_size_scenario
from hdsumo.data.dataset import build_dataset


def main() -> None:
    total = 0.0
    for label, dense in (("typical", False), ("dense", True)):
        sc = full_size_scenario(dense)
        t0 = time.perf_counter()
        data = build_dataset([sc])
        wall = time.perf_counter() - t0
        total += wall
        print(
            f"{label:8s} {sc.name}: {sc.info['num_vehicles']} vehicles, {len(sc.trajectories)} rows -> "
            f"{len(data)} pairs in {wall:.1f} s"
        )
    print(f"projected for 15 full-size recordings: {15 * total / 2 / 60:.1f} min")


if __name__ == "__main__":
    main()
