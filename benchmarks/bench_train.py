"""Training throughput and wall time of the drivers at their default sizes.

    python benchmarks/bench_train.py [--recordings 1-15] [--epochs N] [--gail-timesteps N] [--skip-offline]
                                     [--algos bc,mdn-bc,gan] [--scenario-root DIR] [--threads T]
                                     [--gail-algos gail,air-gail] [--gail-envs 1,2] [--protocol TOML]
                                     [--expert DIR] [--bc-epochs N] [--no-env-bound]

Offline learners (bc, mdn-bc, gan): dataset building seconds, then samples/s and wall time of ``--epochs``
epochs (default: each algorithm's default budget) on the given built-in recordings. GAIL-family learners
(``--gail-algos``): over ``--gail-timesteps`` decisions (0: skip) on each of ``--gail-envs`` environment
counts, the run's wall time by part (setup, BC warm start, env steps, the wrapper's reward, policy
inference, PPO update, discriminator, checkpoints, validation as ``hdsumo train`` runs it), the share
outside env stepping of the run and of PPO's loop alone, the sha256 of the policy and the discriminator
(two versions of the code that change no result print the same), and beside it the env-only bound: the
same number of env steps acting a constant action (``--no-env-bound``: not). ``--bc-epochs`` overrides
the warm start's epochs. ``--protocol`` takes a study's recordings, control, validation and GAIL configs
(its budget is ``--gail-timesteps``); ``--expert`` its ``expert/`` folder instead of building the pairs
again. The study's figures:

    python benchmarks/bench_train.py --protocol experiments/yildirim2023.toml --skip-offline \
        --scenario-root /work/pilot/nets --expert /work/pilot/study/expert --gail-algos gail,air-gail \
        --gail-envs 2 --gail-timesteps 30720

Targets: mdn-bc's default training on 15 recordings <= 5 min on 2 cores, dataset building included; a GAIL
run's time outside env stepping <= a third (issue 25).
"""

from __future__ import annotations

import argparse
import functools
import hashlib
import io
import time
from pathlib import Path

import numpy as np
import torch

from hdsumo.agents.common import ActionSpec, Normaliser, RunLogger
from hdsumo.agents.train import (
    TrainConfig,
    TrainingData,
    action_errors,
    action_spec_for,
    closed_loop,
    env_config_for,
    expert_data,
    get_trainer,
)
from hdsumo.common.paths import SCENARIO_ROOT
from hdsumo.converters.highd import parse_recording_spec
from hdsumo.data.dataset import ExpertDataset
from hdsumo.env.envs import HighDEnv
from hdsumo.env.vec_env import SumoVecEnv
from hdsumo.study.protocol import load_protocol


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--recordings", default="1-15")
    parser.add_argument("--scenario-root", type=Path, default=Path(SCENARIO_ROOT))
    parser.add_argument("--epochs", type=int, default=None, help="default: each algorithm's default")
    parser.add_argument("--gail-timesteps", type=int, default=8192)
    parser.add_argument("--skip-offline", action="store_true")
    parser.add_argument("--algos", default="bc,mdn-bc,gan", help="offline learners to time, comma-separated")
    parser.add_argument("--threads", type=int, default=None, help="torch threads (default: the learner's)")
    parser.add_argument("--gail-algos", default="gail", help="GAIL-family learners to time (gail,air-gail)")
    parser.add_argument("--gail-envs", default="1,2", help="environment counts to time them on")
    parser.add_argument("--bc-epochs", type=int, default=None,
                        help="the GAIL-family warm start's epochs (default: the config's)")  # fmt: skip
    parser.add_argument("--no-env-bound", action="store_true", help="skip the env-only bound after each run")
    parser.add_argument("--protocol", default=None, help="a study protocol: its recordings, control, "
                        "validation and GAIL configs (the budget is --gail-timesteps)")  # fmt: skip
    parser.add_argument("--expert", type=Path, default=None,
                        help="a study's expert/ folder (train.npz, val.npz), not built again")  # fmt: skip
    args = parser.parse_args()
    overrides: dict[str, dict] = {}
    if args.protocol is not None:
        protocol = load_protocol(args.protocol)
        cfg = protocol.train_config(protocol.drivers[0], protocol.seeds[0], str(args.scenario_root))
        overrides = {d.algo: dict(d.config) for d in protocol.drivers}
    else:
        ids = parse_recording_spec(args.recordings)
        cfg = TrainConfig(
            algo="bc", train_recordings=ids, val_recordings=(), scenario_root=str(args.scenario_root)
        )
    t0 = time.perf_counter()
    if args.expert is not None:
        ds = ExpertDataset.load(args.expert / "train.npz")
        val = ExpertDataset.load(args.expert / "val.npz") if cfg.val_recordings else None
    else:
        ds, val = expert_data(cfg)
    build = time.perf_counter() - t0
    print(f"dataset: {len(ds)} pairs from {len(cfg.train_recordings)} recordings in {build:.1f} s "
          f"(conversion included)")  # fmt: skip
    ids = cfg.train_recordings
    data = TrainingData(ds, val, Normaliser.from_dataset(ds), ActionSpec(), env_config_for(cfg, ids))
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
    if not args.gail_timesteps:
        return
    if args.protocol is not None:  # the study's control (its grid fitted to these pairs), as its runs train
        data.action_spec = action_spec_for(cfg, ds)
        data.env_config = env_config_for(cfg, cfg.train_recordings, data.action_spec)
    for algo in args.gail_algos.split(","):
        for n_envs in (int(n) for n in args.gail_envs.split(",")):
            time_gail(algo, n_envs, args, cfg, data, overrides.get(algo, {}))


def time_gail(algo: str, n_envs: int, args, cfg: TrainConfig, data: TrainingData, overrides: dict) -> None:
    """One GAIL-family run's wall time by part (GAILTrainer.seconds, validation), and the env-only bound."""
    cls = get_trainer(algo)
    torch.set_num_threads(args.threads or cls.threads)
    metrics: dict[str, float] = {}
    logger = RunLogger(listener=lambda step, m, into=metrics: into.update(m))
    fields = overrides | {"timesteps": args.gail_timesteps, "n_envs": n_envs}
    if args.bc_epochs is not None:
        fields["bc_epochs"] = args.bc_epochs
    config = cls.config_class(**fields)
    t0 = time.perf_counter()
    trainer = cls(config, data, logger, seed=0)
    try:
        trainer.fit(lambda: None)
    finally:
        trainer.close()
    parts = dict(trainer.seconds)
    t1 = time.perf_counter()
    if data.val is not None:  # what run_training does after training
        action_errors(trainer.policy, data.val, data.train.actions.mean(axis=0))
        if cfg.val_episodes:
            val_env = env_config_for(cfg, cfg.val_recordings, data.action_spec)
            closed_loop(trainer.policy, val_env, cfg.val_episodes, cfg.seed)
    parts["validation"] = time.perf_counter() - t1
    wall = time.perf_counter() - t0
    parts["other"] = wall - sum(parts.values())
    bound, episodes = env_only_seconds(data, n_envs, trainer.progress)
    print(f"\n{algo}, {n_envs} env(s), {trainer.progress} decisions: {wall:.1f} s, "
          f"{metrics['time/env_steps_per_s']:.0f} env steps/s in PPO's loop")  # fmt: skip
    for part, seconds in parts.items():
        # a warm start with the same inputs as one in hdsumo's cache is loaded from it (agents.gail)
        cached = " (loaded from the cache)" if part == "bc_warmstart" and trainer.warm_start_loaded else ""
        print(f"  {part:>13} {seconds:8.1f} s {seconds / wall:6.1%}{cached}")
    outside = wall - parts["env"]
    print(f"  {'outside env':>13} {outside:8.1f} s {outside / wall:6.1%}  (target <= 33 %)")
    loop = ("env", "reward", "policy", "ppo_update", "disc_update", "checkpoint")
    in_loop = sum(parts[p] for p in loop)
    print(f"  {'of PPO loop':>13} {in_loop - parts['env']:8.1f} s {1 - parts['env'] / in_loop:6.1%}  "
          f"(the loop alone: no setup, warm start, validation)")  # fmt: skip
    # the same seed gives the same networks: compare these across versions of the code
    print(f"  sha256 policy {_digest(trainer.policy.net.state_dict())}, "
          f"discriminator {_digest(trainer.discriminator.state_dict())}")  # fmt: skip
    if args.no_env_bound:
        return
    n = trainer.progress
    print(f"  {'env-only bound':>13} {bound:8.1f} s: the same {n} env steps, constant action ({n / bound:.0f}"
          f" steps/s, {episodes} episodes of {n / max(episodes, 1):.0f} steps; the policy's last iteration: "
          f"{metrics.get('rollout/ep_length', 0):.0f})")  # fmt: skip


def _digest(state: dict) -> str:
    buffer = io.BytesIO()
    torch.save(state, buffer)
    return hashlib.sha256(buffer.getvalue()).hexdigest()[:16]


def env_only_seconds(data: TrainingData, n_envs: int, decisions: int) -> tuple[float, int]:
    """Wall time of ``decisions`` environment steps on the same vector env, acting a constant action (the
    expert's mean acceleration): the floor that no policy or learner can go below; and the episodes run."""
    spec = data.action_spec
    action = spec.to_env(data.train.actions.mean(axis=0, keepdims=True))
    venv = SumoVecEnv([functools.partial(HighDEnv, data.env_config) for _ in range(n_envs)])
    try:
        t0 = time.perf_counter()
        venv.seed(0)
        venv.reset()
        actions = np.repeat(action, n_envs, axis=0)
        episodes = 0
        for _ in range(-(-decisions // n_envs)):
            episodes += int(venv.step(actions)[2].sum())
        return time.perf_counter() - t0, episodes
    finally:
        venv.close()


if __name__ == "__main__":
    main()
