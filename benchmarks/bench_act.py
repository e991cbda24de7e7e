"""A policy's cost per decision: ``Policy.act`` on one observation, on its mode and sampled.

    python benchmarks/bench_act.py POLICY_DIR [POLICY_DIR ...] [--calls 500] [--rounds 5]

For a GAIL-family policy it also times SB3's ``ActorCriticPolicy.predict`` on the same normalised
observation, the path its ``act`` took before 2026-12-21 (that one also switched the network to eval mode at
every call, and sampled with torch's global generator). Rounds alternate the two, so that the box's drift
falls on both; the figures are the best and worst round's microseconds per call, one torch thread.
"""

from __future__ import annotations

import argparse
import functools
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import torch

from hdsumo.agents.common import load_policy


def per_call_us(fn: Callable[[], object], calls: int) -> float:
    t0 = time.perf_counter()
    for _ in range(calls):
        fn()
    return (time.perf_counter() - t0) / calls * 1e6


def sb3_predict(policy: Any, obs: np.ndarray, deterministic: bool) -> object:
    """What a GAIL policy's ``act`` did before 2026-12-21: normalise, then SB3's ``predict``."""
    with torch.no_grad():
        return policy.net.predict(policy.normaliser(obs), deterministic=deterministic)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policies", nargs="+")
    parser.add_argument("--calls", type=int, default=500)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    for name, value, high in (("--calls", args.calls, 1_000_000), ("--rounds", args.rounds, 1_000)):
        if not 1 <= value <= high:
            parser.error(f"{name} must be 1 to {high:,}, got {value}")
    torch.set_num_threads(1)
    for folder in args.policies:
        policy = load_policy(folder)
        obs = np.random.default_rng(0).normal(size=(1, int(policy.config["obs_dim"]))).astype(np.float32)
        gail_family = policy.algo in ("gail", "air-gail")
        for deterministic in (True, False):
            paths: dict[str, Callable[[], object]] = {
                "act": functools.partial(policy.act, obs, deterministic=deterministic)
            }
            if gail_family:
                paths["SB3 predict (before)"] = functools.partial(sb3_predict, policy, obs, deterministic)
            times: dict[str, list[float]] = {name: [] for name in paths}
            for _ in range(args.rounds):
                for name, fn in paths.items():
                    times[name].append(per_call_us(fn, args.calls))
            mode = "mode" if deterministic else "sampled"
            figures = ", ".join(f"{n} {min(v):.0f}-{max(v):.0f} us" for n, v in times.items())
            print(f"{policy.algo} {folder} ({mode}): {figures}")


if __name__ == "__main__":
    main()
