"""Why generator version 4 made the study's runs and evaluation slower than version 1 (issue 25).

Measures, with the CURRENT code, the same quantities on two sets of built-in recordings (version 3, whose
tracks are byte-identical to version 1's, and version 4), interleaved v3, v4, v3, v4 so that a shared
machine's drift falls on both alike:

  data     rows, vehicles, vehicles per frame, car track lengths (decisions per episode), vehicles within
           the replay's window around a car ego (what SUMO holds per frame:
           hdsumo.env.core.EnvCore._follow_egos)
  pairs    expert pairs of the training (1-15) and validation (31-32) recordings, and their build time
  train    seconds per epoch of BC and GAN at threads=1 (CPU time and wall), on each version's own pairs
  closed   closed-loop episodes of one policy (the same for both versions) on test recordings 16-..:
           decisions per episode, seconds per decision and per SUMO frame, vehicles SUMO holds per frame;
           and the training's 10 validation episodes (agents.validation.closed_loop) on 31-32

Run it with the current code's interpreter, e.g.

  .venv/bin/python benchmarks/bench_generator_versions.py data pairs train closed \
      --v3-nets /tmp/v3nets --v3-csv /tmp/v3cache/highd-synth-v3-300s/data \
      --v4-nets sumo_nets --v4-csv ~/.cache/hdsumo/highd-synth-v4-300s/data --policy RUN_FOLDER

The v3 CSVs come from the code before generator version 4 (git worktree at 47f1755~1):
  HDSUMO_CACHE_DIR=/tmp/v3cache <that worktree>/.venv/bin/python -c \
      "from hdsumo.builtin import builtin_data_dir; builtin_data_dir(range(1, 33))"
and are converted here by the current converter (ensure_scenarios with highd_dir=...).
Wall-clock figures on a shared 2-core machine are noisy; CPU seconds (time.process_time) are printed
beside them, and the threads=1 training keeps torch's own threads out of the contention.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

TRAIN, VAL = tuple(range(1, 16)), (31, 32)


def versions(args) -> dict[str, tuple[str, str]]:
    return {"v3": (args.v3_nets, args.v3_csv), "v4": (args.v4_nets, os.path.expanduser(args.v4_csv))}


def scenarios(ids, nets, csv):
    from hdsumo.data.builtin import ensure_scenarios

    return ensure_scenarios(list(ids), csv, nets)


# ------------------------------------------------------------------------------------------- data


def window_counts(sc, reach: float) -> np.ndarray:
    """For every car row: the other rows of its frame and carriageway whose road-frame s lies within
    ``reach`` of its own (the replay's window around an ego at that row: what SUMO holds)."""
    traj = sc.trajectories
    s = sc.road_log.s
    key = traj["frame"].to_numpy().astype(np.float64) * 2 + traj["direction"].to_numpy()
    val = key * 1e4 + s  # s spans < 1 km: frames and directions stay apart
    order = np.sort(val)
    car = traj["class"].astype(str).to_numpy() == "Car"
    v = val[car]
    return np.searchsorted(order, v + reach, "right") - np.searchsorted(order, v - reach, "left") - 1


def cmd_data(args) -> None:
    from hdsumo.env.observation import ObservationConfig

    print("\n== data: per recording (mean over the recordings listed) ==")
    sensing = ObservationConfig().sensing_range
    rows = {}
    for name, (nets, csv) in versions(args).items():
        for group, ids in (("train 1-15", TRAIN), ("test", args.test), ("val 31-32", VAL)):
            scs = scenarios(ids, nets, csv)
            r = []
            for sc in scs:
                traj = sc.trajectories
                reach = sensing + float(traj["length"].max()) + 1.0  # EnvCore._follow_egos' window
                cars = traj[traj["class"].astype(str) == "Car"]
                per_car = cars.groupby("id")["frame"].agg(lambda f: f.max() - f.min())
                r.append(
                    (
                        len(traj),
                        traj["id"].nunique(),
                        cars["id"].nunique(),
                        len(traj) / sc.num_frames,
                        per_car.mean() / K,
                        window_counts(sc, reach).mean(),
                    )
                )
            rows[(name, group)] = np.mean(r, axis=0)
    head = "rows/rec", "vehicles/rec", "cars/rec", "veh/frame", "decisions/car", "in window/car row"
    print(f"{'':18s}" + "".join(f"{h:>18s}" for h in head))
    for group in ("train 1-15", "test", "val 31-32"):
        for name in ("v3", "v4"):
            print(f"{name + ' ' + group:18s}" + "".join(f"{x:18.1f}" for x in rows[(name, group)]))
        ratio = rows[("v4", group)] / rows[("v3", group)]
        print(f"{'ratio ' + group:18s}" + "".join(f"{x:18.3f}" for x in ratio))


# ------------------------------------------------------------------------------------------ pairs


def expert(nets, csv, ids):
    from hdsumo.data.dataset import load_expert_data

    return load_expert_data(list(ids), csv, nets, K, ("Car",))


def cmd_pairs(args) -> None:
    print("\n== pairs: expert pairs of cars (load_expert_data, 1 worker) ==")
    for name, (nets, csv) in versions(args).items():
        t0, c0 = time.perf_counter(), time.process_time()
        train = expert(nets, csv, TRAIN)
        t1 = time.perf_counter()
        val = expert(nets, csv, VAL)
        print(
            f"{name}: train {len(train):,} pairs ({t1 - t0:.1f} s wall, {time.process_time() - c0:.1f} s CPU "
            f"both), val {len(val):,}; first-frame share {train.episode_starts.mean():.4f}"
        )


# ------------------------------------------------------------------------------------------ train


def cmd_train(args) -> None:
    import torch

    from hdsumo.agents.train import TrainConfig, run_training

    print(f"\n== train: seconds per epoch at threads=1, {args.reps} interleaved repetitions ==")
    data = {name: (expert(n, c, TRAIN), expert(n, c, VAL)) for name, (n, c) in versions(args).items()}
    res: dict[tuple[str, str], list[tuple[float, float]]] = {}
    for rep in range(args.reps):
        for algo, epochs in (("bc", args.bc_epochs), ("gan", args.gan_epochs)):
            for name, (nets, csv) in versions(args).items():
                cfg = TrainConfig(
                    algo=algo, train_recordings=TRAIN, val_recordings=VAL, highd_dir=csv, scenario_root=nets,
                    action_type="discrete", val_episodes=0, threads=1, seed=rep,
                )  # fmt: skip
                with tempfile.TemporaryDirectory() as out:
                    c0 = time.process_time()
                    s = run_training(cfg, {"epochs": epochs}, Path(out) / "run", status=lambda m: None,
                                     expert=data[name])  # fmt: skip
                    cpu = time.process_time() - c0
                res.setdefault((algo, name), []).append((s["train_seconds"] / epochs, cpu / epochs))
                print(f"  rep {rep} {algo} {name}: {s['train_seconds'] / epochs:.2f} s/epoch wall, "
                      f"{cpu / epochs:.2f} CPU s/epoch (incl. offline validation), torch threads "
                      f"{torch.get_num_threads()}", flush=True)  # fmt: skip
    for algo in ("bc", "gan"):
        w3, c3 = np.median(res[(algo, "v3")], axis=0)
        w4, c4 = np.median(res[(algo, "v4")], axis=0)
        print(f"{algo}: v3 {w3:.2f} s/epoch ({c3:.2f} CPU), v4 {w4:.2f} ({c4:.2f} CPU), "
              f"ratio wall {w4 / w3:.3f}, CPU {c4 / c3:.3f}; pairs ratio "
              f"{len(data['v4'][0]) / len(data['v3'][0]):.3f}")  # fmt: skip


# ----------------------------------------------------------------------------------------- closed


class Probe:
    """Counts, around Replay.step (the one per-frame SUMO advance), frames, seconds and vehicles held."""

    def __init__(self) -> None:
        from hdsumo.sim.replay import Replay

        self.frames, self.held, self.seconds = 0, 0, 0.0
        original = Replay.step
        probe = self

        def step(replay) -> None:
            t0 = time.perf_counter()
            original(replay)
            probe.seconds += time.perf_counter() - t0
            probe.frames += 1
            probe.held += len(replay.last_rows)

        Replay.step = step

    def reset(self) -> None:
        self.frames, self.held, self.seconds = 0, 0, 0.0


def load_policy_for_closed(args):
    from hdsumo.agents.common import load_policy

    return load_policy(args.policy)


def cmd_closed(args) -> None:
    from hdsumo.agents.validation import closed_loop
    from hdsumo.env.config import EnvConfig
    from hdsumo.env.envs import HighDEnv
    from hdsumo.env.rollout import rollout
    from hdsumo.eval.plan import select_egos, stable_seed

    policy = load_policy_for_closed(args)
    probe = Probe()
    print(f"\n== closed: policy {args.policy}, {args.egos} egos on each of test recordings {args.test} ==")
    egos: dict[str, dict[str, list[int]]] = {"v3": {}, "v4": {}}
    lengths: dict[str, list[float]] = {"v3": [], "v4": []}
    acc: dict[str, dict[str, float]] = {}
    for rid in args.test:  # interleaved: one recording of v3, the same of v4, ...
        rec = f"track_{rid:02d}"
        for name, (nets, csv) in versions(args).items():
            scenarios([rid], nets, csv)
            # one simulation per process (libsumo): each environment is closed before the next opens
            env = HighDEnv(scenario_root=nets, **policy.env_kwargs)
            # the study's 57 egos of this recording (eval seed 0), of which the first args.egos are driven
            egos[name][rec] = ids = select_egos(env.eligible_egos(rec), 57, 0, rec)
            loaded = env._core.scenarios.scenario(rec)
            lengths[name] += [(loaded.last_frame[e] - loaded.first_frame[e]) / K for e in ids]
            a = acc.setdefault(
                name, dict(ep=0, steps=0, wall=0.0, cpu=0.0, frames=0, held=0, sumo=0.0, coll=0)
            )
            for ego in ids[: args.egos]:
                probe.reset()
                t0, c0 = time.perf_counter(), time.process_time()
                trace, events = rollout(env, policy, stable_seed(0, "x", rec, ego), rec, ego)
                a["wall"] += time.perf_counter() - t0
                a["cpu"] += time.process_time() - c0
                a["ep"] += 1
                a["steps"] += events["steps"]
                a["frames"] += probe.frames
                a["held"] += probe.held
                a["sumo"] += probe.seconds
                a["coll"] += bool(trace.collision_with)
            assert not env.runs_in_worker
            env.close()
    head = ("episodes", "decisions/ep", "ms/decision", "CPU ms/dec", "frames/ep", "SUMO-held/frame",
            "ms/frame in step", "collisions", "s/episode")  # fmt: skip
    print(f"{'':6s}" + "".join(f"{h:>17s}" for h in head))
    vals = {}
    for name, a in acc.items():
        vals[name] = np.array([
            a["ep"], a["steps"] / a["ep"], 1e3 * a["wall"] / a["steps"], 1e3 * a["cpu"] / a["steps"],
            a["frames"] / a["ep"], a["held"] / max(a["frames"], 1), 1e3 * a["sumo"] / max(a["frames"], 1),
            a["coll"], a["wall"] / a["ep"],
        ])  # fmt: skip
        print(f"{name:6s}" + "".join(f"{x:17.2f}" for x in vals[name]))
    with np.errstate(invalid="ignore", divide="ignore"):  # no collisions on either: nan
        print(f"{'ratio':6s}" + "".join(f"{x:17.3f}" for x in vals["v4"] / vals["v3"]))

    # the recorded lengths of all 57 study egos per test recording (Human's episodes; the policies' unless
    # they collide): decisions per episode without running SUMO
    for name in ("v3", "v4"):
        print(f"{name}: the 57 study egos of {len(egos[name])} test recordings: {np.mean(lengths[name]):.1f} "
              f"recorded decisions per ego (all {len(lengths[name])})")  # fmt: skip

    print("\n== closed: the training's validation, closed_loop(policy, 31-32, 10 episodes, seed 0) ==")
    for rep in range(args.reps):
        for name, (nets, csv) in versions(args).items():
            scenarios(VAL, nets, csv)
            cfg = EnvConfig(scenarios=tuple(f"track_{r:02d}" for r in VAL), scenario_root=nets,
                            control=policy.action_spec)  # fmt: skip
            probe.reset()
            t0, c0 = time.perf_counter(), time.process_time()
            r = closed_loop(policy, cfg, 10, 0)
            w, c = time.perf_counter() - t0, time.process_time() - c0
            print(f"  rep {rep} {name}: {w:.1f} s wall ({c:.1f} CPU), {r['mean_steps']:.1f} decisions/ep, "
                  f"{probe.held / max(probe.frames, 1):.1f} SUMO-held/frame, collisions "
                  f"{r['collision_rate']:.2f}", flush=True)  # fmt: skip


K = 5  # frames per decision (the study's)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("what", nargs="+", choices=("data", "pairs", "train", "closed"))
    p.add_argument("--v3-nets", default="/tmp/v3nets")
    p.add_argument("--v3-csv", default="/tmp/v3cache/highd-synth-v3-300s/data")
    p.add_argument("--v4-nets", default="sumo_nets")
    p.add_argument("--v4-csv", default="~/.cache/hdsumo/highd-synth-v4-300s/data")
    p.add_argument("--test", type=int, nargs="+", default=[16, 17, 18, 19, 20])
    p.add_argument("--egos", type=int, default=4, help="closed: egos driven per test recording")
    p.add_argument("--policy", required=False, help="closed: a trained run folder (e.g. a study's BC-s0)")
    p.add_argument("--reps", type=int, default=2)
    p.add_argument("--bc-epochs", type=int, default=1)
    p.add_argument("--gan-epochs", type=int, default=1)
    args = p.parse_args()
    if "closed" in args.what and not args.policy:
        p.error("closed needs --policy: a trained run folder")
    for what in args.what:
        {"data": cmd_data, "pairs": cmd_pairs, "train": cmd_train, "closed": cmd_closed}[what](args)


if __name__ == "__main__":
    main()
