"""Rendering speed: the environments' top-down picture and `hdsumo replay --video`'s.

    python benchmarks/bench_render.py [--duration S] [--frames N]

Prints frames per second of ``env.render()`` (rgb_array) on a dense recording, during an episode driven by
a random policy (target: >= 100 frames/s), the environment's steps per second with and without a picture
per step, and frames per second of the whole-stretch picture of ``hdsumo replay --video`` (drawing only).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from benchdata import full_size_scenario
from hdsumo.env import HighDEnv
from hdsumo.sim.render import StretchView


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=120.0, help="length of the dense recording [s]")
    ap.add_argument("--frames", type=int, default=500, help="pictures per measurement")
    args = ap.parse_args()
    sc = full_size_scenario(dense=True, duration=args.duration)
    rng = np.random.default_rng(0)
    for render_mode in (None, "rgb_array"):
        env = HighDEnv(scenarios=(str(sc.folder),), render_mode=render_mode)
        env.reset(seed=0)
        steps, render_s, t0 = 0, 0.0, time.perf_counter()
        while steps < args.frames:
            _, _, term, trunc, _ = env.step(rng.uniform(-0.3, 0.3, 2).astype(np.float32))
            if render_mode:
                t = time.perf_counter()
                frame = env.render()
                render_s += time.perf_counter() - t
            steps += 1
            if term or trunc:
                env.reset()
        wall = time.perf_counter() - t0
        if render_mode:
            print(
                f"env.render() rgb_array {frame.shape[1]}x{frame.shape[0]}: {steps / render_s:.0f} frames/s"
            )
        print(f"env steps/s, render_mode={render_mode}: {steps / wall:.0f}")
        env.close()
    view = StretchView(sc)
    traj = sc.trajectories
    frames = traj["frame"].unique()[: args.frames]
    cols = ("id", "x", "y", "angle", "length", "width")
    groups = [[g[c].to_numpy() for c in cols] for g in (traj.iloc[sc.frame_slice(int(f))] for f in frames)]
    t = time.perf_counter()
    for f, g in zip(frames, groups, strict=True):
        img = view.frame(int(f), *g)
    fps = len(frames) / (time.perf_counter() - t)
    n = max(len(g[0]) for g in groups)
    print(f"replay --video picture {img.shape[1]}x{img.shape[0]}, up to {n} vehicles: {fps:.0f} frames/s")


if __name__ == "__main__":
    main()
