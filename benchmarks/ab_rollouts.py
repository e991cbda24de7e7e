"""One policy driving the first N eligible egos of recordings 16-18 in one process: wall and CPU seconds.

    python benchmarks/ab_rollouts.py SCENARIO_ROOT POLICY_DIR [N] [LABEL]

Written to compare code versions on one box: it imports the environment from today's layout or from the
flat one before issue 24 (2026-12-20 and earlier), so the same file runs under an old worktree's interpreter
(its own conversion of the scenarios: SCENARIO_ROOT) and under today's. Run the two alternately, A B A B,
so that the box's drift falls on both; on a shared box compare the CPU seconds.
"""

from __future__ import annotations

import sys
import time

from hdsumo.agents.common import load_policy

try:
    from hdsumo.env.envs import HighDEnv
    from hdsumo.env.rollout import rollout
except ImportError:  # the flat layout before issue 24
    from hdsumo.env import HighDEnv  # type: ignore[no-redef]
    from hdsumo.rollout import rollout  # type: ignore[no-redef]

RECORDINGS = ("track_16", "track_17", "track_18")


def main() -> None:
    root, run = sys.argv[1], sys.argv[2]
    n = int(sys.argv[3]) if len(sys.argv) > 3 else 20
    label = sys.argv[4] if len(sys.argv) > 4 else run
    policy = load_policy(run)
    kwargs = {k: tuple(v) if isinstance(v, list) else v for k, v in policy.env_kwargs.items()}
    env = HighDEnv(scenario_root=root, **kwargs)
    for name in RECORDINGS:  # each scenario loaded before the clock starts
        env.reset(seed=0, options={"recording": name})
    wall, cpu = time.perf_counter(), time.process_time()
    for name in RECORDINGS:
        for ego in env.eligible_egos(name)[:n]:
            rollout(env, policy, 0, name, int(ego), True)
    print(f"{label}: {time.perf_counter() - wall:.2f} s wall, {time.process_time() - cpu:.2f} s CPU, "
          f"{n} egos of each of {', '.join(RECORDINGS)}")  # fmt: skip
    env.close()


if __name__ == "__main__":
    main()
