"""The machine's own speed, so that figures measured on different boxes can be set side by side.

    python benchmarks/bench_machine.py [--rounds 3]

The project's "standard box" is not one machine: sessions have run on 2-vCPU VMs with Intel Xeon and AMD
EPYC processors, whose speed differs by 1.5-2.5x on the same code and data (benchmarks/README.md, "Today's
figures"), and a box's speed drifts by a third within a session. Print this beside a timing that is to be
compared with another session's. It measures, best and worst of ``--rounds``:

  python      a pure-Python loop (15 M iterations), one process; then two side by side (each's own time:
              the box's parallel scaling for the study's two workers)
  torch step  one BC-sized training step on one thread (512 x 46 pairs, two 256-wide hidden layers,
              backward, Adam) [ms]
  linear      one small linear layer (2 x 46 -> 64, PPO's rollout forward) warm, and after a 32 MB pass
              over memory (as between two rollout steps, where SUMO and the env run) [us]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import platform
import time

import numpy as np
import torch


def python_loop(_: int = 0) -> float:
    t0, s = time.perf_counter(), 0
    for i in range(15_000_000):
        s += i * i % 7
    return time.perf_counter() - t0


def torch_step_ms(steps: int = 200) -> float:
    torch.manual_seed(0)
    net = torch.nn.Sequential(
        torch.nn.Linear(46, 256), torch.nn.Tanh(), torch.nn.Linear(256, 256), torch.nn.Tanh(),
        torch.nn.Linear(256, 2),
    )  # fmt: skip
    opt = torch.optim.Adam(net.parameters())
    x, y = torch.randn(512, 46), torch.randn(512, 2)
    t0 = time.perf_counter()
    for _ in range(steps):
        loss = ((net(x) - y) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    return 1e3 * (time.perf_counter() - t0) / steps


def linear_us(cold: bool, calls: int = 2000) -> float:
    x, w, b = torch.randn(2, 46), torch.randn(64, 46), torch.randn(64)
    memory = np.random.default_rng(0).random(4_000_000)  # 32 MB
    total = 0.0
    with torch.no_grad():
        for _ in range(calls):
            if cold:
                memory.sum()
            t0 = time.perf_counter()
            torch.nn.functional.linear(x, w, b)
            total += time.perf_counter() - t0
    return 1e6 * total / calls


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(f"machine: {cpu_model()}, {mp.cpu_count()} CPUs, Python {platform.python_version()}, "
          f"torch {torch.__version__}")  # fmt: skip
    rows: dict[str, list[float]] = {"python loop, 1 process [s]": [], "python loop, 2 side by side [s]": [],
                                    "torch BC step, 1 thread [ms]": [], "linear 2x46->64 warm [us]": [],
                                    "linear 2x46->64 after 32 MB [us]": []}  # fmt: skip
    names = list(rows)
    with mp.get_context("spawn").Pool(2) as pool:
        for _ in range(args.rounds):
            rows[names[0]].append(python_loop())
            rows[names[1]] += pool.map(python_loop, [0, 1])
            rows[names[2]].append(torch_step_ms())
            rows[names[3]].append(linear_us(cold=False))
            rows[names[4]].append(linear_us(cold=True))
    for name, values in rows.items():
        print(f"  {name:<34} best {min(values):8.2f}  worst {max(values):8.2f}")


if __name__ == "__main__":
    main()
