"""A training run's progress over wall time: means of its TensorBoard scalars in time windows.

    python benchmarks/run_progress.py runs/NAME [--minutes 0,2,5,10,15,20,25,30]

Prints one row per window (from the first logged scalar) with the last decision count in it and the mean
of each GAIL rollout / discriminator scalar: collisions and off-road exits per episode, episode length,
environment and discriminator returns, and the discriminator's accuracy on expert and policy pairs.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

TAGS = (
    "rollout/ep_collision",
    "rollout/ep_off_road",
    "rollout/ep_length",
    "rollout/ep_env_return",
    "rollout/ep_return",
    "disc/expert_accuracy",
    "disc/policy_accuracy",
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--minutes", default="0,2,5,10,15,20,25,30")
    args = parser.parse_args()
    events = sorted((args.run / "tb").glob("events.*"))
    if not events:
        raise SystemExit(f"{args.run}/tb: no TensorBoard events")
    acc = EventAccumulator(str(events[0]), size_guidance={"scalars": 0})
    acc.Reload()
    series = {}
    for tag in TAGS:
        if tag in acc.Tags()["scalars"]:
            ev = acc.Scalars(tag)
            series[tag] = tuple(np.array([getattr(e, k) for e in ev]) for k in ("wall_time", "value", "step"))
    if not series:
        raise SystemExit(f"{args.run}: none of {', '.join(TAGS)} logged")
    start = min(w[0] for w, _, _ in series.values())
    edges = [60.0 * float(m) for m in args.minutes.split(",")]
    print("minutes   decisions " + " ".join(t.split("/")[1][:13].rjust(13) for t in series))
    for a, b in zip(edges, edges[1:], strict=False):
        cells, steps = [], []
        for wall, value, step in series.values():
            m = (wall - start >= a) & (wall - start < b)
            cells.append(f"{value[m].mean():13.3f}" if m.any() else " " * 13)
            steps += step[m].tolist()
        label = f"{a / 60:.0f}-{b / 60:.0f}"
        print(f"{label:>7} {max(steps) if steps else '':>11} " + " ".join(cells))


if __name__ == "__main__":
    main()
