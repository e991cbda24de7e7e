"""Evaluation on Ray against the local pool, on this machine: episodes/s of each with the same workers, and
what shipping a task's inputs costs (the driver's read and ``ray.put``, a node's first write into its
cache, a later task's look-up).

    python benchmarks/bench_ray.py [--recordings 1,3] [--egos 16] [--workers 2] [--duration S]

Recordings are synthesised and converted on first use (as ``bench_evaluate.py``; the timings exclude it).
The policy is ``bench_evaluate``'s constant-speed BC. Ray is started before its clock starts (its start is
printed on its own); its node cache is a fresh folder, so the evaluation pays every first write.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from bench_evaluate import constant_speed_bc, scenarios

from benchdata import BENCH_DIR
from hdsumo.converters.highd import parse_recording_spec
from hdsumo.data.backends import materialise, ship, start_local_ray
from hdsumo.datatypes.scenario import load_scenario, scenario_dir
from hdsumo.eval.evaluate import EvalConfig, evaluate, policy_specs, scenario_files
from hdsumo.eval.metrics import HUMAN


def _cache_timings(cache: str, shipped) -> tuple[float, float]:
    """In a Ray worker: a first materialisation into an empty cache, then a look-up of the same."""
    os.environ["HDSUMO_CACHE_DIR"] = cache
    t0 = time.perf_counter()
    materialise(shipped)
    cold = time.perf_counter() - t0
    t0 = time.perf_counter()
    materialise(shipped)
    return cold, time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--recordings", default="1,3", help="recording ids")
    parser.add_argument("--egos", type=int, default=16, help="egos per recording")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--duration", type=float, default=300.0, help="recording length [s]")
    parser.add_argument("--data", type=Path, default=BENCH_DIR)
    args = parser.parse_args()
    ids = parse_recording_spec(args.recordings)
    nets = scenarios(ids, args.duration, args.data)
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["HDSUMO_CACHE_DIR"] = str(Path(tmp) / "cache")  # Ray's workers inherit it
        policy = constant_speed_bc(Path(tmp) / "bc-constant")
        print(f"{len(ids)} recording(s) of {args.duration:g} s x {args.egos} egos, {args.workers} workers")
        print(f"{'backend':>8} {'episodes':>9} {'wall s':>7} {'ep/s':>6}")
        walls = {}
        for backend in ("local", "ray"):
            if backend == "ray":
                import ray

                t0 = time.perf_counter()
                start_local_ray(ray, args.workers)
                print(f"    (Ray started in {time.perf_counter() - t0:.1f} s, not counted)")
            config = EvalConfig(
                policies=(str(policy),), recordings=tuple(ids), egos_per_recording=args.egos,
                workers=args.workers, backend=backend, scenario_root=str(nets),
            )  # fmt: skip
            t0 = time.perf_counter()
            result = evaluate(config, Path(tmp) / backend)
            walls[backend] = time.perf_counter() - t0
            episodes = int((result.episodes["policy"] != HUMAN).sum())
            print(f"{backend:>8} {episodes:>9} {walls[backend]:>7.1f} {episodes / walls[backend]:>6.2f}")
            if result.failed:
                print(f"  {result.failed} episode(s) failed")
        print(f"Ray / local wall time: {walls['ray'] / walls['local']:.2f}x")

        # shipping, one scenario and the policy: what the driver pays once per content, a node once per
        # content, and every later task on that node
        sc = load_scenario(scenario_dir(nets, ids[0]))
        (spec,) = policy_specs([str(policy)])
        for what, folder, files in (("scenario", sc.folder, scenario_files(sc)),
                                    ("policy", Path(spec.folder), spec.files)):  # fmt: skip
            size = sum((folder / n).stat().st_size for n in files) / 1e6
            t0 = time.perf_counter()
            shipped = ship(ray, folder, files)
            put = time.perf_counter() - t0
            remote = ray.remote(num_cpus=1)(_cache_timings)
            cold, warm = ray.get(remote.remote(str(Path(tmp) / f"cache-{what}"), shipped))
            print(f"{what} {folder.name} ({size:.1f} MB): driver read + ray.put {put * 1e3:.0f} ms; "
                  f"a node's first write {cold * 1e3:.0f} ms; a later task {warm * 1e6:.0f} µs")  # fmt: skip
        ray.shutdown()


if __name__ == "__main__":
    main()
