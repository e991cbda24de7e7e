"""What a small torch call costs right after a SUMO step, against the same call made back to back.

    python benchmarks/bench_cold_calls.py [--calls N] [--rounds R]

Between two rollout steps of GAIL, SUMO and the environment run and push torch's code and the networks'
weights out of the caches. Here a 32 MB pass over memory stands in for them before each call ("cold"), and
the same calls then run one after another ("warm"), for:
- the discriminator's reward of one vector step (2 pairs, GAIL's default 128-128 network);
- PPO's rollout forward of 2 observations through SB3's ``ActorCriticPolicy`` and through
  ``agents.gail.RolloutPolicy`` (the same kernels without SB3's layers; the outputs are checked equal);
- the rollout's categorical draw of 2 actions among 40, ``torch.multinomial`` against
  ``agents.gail.draw_categorical`` (the same draws, checked equal);
- the same forward in numpy, ``agents.gail.NumpyRollout``, as GAIL's rollouts run it (numpy's float32
  sums differ from torch's in the last bits: its values are checked to float32's precision);
- the discriminator's rewards of a whole 512-step rollout of 2 environments (1,024 pairs) in one call, as
  GAIL computes them at a rollout's end: divide by 512 for its cost per vector step.
Prints microseconds per call, the median of ``--rounds`` interleaved rounds.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from gymnasium import spaces
from stable_baselines3.common.policies import ActorCriticPolicy
from torch.distributions import Distribution

from hdsumo.agents.gail import RolloutPolicy, draw_categorical, ppo_policy_kwargs
from hdsumo.agents.nets import mlp

MAX_CALLS = 100_000
MAX_ROUNDS = 100


def cold_and_warm_us(call: Callable[[Any], object], inputs: list[Any]) -> tuple[float, float]:
    """Microseconds per call: each after a 32 MB pass over memory, then all back to back."""
    junk = np.zeros(8 << 20, dtype=np.float32)
    cold = 0.0
    for x in inputs:
        junk += 1.0
        t0 = time.perf_counter()
        call(x)
        cold += time.perf_counter() - t0
    t0 = time.perf_counter()
    for x in inputs:
        call(x)
    warm = time.perf_counter() - t0
    return cold / len(inputs) * 1e6, warm / len(inputs) * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=400)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    for name, value, high in (("--calls", args.calls, MAX_CALLS), ("--rounds", args.rounds, MAX_ROUNDS)):
        if not 1 <= value <= high:
            parser.error(f"{name} must be 1 to {high}, got {value}")
    torch.set_num_threads(1)  # as GAIL trains
    Distribution.set_default_validate_args(False)  # as GAIL's rollouts run
    rng = np.random.default_rng(0)
    disc = mlp(48, (128, 128), 1, "tanh")
    pairs = [torch.from_numpy(rng.normal(size=(2, 48)).astype(np.float32)) for _ in range(args.calls)]
    # 196 KB each: at most 64 of them, whatever --calls (each still after its own 32 MB pass)
    rollouts = [torch.from_numpy(rng.normal(size=(1024, 48)).astype(np.float32))
                for _ in range(min(args.calls, 64))]  # fmt: skip
    obs = [torch.from_numpy(rng.normal(size=(2, 46)).astype(np.float32)) for _ in range(args.calls)]
    obs_space = spaces.Box(-np.inf, np.inf, shape=(46,), dtype=np.float32)
    kwargs = ppo_policy_kwargs({"hidden": (128, 128), "activation": "tanh", "log_std_init": -1.0})
    ours = RolloutPolicy(obs_space, spaces.Discrete(40), lambda _: 0.0, **kwargs)
    sb3 = ActorCriticPolicy(obs_space, spaces.Discrete(40), lambda _: 0.0, **kwargs)
    sb3.load_state_dict(ours.state_dict())
    in_numpy = RolloutPolicy(obs_space, spaces.Discrete(40), lambda _: 0.0, **kwargs)
    in_numpy.load_state_dict(ours.state_dict())
    assert in_numpy.rollout_in_numpy(), "NumpyRollout does not run this policy"
    for net in (ours, sb3, in_numpy):
        net.set_training_mode(False)
    with torch.no_grad():
        outputs = []
        for net in (ours, sb3):  # the same draws from the same generator state
            torch.manual_seed(0)
            outputs.append([torch.cat([t.float().reshape(-1) for t in net(o)]) for o in obs[:50]])
        assert all(torch.equal(a, b) for a, b in zip(*outputs, strict=True)), "not SB3's outputs"
        probs = [F.softmax(torch.from_numpy(rng.normal(0, 2, size=(2, 40)).astype(np.float32)), -1)
                 for _ in range(args.calls)]  # fmt: skip
        draws = []
        for draw in (lambda p: torch.multinomial(p, 1, True).T.reshape(-1), draw_categorical):
            torch.manual_seed(0)
            draws.append(torch.stack([draw(p) for p in probs]))
        assert torch.equal(*draws), "not torch.multinomial's draws"
        for o in obs[:20]:  # the same network: its values agree to float32 rounding
            assert np.allclose(in_numpy(o)[1].numpy(), ours(o)[1].numpy(), atol=1e-5), "not the same network"
        calls = {  # name: (call, its inputs)
            "discriminator reward, 2 pairs": (lambda x: F.softplus(disc(x)[:, 0]).numpy(), pairs),
            "PPO forward, SB3's": (sb3, obs),
            "PPO forward, RolloutPolicy": (ours, obs),
            "PPO forward, NumpyRollout": (in_numpy, obs),
            "discriminator reward, 1,024 pairs": (lambda x: F.softplus(disc(x)[:, 0]).numpy(), rollouts),
            "draw, torch.multinomial": (lambda p: torch.multinomial(p, 1, True), probs),
            "draw, draw_categorical": (draw_categorical, probs),
        }
        rounds: dict[str, list[tuple[float, float]]] = {name: [] for name in calls}
        for _ in range(args.rounds):  # interleaved: the box's speed drifts
            for name, (call, inputs) in calls.items():
                rounds[name].append(cold_and_warm_us(call, inputs))
        for name, measured in rounds.items():
            cold = statistics.median(r[0] for r in measured)
            warm = statistics.median(r[1] for r in measured)
            print(f"{name:>32}: cold {cold:6.0f} us, warm {warm:6.0f} us a call "
                  f"(median of {args.rounds} interleaved rounds of {len(calls[name][1])})")  # fmt: skip


if __name__ == "__main__":
    main()
