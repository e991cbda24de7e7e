"""Replay and environment throughput on full-size recordings.

    python benchmarks/bench_replay.py [--traci-seconds S] [--env-steps N] [--rounds R] [--env-only]
                                      [--one-process] [--duration S]

Prints:
- replay of a full-size typical recording with libsumo: wall seconds and real-time factor; the same first
  ``--traci-seconds`` of it with libsumo and with traci, side by side (target: libsumo >= 200x real time,
  >= 20x faster than traci);
- bare SUMO stepping of the same vehicles from the routes file, no moveToXY (the floor; target: replay
  within 2x of it), and the replay's SUMO calls alone with every argument prepared beforehand (the least any
  replay that calls moveToXY for each vehicle each frame can cost through libsumo);
- environment steps per second with a random policy on a dense recording, one process and over 2 workers
  with hdsumo's SumoVecEnv and SB3's SubprocVecEnv (targets: >= 1,000 steps/s, >= 1.6x that with 2
  workers), and reset time; and two lone environments stepping at once in their own processes, free
  running, as the machine's ceiling for any vector env (medians of interleaved rounds, and each round's
  ratios); and what SumoVecEnv costs by itself, stepping environments that take a fixed time;
- peak memory of one environment process on the full-size recording (target <= 500 MB).
"""

from __future__ import annotations

import argparse
import functools
import multiprocessing as mp
import subprocess
import sys
import time
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from benchdata import full_size_scenario
from hdsumo.data.synth import DEFAULT_DURATION
from hdsumo.datatypes.scenario import Scenario
from hdsumo.sim.replay import MATCH_RADIUS, Replay
from hdsumo.sim.simulation import SumoSimulation


def replay_seconds(scenario: Scenario, frames: int | None, backend: str) -> tuple[float, int]:
    replay = Replay(scenario, backend=backend)
    replay.start(1)
    t0 = time.perf_counter()
    try:
        stats = replay.run(frames)
    finally:
        replay.close()
    return time.perf_counter() - t0, stats.frames


def bare_sumo_seconds(scenario: Scenario) -> tuple[float, int]:
    cfg = scenario.folder / scenario.info["files"]["config"]
    with SumoSimulation(["-c", str(cfg), "--no-warnings", "true"]) as sim:
        t0 = time.perf_counter()
        steps = 0
        while steps < scenario.num_frames:
            sim.step()
            steps += 1
        return time.perf_counter() - t0, steps


def sumo_calls_seconds(scenario: Scenario) -> float:
    """The replay's SUMO calls alone: each frame's removals, insertions, ``moveToXY(keepRoute=2)`` and
    ``setSpeed`` of every vehicle and ``simulationStep``, their arguments prepared before the clock starts
    (from the replay's own tables). A replay that places every vehicle with moveToXY each frame cannot be
    faster than this through libsumo."""
    replay = Replay(scenario)
    c = replay.columns
    frames = []
    before: set[int] = set()
    for frame in range(1, scenario.num_frames + 1):
        rows = replay._rows(frame)
        ids, sids = c["id"][rows].tolist(), replay._sid[rows].tolist()
        gone = [str(v) for v in before - set(ids)]
        new = [
            (v, sid, int(c["lane"][r]), float(c["speed"][r]), r)
            for v, sid, r in zip(ids, sids, rows.tolist(), strict=True)
            if v not in before
        ]
        moves = list(zip(sids, replay._edge[rows].tolist(), c["lane"][rows].tolist(), c["x"][rows].tolist(),
                         c["y"][rows].tolist(), c["angle"][rows].tolist(), strict=True))  # fmt: skip
        frames.append((gone, new, moves, list(zip(sids, c["speed"][rows].tolist(), strict=True))))
        before = set(ids)
    replay.start(1)
    vehicle, step = replay.sim.api.vehicle, replay.sim.api.simulationStep
    move, set_speed = vehicle.moveToXY, vehicle.setSpeed
    t0 = time.perf_counter()
    for gone, new, moves, speeds in frames:
        for sid in gone:
            vehicle.remove(sid)
        for args in new:
            replay._add(*args)
        for sid, edge, lane, x, y, angle in moves:
            move(sid, edge, lane, x, y, angle, 2, MATCH_RADIUS)
        for sid, speed in speeds:
            set_speed(sid, speed)
        step()
    elapsed = time.perf_counter() - t0
    replay.close()
    return elapsed


class _Recording:
    """A stand-in for the libsumo module (or one of its domains) that records every call made through it,
    the function and its arguments, into ``calls`` before making it."""

    def __init__(self, target: Any, calls: list[tuple[Any, tuple, dict]]) -> None:
        self._target, self._calls = target, calls

    def __getattr__(self, name: str) -> Any:
        attr = getattr(self._target, name)
        if isinstance(attr, type):  # a domain (vehicle, simulation, route)
            return _Recording(attr, self._calls)

        def call(*args: Any, **kwargs: Any) -> Any:
            self._calls.append((attr, args, kwargs))
            return attr(*args, **kwargs)

        return call


def env_sumo_calls(scenario: Scenario, steps: int) -> tuple[float, float, dict[str, int]]:
    """The environment's own libsumo calls alone, as a bound on its steps/s: one run of ``steps`` random
    steps (resets included) records every call its replay makes (removals, insertions and their setters,
    ``moveToXY``/``setSpeed`` of the replayed vehicles and of the ego, ``simulationStep``, the reads of
    states, collisions and teleports), then a second environment, reset with the same seed to the same
    SUMO state, has them replayed with every argument prepared before the clock starts. Returns (env
    steps/s of the recorded run, steps/s of the calls alone, calls per step by name)."""
    import libsumo

    make = _make_env(str(scenario.folder.parent), scenario.folder.name)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.2, 0.2, (steps, 2)).astype(np.float32)
    calls: list[tuple[Any, tuple, dict]] = []
    env = make()
    env.reset(seed=0)
    env.replay.sim.api = _Recording(libsumo, calls)
    t0 = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    env_rate = steps / (time.perf_counter() - t0)
    env.replay.sim.api = libsumo
    env.close()
    env = make()
    env.reset(seed=0)  # the same ego at the same frame: the SUMO state the recorded calls began in
    t0 = time.perf_counter()
    for fn, args, kwargs in calls:
        fn(*args, **kwargs)
    calls_rate = steps / (time.perf_counter() - t0)
    env.close()
    names: dict[str, int] = {}
    for fn, _, _ in calls:
        names[fn.__name__] = names.get(fn.__name__, 0) + 1
    return env_rate, calls_rate, names


def _make_env(root: str, name: str):
    def make():
        from hdsumo.env import HighDEnv

        return HighDEnv(scenarios=(name,), scenario_root=root)

    return make


def env_steps_per_second(scenario: Scenario, steps: int, workers: int, vec: str) -> float:
    """Steps/s with uniform random actions, through a vector env: ``vec`` is ``"sumo"`` (hdsumo's
    SumoVecEnv; with one environment, the env stepped in this process) or ``"subproc"`` (SB3's
    SubprocVecEnv). Resets happen inside (auto-reset), as in training."""
    from stable_baselines3.common.vec_env import SubprocVecEnv

    from hdsumo.env.vec_env import SumoVecEnv

    root, name = str(scenario.folder.parent), scenario.folder.name
    fns = [_make_env(root, name)] * workers
    venv = SubprocVecEnv(fns, start_method="forkserver") if vec == "subproc" else SumoVecEnv(fns)
    rng = np.random.default_rng(0)
    venv.seed(0)
    venv.reset()
    for _ in range(100):  # warm-up: first scenario load, first episodes
        venv.step(rng.uniform(-0.2, 0.2, (workers, 2)).astype(np.float32))
    t0 = time.perf_counter()
    for _ in range(steps // workers):
        venv.step(rng.uniform(-0.2, 0.2, (workers, 2)).astype(np.float32))
    elapsed = time.perf_counter() - t0
    venv.close()
    return (steps // workers) * workers / elapsed


class _FixedTimeEnv(gym.Env):
    """Steps in a fixed wall time (busy, like SUMO), with hdsumo's observation and action spaces and an
    info dict of its size: what a vector env costs by itself, apart from the traffic's varying step times."""

    observation_space = spaces.Box(-np.inf, np.inf, (46,), np.float32)
    action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)

    def __init__(self, step_s: float = 0.8e-3) -> None:
        self.step_s = step_s
        self.info = {f"key{i}": float(i) for i in range(20)}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        return np.zeros(46, np.float32), {}

    def step(self, action):
        until = time.perf_counter() + self.step_s
        while time.perf_counter() < until:
            pass
        return np.zeros(46, np.float32), 0.0, False, False, dict(self.info)


def vec_env_overhead_us(steps: int = 3000, step_s: float = 0.8e-3) -> dict[int, float]:
    """Microseconds a vector step takes beyond one fixed-time env step, for SumoVecEnv over 1 and 2 envs."""
    from hdsumo.env.vec_env import SumoVecEnv

    out = {}
    for n in (1, 2):
        venv = SumoVecEnv([functools.partial(_FixedTimeEnv, step_s)] * n)
        venv.reset()
        actions = np.zeros((n, 2), np.float32)
        for _ in range(200):
            venv.step(actions)
        t0 = time.perf_counter()
        for _ in range(steps):
            venv.step(actions)
        out[n] = 1e6 * ((time.perf_counter() - t0) / steps - step_s)
        venv.close()
    return out


def _free_running(root: str, name: str, steps: int, seed: int, barrier: Any, out: Any) -> None:
    env = _make_env(root, name)()
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    for k in range(100 + steps):
        if k == 100:  # warmed up: start together
            barrier.wait()
            t0 = time.perf_counter()
        _, _, terminated, truncated, _ = env.step(rng.uniform(-0.2, 0.2, 2).astype(np.float32))
        if terminated or truncated:
            env.reset()
    out.put(time.perf_counter() - t0)
    env.close()


def free_running_steps_per_second(scenario: Scenario, steps: int, processes: int) -> float:
    """Steps/s of ``processes`` lone environments stepping at once in their own processes, with no
    lockstep and no messages: what the machine's cores allow, the ceiling of any vector env."""
    ctx = mp.get_context("forkserver")
    barrier, out = ctx.Barrier(processes), ctx.Queue()
    root, name = str(scenario.folder.parent), scenario.folder.name
    per = steps // processes
    procs = [
        ctx.Process(target=_free_running, args=(root, name, per, seed, barrier, out))
        for seed in range(processes)
    ]
    for p in procs:
        p.start()
    slowest = max(out.get() for _ in procs)
    for p in procs:
        p.join()
    return per * processes / slowest


def reset_ms(scenario: Scenario, resets: int = 200) -> float:
    """Mean wall time of a reset (a jump to another ego's first frame) [ms]."""
    env = _make_env(str(scenario.folder.parent), scenario.folder.name)()
    env.reset(seed=0)
    t0 = time.perf_counter()
    for _ in range(resets):
        env.reset()
    elapsed = time.perf_counter() - t0
    env.close()
    return 1000 * elapsed / resets


def peak_memory_mb(scenario: Scenario, steps: int) -> float:
    code = f"""
import numpy as np
from hdsumo.env import HighDEnv
env = HighDEnv(scenarios=({scenario.folder.name!r},), scenario_root={str(scenario.folder.parent)!r})
env.reset(seed=0)
for i in range({steps}):
    _, _, t, tr, _ = env.step(np.zeros(2, dtype=np.float32))
    if t or tr:
        env.reset()
env.close()
# VmHWM, not ru_maxrss: the latter carries over the (much larger) parent's peak through fork and exec
print(next(int(line.split()[1]) for line in open("/proc/self/status") if line.startswith("VmHWM")) / 1024)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--traci-seconds", type=float, default=60.0, help="recording seconds for the traci race"
    )
    parser.add_argument("--env-steps", type=int, default=5000)
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds of the env figures")
    parser.add_argument("--env-only", action="store_true", help="only the env figures (and memory)")
    parser.add_argument(
        "--one-process", action="store_true", help="only one process's env figure and its SUMO calls' bound"
    )
    parser.add_argument(
        "--duration", type=float, default=DEFAULT_DURATION, help="recording seconds (default: full size)"
    )
    args = parser.parse_args()
    dense = full_size_scenario(dense=True, duration=args.duration)
    if args.one_process:
        print(f"python {sys.version.split()[0]}; scenario {dense.folder}")
        one_process_figures(dense, args.env_steps, args.rounds)
        return
    typical = full_size_scenario(dense=False, duration=args.duration)
    fps = 1.0 / typical.step_length
    print(f"python {sys.version.split()[0]}; scenarios {typical.folder}, {dense.folder}")
    if not args.env_only:
        replay_figures(typical, dense, fps, args.traci_seconds)
    env_figures(dense, args.env_steps, args.rounds)
    print(f"peak memory of one env process on the typical recording: {peak_memory_mb(typical, 2000):.0f} MB")


def replay_figures(typical: Scenario, dense: Scenario, fps: float, traci_seconds: float) -> None:
    for label, sc in (("typical", typical), ("dense", dense)):
        wall, frames = replay_seconds(sc, None, "libsumo")
        floor, _ = bare_sumo_seconds(sc)
        calls = sumo_calls_seconds(sc)
        print(
            f"replay {label:8s} {sc.info['num_vehicles']:5d} vehicles {frames:6d} frames: "
            f"libsumo {wall:6.2f} s = {frames / fps / wall:6.0f}x real time; bare SUMO floor {floor:6.2f} s; "
            f"replay/floor {wall / floor:4.2f}; "
            f"its SUMO calls alone {calls:.2f} s = {calls / floor:4.2f}x the floor"
        )
    n = int(traci_seconds * fps)
    lib, frames = replay_seconds(typical, n, "libsumo")
    tra, _ = replay_seconds(typical, n, "traci")
    print(
        f"first {traci_seconds:g} s of typical: libsumo {lib:.2f} s ({frames / fps / lib:.0f}x), "
        f"traci {tra:.2f} s "
        f"({frames / fps / tra:.0f}x); libsumo is {tra / lib:.1f}x faster"
    )


def one_process_figures(dense: Scenario, steps: int, rounds: int) -> None:
    """The env in one process beside its SUMO calls alone, interleaved rounds."""
    env, calls = [], []
    for _ in range(rounds):
        env.append(env_steps_per_second(dense, steps, 1, "sumo"))
        calls.append(env_sumo_calls(dense, steps)[1])
    names = env_sumo_calls(dense, steps)[2]
    one, bound = float(np.median(env)), float(np.median(calls))
    print(
        f"env on dense, random policy, frames_per_action=5, one process, median of {rounds} rounds: "
        f"{one:.0f} steps/s; its SUMO calls alone {bound:.0f} steps/s (SUMO's share of the env's time "
        f"{one / bound:.0%})"
    )
    print(
        "  rounds: env "
        + ", ".join(f"{v:.0f}" for v in env)
        + "; calls "
        + ", ".join(f"{v:.0f}" for v in calls)
    )
    print(
        "  calls a step: "
        + ", ".join(f"{k} {v / steps:.1f}" for k, v in sorted(names.items(), key=lambda kv: -kv[1]))
    )


def env_figures(dense: Scenario, steps: int, rounds: int) -> None:
    # Interleaved rounds, medians: this VM's speed drifts by tens of percent over minutes.
    runs: dict[str, list[float]] = {"one": [], "calls": [], "sumo": [], "subproc": [], "free": []}
    for _ in range(rounds):
        runs["one"].append(env_steps_per_second(dense, steps, 1, "sumo"))
        runs["calls"].append(env_sumo_calls(dense, steps)[1])
        runs["sumo"].append(env_steps_per_second(dense, steps, 2, "sumo"))
        runs["subproc"].append(env_steps_per_second(dense, steps, 2, "subproc"))
        runs["free"].append(free_running_steps_per_second(dense, steps, 2))
    one, calls, two, sub = (float(np.median(runs[k])) for k in ("one", "calls", "sumo", "subproc"))
    print(
        f"env on dense, random policy, frames_per_action=5, median of {rounds} rounds: 1 process "
        f"{one:.0f} steps/s (reset {reset_ms(dense):.1f} ms), its SUMO calls alone {calls:.0f} steps/s "
        f"(the env's time {one / calls:.0%} SUMO's); 2 workers: hdsumo SumoVecEnv {two:.0f} "
        f"steps/s = {two / one:.2f}x, SB3 SubprocVecEnv {sub:.0f} steps/s = {sub / one:.2f}x"
    )
    over = vec_env_overhead_us()
    print(
        f"  SumoVecEnv's own cost, with environments that step in a fixed 0.8 ms: {over[1]:.0f} µs a step "
        f"(1 env), {over[2]:.0f} µs (2 envs, lockstep)"
    )
    print("  rounds: " + "; ".join(f"{k} " + ", ".join(f"{v:.0f}" for v in vals) for k, vals in runs.items()))
    for label, key, base in (("SumoVecEnv / 1 process", "sumo", "one"),
                             ("2 free-running processes / 1 process", "free", "one"),
                             ("SumoVecEnv / 2 free-running processes", "sumo", "free")):  # fmt: skip
        ratios = np.array(runs[key]) / np.array(runs[base])
        print(f"  {label}, within each round: {', '.join(f'{r:.2f}' for r in ratios)}; "
              f"median {np.median(ratios):.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
