"""Profile each stage of a study on a small piece of it, in one process, with cProfile.

    python benchmarks/profile_stages.py [--stages scenarios,expert,train,evaluate] [--top 12]
        [--scenario-root sumo_nets] [--train 1-2] [--test 16] [--algos bc,mdn-bc,gan,gail] [--egos 6]

Each stage runs what ``hdsumo experiment`` runs for it, shrunk: scenarios generates and converts two
built-in recordings (one free-flowing, one dense) from an empty cache; expert builds the training pairs of
``--train``; train runs one epoch of each offline learner and 4,096 decisions of GAIL (one thread, no
validation episodes) on those pairs; evaluate drives ``--egos`` egos of ``--test`` with a freshly trained BC
and the Human baseline on one worker. For each it prints the wall time, the shares inside libsumo's and
torch's C functions, and the top functions by own time. The study's own table (``report/stage_times.csv``)
says how long each stage takes at full size; this says where that time goes.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import os
import pstats
import tempfile
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

from hdsumo.common.paths import SCENARIO_ROOT
from hdsumo.converters.highd import parse_recording_spec


def _inside(stats: pstats.Stats, marker: str) -> float:
    """Seconds of own time in functions whose name contains ``marker``."""
    rows = stats.stats.items()  # type: ignore[attr-defined]
    return sum(row[2] for (file, _, name), row in rows if marker in name or marker in file)


def profile(label: str, fn: Callable[[], object], top: int) -> None:
    profiler = cProfile.Profile()
    start = time.perf_counter()
    profiler.enable()
    fn()
    profiler.disable()
    wall = time.perf_counter() - start
    stats = pstats.Stats(profiler)
    sumo, torch = _inside(stats, "libsumo._libsumo"), _inside(stats, "torch._C")
    print(f"\n=== {label}: {wall:.1f} s (profiled); inside libsumo {sumo / wall:.0%}, inside torch's C "
          f"functions {torch / wall:.0%}")  # fmt: skip
    text = io.StringIO()
    pstats.Stats(profiler, stream=text).sort_stats("tottime").print_stats(top)
    print("\n".join(line for line in text.getvalue().splitlines()[6:] if line.strip()), flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stages", default="scenarios,expert,train,evaluate")
    parser.add_argument("--top", type=int, default=12, help="functions shown per stage")
    parser.add_argument("--scenario-root", type=Path, default=Path(SCENARIO_ROOT))
    parser.add_argument("--train", default="1-2", help="training recordings of the expert and train stages")
    parser.add_argument("--test", default="16", help="test recordings of the evaluate stage")
    parser.add_argument("--algos", default="bc,mdn-bc,gan,gail")
    parser.add_argument("--egos", type=int, default=6, help="egos per test recording")
    args = parser.parse_args()
    stages = args.stages.split(",")
    train_ids, test_ids = parse_recording_spec(args.train), parse_recording_spec(args.test)

    from hdsumo.agents.train import TrainConfig, run_training
    from hdsumo.data.builtin import ensure_scenarios
    from hdsumo.data.dataset import load_expert_data
    from hdsumo.eval.evaluate import EvalConfig, evaluate

    with tempfile.TemporaryDirectory() as tmp:
        if "scenarios" in stages:
            os.environ["HDSUMO_CACHE_DIR"] = str(Path(tmp) / "cache")  # generated anew, not from the cache
            profile("scenarios: recordings 7 (free) and 9 (dense), generated and converted",
                    lambda: ensure_scenarios([7, 9], None, Path(tmp) / "nets"), args.top)  # fmt: skip
            os.environ.pop("HDSUMO_CACHE_DIR")
        ensure_scenarios(sorted({*train_ids, *test_ids}), None, args.scenario_root)
        data: dict[str, object] = {}
        build = lambda: data.setdefault("train", load_expert_data(train_ids, root=args.scenario_root))  # noqa: E731
        if "expert" in stages:
            profile(f"expert data of recordings {args.train}", build, args.top)
        build()
        runs = Path(tmp) / "runs"
        root = str(args.scenario_root)
        base = TrainConfig(algo="bc", train_recordings=tuple(train_ids), scenario_root=root, val_episodes=0,
                           threads=1)  # fmt: skip
        algos = args.algos.split(",") if "train" in stages else []
        if "evaluate" in stages and "bc" not in algos:
            algos.append("bc")
        for algo in algos:
            budget = {"timesteps": 4096, "bc_epochs": 1} if "gail" in algo else {"epochs": 1}
            cfg = replace(base, algo=algo)
            run = lambda cfg=cfg, budget=budget: run_training(  # noqa: E731
                cfg, budget, runs / cfg.algo, status=lambda m: None, expert=(data["train"], None)
            )
            if "train" in stages:
                profile(f"train {algo}: {budget}", run, args.top)
            else:
                run()
        if "evaluate" in stages:
            config = EvalConfig(policies=(str(runs / "bc"),), recordings=tuple(test_ids),
                                egos_per_recording=args.egos, scenario_root=root)  # fmt: skip
            profile(f"evaluate: BC and Human, {args.egos} egos of recordings {args.test}, one worker",
                    lambda: evaluate(config, Path(tmp) / "eval"), args.top)  # fmt: skip


if __name__ == "__main__":
    main()
