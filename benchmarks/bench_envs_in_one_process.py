"""Two environments in one process: what the second one costs, in a worker process or over TraCI.

    python benchmarks/bench_envs_in_one_process.py [--steps N] [--duration S]

libsumo holds one simulation per process, so a second ``HighDEnv`` in the same process (SB3's default
``DummyVecEnv``, PettingZoo's and Gymnasium's determinism checks) cannot have it. Two ways were measured,
and the faster is hdsumo's: the environment in a worker process of its own behind the same API
(:mod:`hdsumo.env.worker`), or its simulation over a TraCI connection of its own (what
:class:`hdsumo.sim.simulation.SumoSimulation` does for any other second simulation). Prints environment steps
per second with a random policy on a dense built-in recording (``frames_per_action = 5``): the lone
environment on libsumo, then a second environment while the first is open, in a worker and over TraCI, and
SB3's ``SubprocVecEnv`` of two (each its own libsumo: the way the warning names) for comparison.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from benchdata import full_size_scenario
from hdsumo.env import HighDEnv


class _OverTraci(HighDEnv):
    """A second environment kept in this process: its simulation falls back to TraCI."""

    def _in_worker(self):  # noqa: ANN202 - the measurement's alternative, not hdsumo's way
        return None


def steps_per_second(env: HighDEnv, steps: int, seed: int = 0) -> float:
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    t0 = time.perf_counter()
    for _ in range(steps):
        action = rng.uniform(-0.3, 0.3, size=2).astype(np.float32)
        *_, term, trunc, _ = env.step(action)
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - t0)


def subproc_steps_per_second(kwargs: dict, steps: int) -> float:
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = make_vec_env(HighDEnv, n_envs=2, env_kwargs=kwargs, vec_env_cls=SubprocVecEnv)
    try:
        venv.reset()
        rng = np.random.default_rng(0)
        t0 = time.perf_counter()
        for _ in range(steps // 2):
            venv.step(rng.uniform(-0.3, 0.3, size=(2, 2)).astype(np.float32))
        return 2 * (steps // 2) / (time.perf_counter() - t0)
    finally:
        venv.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--duration", type=float, default=300.0, help="recording length [s]")
    args = parser.parse_args()
    scenario = full_size_scenario(dense=True, duration=args.duration)
    kwargs = {"scenarios": (str(scenario.folder),), "scenario_root": str(scenario.folder.parent)}
    first, second, third = HighDEnv(**kwargs), HighDEnv(**kwargs), _OverTraci(**kwargs)
    try:
        alone = steps_per_second(first, args.steps)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the one-time notice of the second simulation
            beside = steps_per_second(second, args.steps)
            traci = steps_per_second(third, args.steps)
        assert second.runs_in_worker and third.replay.sim.backend == "traci"
    finally:
        for env in (first, second, third):
            env.close()
    sub = subproc_steps_per_second(kwargs, args.steps)
    print(f"dense recording {scenario.folder.name} ({args.duration:g} s), random policy, {args.steps} steps")
    print(f"  first environment, libsumo:                    {alone:6.0f} steps/s")
    print(f"  second environment, in a worker process:       {beside:6.0f} steps/s ({beside / alone:.2f}x)")
    print(f"  second environment, over TraCI instead:        {traci:6.0f} steps/s ({traci / alone:.2f}x)")
    print(f"  SB3 SubprocVecEnv of 2 (one libsumo each):     {sub:6.0f} steps/s in all")


if __name__ == "__main__":
    main()
