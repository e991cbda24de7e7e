"""Closed-loop evaluation throughput: episodes/s and simulated km/s with 1 and 2 workers, scaling efficiency.

    python benchmarks/bench_evaluate.py [--recordings 1,3,4] [--egos 50] [--workers 1,2] [--policy DIR ...]
                                        [--data DIR] [--duration S] [--scenario-root DIR] [--all-vehicles R]

Full-size recordings (17 min) are synthesised into DIR (default ``.cache/bench-highd``) and converted on
first use (minutes each; the timings exclude it). The policy is ``--policy`` or, by default, a BC network
(``hdsumo.agents.bc``) whose output layer is zeroed: a constant-speed driver that pays a real MLP forward
pass per step and drives its episodes to their end. Each worker count runs into a fresh results folder and
times the whole ``evaluate`` call (pool start, scenario loading, Human baseline, summary). Targets: >= 1.8x
on 2 workers; one policy on 15 full-size recordings x 50 egos <= 10 min on 2 cores (extrapolated from the
per-recording time when fewer recordings are given).

The study's setting (``experiments/yildirim2023.toml``: 57 egos of built-in test recordings, the policies
of a study run, 2 workers, the Human baseline), on the scenarios already converted under a root:

    python benchmarks/bench_evaluate.py --scenario-root /work/pilot/nets --recordings 16-18 --egos 57 \
        --workers 2 --policy /work/pilot/study/runs/BC-s0 --policy /work/pilot/study/runs/CAT-K-s0 \
        --all-vehicles 1-32

``--all-vehicles`` also times the paper table's Human over every vehicle of those recordings
(:func:`hdsumo.study.paper_table.all_vehicle_episodes`, one recording after another as the study runs it),
scenario loading apart.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from benchdata import BENCH_DIR
from hdsumo.converters.highd import load_recording, parse_recording_spec, recording_files
from hdsumo.converters.scenario import convert_recording
from hdsumo.data.synth import DEFAULT_DURATION, synthesize_recording
from hdsumo.datatypes.scenario import SCENARIO_FILE, scenario_dir
from hdsumo.env.control import ControlConfig
from hdsumo.env.observation import OBS_DIM
from hdsumo.eval.evaluate import EvalConfig, evaluate
from hdsumo.eval.metrics import HUMAN


def constant_speed_bc(directory: Path) -> Path:
    """A saved BC policy with a zeroed output layer (actions 0: hold speed and heading)."""
    import torch

    from hdsumo.agents.bc import BCPolicy
    from hdsumo.agents.common import ActionSpec, Normaliser

    config = {"obs_dim": OBS_DIM, "hidden": [256, 256], "activation": "relu"}
    policy = BCPolicy(
        config, Normaliser(np.zeros(OBS_DIM, np.float32), np.ones(OBS_DIM, np.float32)), ActionSpec()
    )
    last = [m for m in policy.net.modules() if isinstance(m, torch.nn.Linear)][-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.zero_()
    return policy.save(directory)


def scenarios(ids: list[int], duration: float, root: Path) -> Path:
    """The scenario root holding the full-size recordings ``ids`` (synthesised and converted on first use)."""
    data, nets = root / f"{duration:g}s", root / f"{duration:g}s-nets"
    for rid in ids:
        if not recording_files(data, rid)["tracks"].is_file():
            print(f"synthesising recording {rid:02d} ({duration:g} s) ...", flush=True)
            synthesize_recording(rid, data, duration=duration)
        if not (scenario_dir(nets, rid) / SCENARIO_FILE).is_file():
            convert_recording(load_recording(data, rid), nets, force=True)
    return nets


def all_vehicles_seconds(ids: list[int], root: Path) -> None:
    """Time the every-vehicle Human pass of the paper table over recordings ``ids`` (loading apart)."""
    from hdsumo.datatypes.scenario import load_scenario, recording_name
    from hdsumo.study.paper_table import all_vehicle_episodes

    load = rows = 0.0
    vehicles = 0
    for rid in ids:
        t0 = time.perf_counter()
        sc = load_scenario(recording_name(rid), root)
        sc.road_log  # noqa: B018 - computed at its first use: loading, as in the study
        t1 = time.perf_counter()
        vehicles += len(all_vehicle_episodes(sc, ControlConfig.frames_per_action))  # the study's 5
        rows += time.perf_counter() - t1
        load += t1 - t0
    print(f"Human over all {vehicles} vehicles of {len(ids)} recordings: {rows:.1f} s "
          f"({rows / len(ids):.2f} s a recording), loading the scenarios {load:.1f} s")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--recordings", default="1,3,4", help="recording ids (default: three full-size ones)")
    parser.add_argument("--egos", type=int, default=50, help="egos per recording")
    parser.add_argument("--workers", default="1,2", help="worker counts to time")
    parser.add_argument(
        "--policy", type=Path, action="append", default=None,
        help="a saved policy, repeat for several (default: constant-speed BC)",
    )  # fmt: skip
    parser.add_argument("--data", type=Path, default=BENCH_DIR)
    parser.add_argument("--duration", type=float, default=DEFAULT_DURATION)
    parser.add_argument(
        "--scenario-root", type=Path, default=None,
        help="converted scenarios to evaluate on (default: full-size ones synthesised under --data)",
    )  # fmt: skip
    parser.add_argument(
        "--all-vehicles", default=None, help="recording ids whose every-vehicle Human pass to time"
    )
    args = parser.parse_args()
    ids = parse_recording_spec(args.recordings)
    nets = args.scenario_root or scenarios(ids, args.duration, args.data)
    if args.all_vehicles:
        all_vehicles_seconds(parse_recording_spec(args.all_vehicles), nets)
    with tempfile.TemporaryDirectory() as tmp:
        policies = args.policy or [constant_speed_bc(Path(tmp) / "bc-constant")]
        names = ", ".join(p.name for p in policies)
        print(f"{len(ids)} recording(s) x {args.egos} egos, policies {names} (+ Human)")
        print(f"{'workers':>7} {'episodes':>9} {'wall s':>7} {'ep/s':>6} {'km':>7} {'km/s':>6} "
              f"{'speedup':>7} {'15x50 est. s':>12}")  # fmt: skip
        base = None
        for w in (int(v) for v in args.workers.split(",")):
            config = EvalConfig(
                policies=tuple(str(p) for p in policies), recordings=tuple(ids), egos_per_recording=args.egos,
                workers=w, scenario_root=str(nets),
            )  # fmt: skip
            t0 = time.perf_counter()
            result = evaluate(config, Path(tmp) / f"w{w}")
            wall = time.perf_counter() - t0
            policy_eps = result.episodes[result.episodes["policy"] != HUMAN]
            km = policy_eps["distance"].sum() / 1000
            base = base or wall
            estimate = wall / len(ids) / len(policies) * 15 * 50 / max(args.egos, 1)
            print(f"{w:>7} {len(policy_eps):>9} {wall:>7.1f} {len(policy_eps) / wall:>6.2f} {km:>7.1f} "
                  f"{km / wall:>6.2f} {base / wall:>6.2f}x {estimate:>12.0f}")  # fmt: skip
            print(f"        with the Human episodes: {len(result.episodes)} episodes, "
                  f"{len(result.episodes) / wall:.2f} episodes/s")  # fmt: skip
            if result.failed:
                print(f"  {result.failed} episode(s) failed")


if __name__ == "__main__":
    main()
