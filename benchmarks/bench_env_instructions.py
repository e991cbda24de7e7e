"""Instructions an environment step executes, and its SUMO calls alone: a count that does not drift.

    python benchmarks/bench_env_instructions.py [--steps N] [--duration S]

Wall-clock figures on a shared 2-vCPU box move by tens of percent between minutes; the instructions a
process executes do not (valgrind's cachegrind counts them). This prints, per environment step (random
policy, dense recording, ``frames_per_action = 5``, resets included), the instructions of

- the environment: a run of N steps less a run of none (start-up, scenario loading and the first reset
  cancel out);
- its libsumo calls alone: the calls of that same run recorded (``bench_replay.env_sumo_calls``' recorder),
  then replayed with their arguments prepared, less a process that prepares them and replays none.

Their difference is the Python of the step (hdsumo's and numpy's). It needs ``valgrind`` on the PATH and
takes a few minutes (valgrind runs the interpreter some 50 times slower). Instructions are not time (SUMO's
C++ retires more of them a nanosecond than the interpreter does), but a change that removes Python work
shows in them at once, on any machine load.
"""

from __future__ import annotations

import argparse
import functools
import os
import pickle
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from benchdata import full_size_scenario

_RUN_ENV = """
import sys, numpy as np
from hdsumo.env import HighDEnv
env = HighDEnv(scenarios=({name!r},), scenario_root={root!r})
rng = np.random.default_rng(0)
env.reset(seed=0)
for a in rng.uniform(-0.2, 0.2, ({steps}, 2)).astype(np.float32):
    _, _, terminated, truncated, _ = env.step(a)
    if terminated or truncated:
        env.reset()
"""

_REPLAY_CALLS = """
import pickle, libsumo
from hdsumo.env import HighDEnv
env = HighDEnv(scenarios=({name!r},), scenario_root={root!r})
env.reset(seed=0)  # the SUMO state the recorded calls began in
calls = [(getattr(getattr(libsumo, d) if d else libsumo, n), a, k)
         for d, n, a, k in pickle.load(open({calls!r}, "rb"))]
if {replay}:
    for fn, args, kwargs in calls:
        fn(*args, **kwargs)
"""


def instructions(code: str) -> int:
    """Instructions valgrind counts for ``python -c code`` (the whole process)."""
    out = subprocess.run(
        ["valgrind", "--tool=cachegrind", "--cache-sim=no", "--cachegrind-out-file=/dev/null",
         sys.executable, "-c", code],
        capture_output=True, text=True, check=True, env=dict(os.environ, PYTHONHASHSEED="0"),
        cwd=tempfile.gettempdir(),  # not the repository: `python -c` puts the working directory first
    )  # fmt: skip
    return int(re.search(r"I\s+refs:\s+([\d,]+)", out.stderr).group(1).replace(",", ""))


def record_calls(root: str, name: str, steps: int, path: Path) -> int:
    """The libsumo calls of ``steps`` random steps (as :func:`instructions` runs them), pickled by name."""
    import libsumo
    from bench_replay import _Recording

    from hdsumo.env import HighDEnv

    env = HighDEnv(scenarios=(name,), scenario_root=root)
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    calls: list = []
    env.replay.sim.api = _Recording(libsumo, calls)
    for a in rng.uniform(-0.2, 0.2, (steps, 2)).astype(np.float32):
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    env.replay.sim.api = libsumo
    env.close()
    named = [(fn.__qualname__.rpartition(".")[0], fn.__name__, args, kw) for fn, args, kw in calls]
    path.write_bytes(pickle.dumps(named))
    return len(named)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=800)
    parser.add_argument(
        "--duration", type=float, default=300.0, help="recording seconds (default 300: loading is counted)"
    )
    args = parser.parse_args()
    sc = full_size_scenario(dense=True, duration=args.duration)
    root, name = str(sc.folder.parent.resolve()), sc.folder.name
    env = (instructions(_RUN_ENV.format(name=name, root=root, steps=args.steps))
           - instructions(_RUN_ENV.format(name=name, root=root, steps=0))) / args.steps  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        calls_file = Path(tmp) / "calls.pkl"
        n = record_calls(root, name, args.steps, calls_file)
        replay = functools.partial(_REPLAY_CALLS.format, name=name, root=root, calls=str(calls_file))
        sumo = (instructions(replay(replay=True)) - instructions(replay(replay=False))) / args.steps
    print(f"{sc.folder}, {args.steps} random steps, {n / args.steps:.0f} libsumo calls a step")
    print(f"instructions a step: env {env / 1e6:.2f} M; its SUMO calls alone {sumo / 1e6:.2f} M "
          f"({sumo / env:.0%}); the rest (Python) {(env - sumo) / 1e6:.2f} M")  # fmt: skip


if __name__ == "__main__":
    main()
