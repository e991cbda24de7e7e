"""CAT-K closed-loop supervised fine-tuning of BC on the discrete grid (``--algo catk-bc``).

CAT-K, "Closest Among Top-K" (Zhang et al., Closed-Loop Supervised Fine-Tuning of Tokenized Traffic Models,
CVPR 2025; RoaD, Rollouts as Demonstrations, 2025, is a close relative), needs only the logs: no reward, no
RL, no discriminator. Here:

1. **BC start**: ``bc_epochs`` of :mod:`hdsumo.agents.bc`'s cross-entropy on the expert pairs (discrete
   fitted grid), so that a protocol entry is self-contained.
2. **Rounds** (the budget, ``epochs``), each:

   a. *Closed-loop rollouts* of ``egos_per_round`` training egos in log-replayed traffic. At every
      decision the policy's ``top_k`` most likely grid cells are each held for ``horizon`` decisions (1 by
      default) with the environment's own point mass (:func:`hdsumo.datatypes.dynamics.integrate`, from
      :meth:`HighDEnv.ego_state <hdsumo.env.HighDEnv.ego_state>`); the cell whose predicted state is
      closest to the log's then (:meth:`~hdsumo.env.HighDEnv.log_state`; distance :func:`log_distance`)
      is executed (``rollout="top_k"``; ``"sample"`` executes a draw from the policy's softmax instead, as
      the stochastic evaluation drives). The observation's label is that cell (``label="executed"``, the
      default: the rollout as the demonstration, as in RoaD) or the cell of the whole grid nearest the log
      from the same state (``label="closest"``: CAT-K's target, the action that leads back towards the
      log). An ego's rollout stops when its log has no next decision (or it crashes or leaves the road).
   b. *Fine-tuning*: ``fine_tune_epochs`` passes over the round's (obs, cell) pairs; each step's loss is
      ``(1 - expert_weight) x CE(visited minibatch) + expert_weight x CE(expert minibatch of the same
      size)``, the expert pairs drawn at random, so that the policy keeps what it learnt from the log.

The saved policy is a :class:`~hdsumo.agents.bc.BCPolicy` network (its softmax is sampled when stochastic).
Checkpoints after every BC epoch and every round (tensors only); ``--resume`` continues bit for bit.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from hdsumo.agents.bc import BCPolicy, BCTrainer
from hdsumo.agents.common import MAX_EPOCHS, minibatches
from hdsumo.agents.offline import OfflineConfig
from hdsumo.common.checks import check_count, check_number
from hdsumo.datatypes.dynamics import integrate
from hdsumo.env.control import MAX_GRID_LEVELS
from hdsumo.env.envs import HighDEnv

MAX_TOP_K = MAX_GRID_LEVELS**2  # the largest grid's cells
MAX_EGOS_PER_ROUND = 100_000  # closed-loop episodes per round (default 32): hours of SUMO already
LABELS = ("executed", "closest")  # CATKConfig.label
ROLLOUTS = ("top_k", "sample")  # CATKConfig.rollout
MAX_HORIZON = 50  # decisions looked ahead (default 1): 10 s at 5 frames of 25 Hz, beyond any useful plan


@dataclass(frozen=True)
class CATKConfig(OfflineConfig):
    """:class:`~hdsumo.agents.offline.OfflineConfig`'s network and BC knobs, plus CAT-K's. Defaults train on
    the 15 built-in training recordings in a few minutes on two cores (docs/drivers.md)."""

    # the budget (hdsumo train --epochs, a protocol's [quick] epochs): CAT-K rounds (rollouts + fine-tuning)
    epochs: int = 6
    bc_epochs: int = 10  # BC start on the expert pairs, at lr (BC's default is 20; CAT-K then refines it)
    top_k: int = 5  # K: the policy's most likely cells among which the closest to the log is picked
    egos_per_round: int = 32  # closed-loop episodes per round, training egos drawn without replacement
    # passes over a round's visited pairs: a round holds a few thousand, a handful of minibatches; at 2 passes
    # and 3e-4 the closed-loop error of a tiny run barely moved in 6 rounds, at 5 and 1e-3 it fell by a third
    fine_tune_epochs: int = 5
    fine_tune_lr: float = 1e-3
    expert_weight: float = 0.3  # share of each fine-tuning step's loss on expert pairs, in [0, 1)
    position_weight: float = 1.0  # [1/m] weight of the (s, d) error [m] in the distance to the log
    speed_weight: float = 0.5  # [s/m] weight of the (v_lon, v_lat) error [m/s]: 0.5 s of drift counts
    # the label of a visited state: "executed", the picked cell (the rollout as the demonstration, as RoaD),
    # or "closest", the cell of the whole grid whose look-ahead is nearest the log (CAT-K's target: the
    # action that leads back towards the log, from where the rollout is)
    label: str = "executed"
    # decisions each candidate cell is held for in the look-ahead, compared with the log at the last one
    # (shorter near the log's end): at 1 (0.2 s) a cell moves the ego at most 8 cm, so the speed term picks;
    # over a few decisions the position error the rollout has gathered counts too
    horizon: int = 1
    # the executed cell: "top_k", the closest among the top K (CAT-K); or "sample", a draw from the policy's
    # softmax, as the stochastic evaluation drives (DAgger's on-policy states), labelled "closest"
    rollout: str = "top_k"

    def __post_init__(self) -> None:
        super().__post_init__()
        for name, low, high in (
            ("bc_epochs", 0, MAX_EPOCHS), ("top_k", 1, MAX_TOP_K),
            ("egos_per_round", 1, MAX_EGOS_PER_ROUND), ("fine_tune_epochs", 1, MAX_EPOCHS),
            ("horizon", 1, MAX_HORIZON),
        ):  # fmt: skip
            object.__setattr__(self, name, check_count(name, getattr(self, name), low, high))
        if not check_number("fine_tune_lr", self.fine_tune_lr) > 0:
            raise ValueError(f"fine_tune_lr must be positive, got {self.fine_tune_lr!r}")
        if not check_number("expert_weight", self.expert_weight, 0.0, 1.0) < 1.0:
            raise ValueError(
                f"expert_weight must be below 1 (1 leaves no closed-loop loss), got {self.expert_weight!r}"
            )
        if self.label not in LABELS:
            raise ValueError(f"label must be one of {', '.join(LABELS)}, got {self.label!r}")
        if self.rollout not in ROLLOUTS:
            raise ValueError(f"rollout must be one of {', '.join(ROLLOUTS)}, got {self.rollout!r}")
        if self.rollout == "sample" and self.label != "closest":
            raise ValueError(
                'rollout "sample" needs label "closest" ("executed" would teach the policy its own draws)'
            )
        check_number("position_weight", self.position_weight, 0.0)
        check_number("speed_weight", self.speed_weight, 0.0)
        if self.position_weight == 0 and self.speed_weight == 0:
            raise ValueError("position_weight and speed_weight are both 0: the distance to the log is then 0")


# ---------------------------------------------------------------------------------------- the pick


def lookahead(state: np.ndarray, accs: np.ndarray, dt: float, frames: int) -> np.ndarray:
    """Road-frame states (K, 4) s, d [m], v_lon, v_lat [m/s] after holding each of ``accs`` (K, 2)
    (a_lon, a_lat) [m/s^2] for ``frames`` frames of ``dt`` [s] from ``state`` (4,): the environment's own
    step (:func:`~hdsumo.datatypes.dynamics.integrate`, frame by frame, the same floats)."""
    out = np.empty((len(accs), 4))
    for j, (a_lon, a_lat) in enumerate(np.asarray(accs, dtype=np.float64).tolist()):
        s, d, v_lon, v_lat = np.asarray(state, dtype=np.float64).tolist()
        for _ in range(frames):
            s, d, v_lon, v_lat = integrate(s, d, v_lon, v_lat, a_lon, a_lat, dt)
        out[j] = s, d, v_lon, v_lat
    return out


def log_distance(predicted: np.ndarray, target: np.ndarray, position_weight: float, speed_weight: float):
    """Distance (K,) of predicted states (K, 4) s, d, v_lon, v_lat to the log's (4,):
    ``position_weight x |(ds, dd)| [m] + speed_weight x |(dv_lon, dv_lat)| [m/s]``."""
    err = np.asarray(predicted, dtype=np.float64) - np.asarray(target, dtype=np.float64)
    return position_weight * np.hypot(err[:, 0], err[:, 1]) + speed_weight * np.hypot(err[:, 2], err[:, 3])


def closest_among_top_k(
    probs: np.ndarray,
    k: int,
    predict: Callable[[np.ndarray], np.ndarray],
    target: np.ndarray,
    position_weight: float = CATKConfig.position_weight,
    speed_weight: float = CATKConfig.speed_weight,
) -> int:
    """CAT-K's pick: among the ``k`` cells of highest probability ``probs`` (N,) (ties: the lower index),
    the one whose predicted state ``predict(cells)`` (K,) -> (K, 4) is nearest ``target`` (4,)
    (:func:`log_distance`; ties: the more likely). Returns a grid index."""
    top = np.argsort(-np.asarray(probs), kind="stable")[: min(int(k), len(probs))]
    dist = log_distance(predict(top), target, position_weight, speed_weight)
    return int(top[int(np.argmin(dist))])


def pick(
    probs: np.ndarray,
    predict: Callable[[np.ndarray], np.ndarray],
    target: np.ndarray,
    config: CATKConfig,
    rng: np.random.Generator | None = None,
) -> tuple[int, int]:
    """One decision of a CAT-K rollout: (the cell to execute, the visited state's label). The cell is
    :func:`closest_among_top_k` with ``config.top_k`` (``rollout="top_k"``) or a draw from ``probs`` with
    ``rng`` (``"sample"``); the label is that cell (``label="executed"``) or the whole grid's closest from
    the same state (``"closest"``: K = N)."""
    weights = config.position_weight, config.speed_weight
    if config.label == "executed":
        cell = closest_among_top_k(probs, config.top_k, predict, target, *weights)
        return cell, cell
    ahead = predict(np.arange(len(probs)))  # every cell looked ahead once, then ranked twice

    def known(cells: np.ndarray) -> np.ndarray:
        return ahead[cells]

    if config.rollout == "sample":
        if rng is None:
            raise ValueError('rollout "sample" draws its cells: give pick() an rng')
        p = np.asarray(probs, dtype=np.float64)
        cell = int(rng.choice(len(p), p=p / p.sum()))
    else:
        cell = closest_among_top_k(probs, config.top_k, known, target, *weights)
    return cell, closest_among_top_k(probs, len(probs), known, target, *weights)


# ---------------------------------------------------------------------------------------- the driver


class CATKPolicy(BCPolicy):
    """BC's discrete network, fine-tuned in closed loop; acts as BC does (argmax, or a softmax draw)."""

    algo = "catk-bc"
    config_class = CATKConfig


class CATKTrainer(BCTrainer):
    """BC start on the expert pairs, then CAT-K rounds in log-replayed traffic (the module docstring).

    ``progress`` counts rounds; the BC start's epochs are counted apart (``bc_epochs_done``), both saved.
    """

    algo = "catk-bc"
    config_class = CATKConfig
    policy_class = CATKPolicy
    action_types = ("discrete",)  # the pick ranks grid cells by the policy's softmax
    budget_cost = None  # a round is closed-loop rollouts plus fine-tuning: not BC's epoch, not measured

    def __init__(self, config: CATKConfig, data, logger, seed: int = 0) -> None:
        super().__init__(config, data, logger, seed)
        n = data.action_spec.n_discrete
        if config.top_k > n:
            raise ValueError(f"top_k must be at most the grid's {n} cells, got {config.top_k}")
        self.grid = data.action_spec.grid().astype(np.float64)  # (N, 2) [m/s^2], what the env executes
        self.fine_tune_optimizer = torch.optim.Adam(
            self.policy.net.parameters(), lr=config.fine_tune_lr, weight_decay=config.weight_decay
        )
        self.bc_epochs_done = 0
        self.env: HighDEnv | None = None
        self._pool: list[tuple[str, int]] | None = None

    # ------------------------------------------------------------------ training

    def fit(self, checkpoint: Callable[[], None]) -> None:
        self._epoch_end = self._snapshot()
        while self.bc_epochs_done < self.config.bc_epochs:
            metrics = self.train_epoch()
            self.bc_epochs_done += 1
            self._epoch_end = self._snapshot()
            checkpoint()
            start = {f"bc_start/{k.split('/')[-1]}": v for k, v in metrics.items()}
            self.logger.log(self.bc_epochs_done, start)  # tags of their own: steps are BC epochs
        while self.progress < self.budget:
            t0 = time.perf_counter()
            obs, cells, metrics = self.collect()
            metrics |= self.fine_tune(obs, cells)
            metrics["time/round_s"] = time.perf_counter() - t0
            self.progress += 1
            self._epoch_end = self._snapshot()
            checkpoint()
            self.logger.log(self.progress, metrics)

    def egos(self) -> list[tuple[str, int]]:
        """Every (scenario, recorded id) an episode of the training scenarios may hand to the policy."""
        if self._pool is None:
            env = self.environment()
            self._pool = [(name, int(i)) for name in env.config.scenarios for i in env.eligible_egos(name)]
            if not self._pool:
                raise ValueError(f"no eligible ego in the training scenarios {list(env.config.scenarios)}")
        return self._pool

    def environment(self) -> HighDEnv:
        """The closed-loop environment: the training scenarios, their traffic replaying its log."""
        if self.env is None:
            self.env = HighDEnv(self.data.env_config.override(traffic="replay"))
        return self.env

    def collect(self) -> tuple[np.ndarray, np.ndarray, dict[str, float]]:
        """One round's rollouts: visited observations (M, 46) raw, their labels (M,) (grid cells), and metrics
        (``rollout/log_error_m``: mean road-frame (s, d) distance [m] to the log after each decision)."""
        pool = self.egos()
        chosen = self.rng.choice(len(pool), size=min(self.config.egos_per_round, len(pool)), replace=False)
        obs, cells, errors, ends = [], [], [], {"collision": 0, "off_road": 0}
        for i in chosen.tolist():
            o, c, e, end = self.drive(*pool[i])
            obs += o
            cells += c
            errors += e
            if end in ends:
                ends[end] += 1
        metrics = {
            "rollout/decisions": float(len(cells)),
            "rollout/log_error_m": float(np.mean(errors)) if errors else float("nan"),
            "rollout/collisions": float(ends["collision"]),
            "rollout/off_road": float(ends["off_road"]),
        }
        obs_a = np.asarray(obs, dtype=np.float32).reshape(-1, self.obs.shape[1])
        return obs_a, np.asarray(cells, dtype=np.int64), metrics

    @torch.no_grad()
    def probabilities(self, obs: np.ndarray) -> np.ndarray:
        """The policy's grid-cell probabilities (N,) for one raw observation (46,)."""
        x = self.policy.tensor(self.data.normaliser(obs[None].astype(np.float32)))
        return self.policy.net(x)[0].softmax(dim=0).cpu().numpy()

    def drive(self, recording: str, ego: int) -> tuple[list, list, list, str]:
        """One CAT-K episode: (observations, their labels (``config.label``), (s, d) errors [m] to the log
        after each decision, how it ended: "collision", "off_road", "end" or "log" (no next decision))."""
        c, env = self.config, self.environment()
        obs, info = env.reset(options={"recording": recording, "ego_id": ego})
        frames, dt = env.config.control.frames_per_action, env.frame_dt
        visited, cells, errors = [], [], []
        while True:
            target, held = self.log_target(env, int(info["frame"]), frames)
            if target is None:
                return visited, cells, errors, "log"
            state, probs = env.ego_state(), self.probabilities(obs)

            def ahead(top: np.ndarray, state: np.ndarray = state, held: int = held) -> np.ndarray:
                return lookahead(state, self.grid[top], dt, held)

            cell, label = pick(probs, ahead, target, c, self.rng)
            visited.append(obs)
            cells.append(label)
            obs, _, terminated, truncated, info = env.step(cell)
            logged = env.log_state(int(info["frame"]))
            if logged is not None:
                errors.append(float(np.hypot(*(env.ego_state()[:2] - logged[:2]))))
            if terminated or truncated:
                end = "collision" if info["collision"] else "off_road" if info["off_road"] else "end"
                return visited, cells, errors, end

    def log_target(self, env: HighDEnv, frame: int, frames: int) -> tuple[np.ndarray | None, int]:
        """The log's state ``config.horizon`` decisions after ``frame`` (fewer where the log ends sooner) and
        the frames to it; (None, 0) where the log has no next decision."""
        for h in range(self.config.horizon, 0, -1):
            logged = env.log_state(frame + h * frames)
            if logged is not None:
                return logged, h * frames
        return None, 0

    def fine_tune(self, obs: np.ndarray, cells: np.ndarray) -> dict[str, float]:
        """``fine_tune_epochs`` passes over the visited pairs, mixed with expert pairs (module docstring)."""
        c = self.config
        if not len(obs):
            return {}
        x, y = self.policy.tensor(self.data.normaliser(obs)), self.policy.tensor(cells)
        w, total, count = c.expert_weight, 0.0, 0
        self.policy.net.train()
        for _ in range(c.fine_tune_epochs):
            for idx in minibatches(len(x), int(c.batch_size), self.rng):
                e = self.rng.integers(len(self.obs), size=len(idx))
                loss = (1.0 - w) * F.cross_entropy(self.policy.net(x[idx]), y[idx])
                if w > 0:
                    loss = loss + w * F.cross_entropy(self.policy.net(self.obs[e]), self.target[e])
                self.step(self.fine_tune_optimizer, loss, self.policy.net.parameters())
                total, count = total + loss.item() * len(idx), count + len(idx)
        self.policy.net.eval()
        return {"train/fine_tune_loss": total / count}

    # ------------------------------------------------------------------ checkpoints

    def optimizers(self) -> dict[str, torch.optim.Optimizer]:
        return {"policy": self.optimizer, "fine_tune": self.fine_tune_optimizer}

    def state_dict(self) -> dict[str, Any]:
        return super().state_dict() | {"bc_epochs_done": self.bc_epochs_done}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        self.bc_epochs_done = int(state["bc_epochs_done"])

    def close(self) -> None:
        if self.env is not None:
            self.env.close()
            self.env = None
