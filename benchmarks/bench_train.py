"""Training throughput and wall time of the drivers at their default sizes.

    python benchmarks/bench_train.py [--recordings 1-15] [--epochs N] [--gail-timesteps N] [--skip-offline]
                                     [--algos bc,mdn-bc,gan] [--scenario-root DIR] [--threads T]

Offline learners (bc, mdn-bc, gan): dataset building seconds, then samples/s and wall time of ``--epochs``
epochs (default: each algorithm's default budget) on the given built-in recordings. GAIL: env steps/s on 1
and 2 workers and the share of the PPO loop's time spent outside environment stepping, over
``--gail-timesteps`` decisions (0: skip GAIL). Targets: mdn-bc's default training on 15 recordings <= 5 min
on 2 cores, dataset building included; GAIL's time outside env stepping <= 30 %.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch

from hdsumo.agents.common import ActionSpec, Normaliser, RunLogger
from hdsumo.agents.train import TrainConfig, TrainingData, env_config_for, get_trainer
from hdsumo.common.paths import SCENARIO_ROOT
from hdsumo.converters.highd import parse_recording_spec
from hdsumo.data.dataset import load_expert_data


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--recordings", default="1-15")
    parser.add_argument("--scenario-root", type=Path, default=Path(SCENARIO_ROOT))
    parser.add_argument("--epochs", type=int, default=None, help="default: each algorithm's default")
    parser.add_argument("--gail-timesteps", type=int, default=8192)
    parser.add_argument("--skip-offline", action="store_true")
    parser.add_argument("--algos", default="bc,mdn-bc,gan", help="offline learners to time, comma-separated")
    parser.add_argument("--threads", type=int, default=None, help="torch threads (default: the learner's)")
    args = parser.parse_args()
    ids = parse_recording_spec(args.recordings)
    t0 = time.perf_counter()
    ds = load_expert_data(ids, root=args.scenario_root)
    build = time.perf_counter() - t0
    print(f"dataset: {len(ds)} pairs from {len(ids)} recordings in {build:.1f} s (conversion included)")
    cfg = TrainConfig(
        algo="bc", train_recordings=ids, val_recordings=(), scenario_root=str(args.scenario_root)
    )
    data = TrainingData(ds, None, Normaliser.from_dataset(ds), ActionSpec(), env_config_for(cfg, ids))
    if not args.skip_offline:
        print(f"{'algo':>8} {'epochs':>7} {'samples/s':>10} {'train s':>8} {'+ data s':>9}")
        for algo in args.algos.split(","):
            cls = get_trainer(algo)
            torch.set_num_threads(args.threads or cls.threads)  # as `hdsumo train` does
            config = cls.config_class(**({} if args.epochs is None else {"epochs": args.epochs}))
            trainer = cls(config, data, RunLogger(), seed=0)
            t0 = time.perf_counter()
            trainer.fit(lambda: None)
            wall = time.perf_counter() - t0
            print(f"{algo:>8} {config.epochs:>7} {len(ds) * config.epochs / wall:>10.0f} {wall:>8.1f} "
                  f"{wall + build:>9.1f}")  # fmt: skip
    print(f"{'gail':>8} {'workers':>7} {'steps/s':>10} {'wall s':>8} {'outside env':>12}")
    for n_envs in (1, 2) if args.gail_timesteps else ():
        cls = get_trainer("gail")
        torch.set_num_threads(args.threads or cls.threads)
        metrics: dict[str, float] = {}
        logger = RunLogger(listener=lambda step, m, into=metrics: into.update(m))
        trainer = cls(cls.config_class(timesteps=args.gail_timesteps, n_envs=n_envs), data, logger, seed=0)
        t0 = time.perf_counter()
        try:
            trainer.fit(lambda: None)
        finally:
            trainer.close()
        wall = time.perf_counter() - t0
        print(f"{'gail':>8} {n_envs:>7} {metrics['time/env_steps_per_s']:>10.0f} {wall:>8.1f} "
              f"{metrics['time/outside_env_fraction']:>11.0%}")  # fmt: skip


if __name__ == "__main__":
    main()
