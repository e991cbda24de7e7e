"""GAIL (Ho & Ermon 2016) on Stable-Baselines3 PPO in the hdsumo environment, written on SB3 directly.

A discriminator D(s, a) (logit; sigmoid = probability that the pair is the expert's) is trained against
the expert pairs; PPO maximises the reward ``-log(1 - D(s, a)) = softplus(logit)``. Each PPO iteration:

1. ``n_envs`` environments (one libsumo per worker process; one env runs in this process) drive
   ``n_steps`` decisions each; :class:`DiscriminatorReward` replaces the env reward with D's, computed with
   the discriminator of the previous iteration. D's rewards are computed at the rollout's end, one call
   per block of up to :data:`REWARD_BLOCK` pairs (:meth:`GAILTrainer.complete_rollout`); the policy's
   rollout steps run in numpy (:class:`NumpyRollout`): together a third of the time outside the
   environments (benchmarks/README.md), the numbers of another seed (docs/results.md).
2. D takes ``disc_updates`` minibatch steps: expert pairs labelled 1, the rollout's pairs labelled 0.
3. PPO updates the policy on the rollout.

Collisions and leaving the road are *terminations* in :class:`~hdsumo.env.HighDEnv`; SB3 bootstraps only
truncations (``TimeLimit.truncated``), so the positive GAIL reward makes crashing cost the rest of the
episode. Optionally the policy is first warm-started by behaviour cloning (maximum likelihood of the
expert actions under PPO's action distribution).

D sees (normalised observation, action) with actions as accelerations standardised by the expert's
statistics. Action variants: both, natively (PPO's Gaussian for continuous, categorical for discrete).

:class:`GAILTrainer` exposes hooks that :mod:`hdsumo.agents.air_gail` overrides: :meth:`~GAILTrainer.reward`,
:meth:`~GAILTrainer.observe_transitions` and :meth:`~GAILTrainer.negatives`.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
import platform
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from gymnasium import spaces
from stable_baselines3 import PPO
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.distributions import CategoricalDistribution, DiagGaussianDistribution
from stable_baselines3.common.logger import Logger, TensorBoardOutputFormat
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import FlattenExtractor, MlpExtractor
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from torch import nn
from torch.distributions import Distribution

from hdsumo.agents.common import MAX_BATCH_SIZE, MAX_EPOCHS, WEIGHTS_FILE, TorchPolicy
from hdsumo.agents.nets import ACTIVATIONS, check_hidden, load_torch, mlp, save_torch
from hdsumo.agents.train import Trainer
from hdsumo.common.checks import check_count, check_number
from hdsumo.common.paths import cache_root
from hdsumo.env.envs import EnvConfig, HighDEnv
from hdsumo.env.vec_env import SumoVecEnv

LEGACY_PPO_FILE = "ppo.zip"  # what older versions saved PPO in; refused on --resume

# Bounds of GAIL's budgets (besides the network sizes of agents.nets and the batch sizes of agents.common),
# checked before any SUMO starts
MAX_TIMESTEPS = 100_000_000  # decisions: 300x the default, about two days at the measured step rate
MAX_ENVS = 256  # environments, one SUMO process each: far more than the cores of any one machine
MAX_N_STEPS = 65_536  # decisions per env per iteration: PPO's buffer holds n_envs x n_steps observations
REWARD_BLOCK = 4096  # pairs per discriminator call of a rollout's rewards: (4096, hidden) temporaries
MAX_DISC_UPDATES = 10_000  # discriminator steps per PPO iteration (default 10)

TIMED = ("setup", "bc_warmstart", "env", "reward", "policy", "ppo_update", "disc_update", "checkpoint")
"""Where :attr:`GAILTrainer.seconds` puts a run's wall time: building the expert pairs, the environments and
PPO; the BC warm start; inside the environments' ``reset``/``step``; the wrapper's normalisation and reward
per step; the rest of the rollouts (policy inference, SB3's buffer); PPO's update (and its logs); the
discriminator's update; checkpoints."""


@dataclass(frozen=True)
class GAILConfig:
    timesteps: int = 300_000  # environment decisions (0.2 s each), all workers together
    # environments (the first in this process, see hdsumo.env.vec_env.SumoVecEnv); why 2: benchmarks/README.md
    n_envs: int = 2
    hidden: tuple[int, ...] = (128, 128)  # PPO actor and critic
    activation: str = "tanh"
    n_steps: int = 512  # decisions per worker per PPO iteration
    batch_size: int = 256
    n_epochs: int = 5
    learning_rate: float = 3e-4
    gamma: float = 0.99  # per decision (0.2 s): a horizon of about 20 s
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.0
    log_std_init: float = -1.0  # continuous: initial exploration std exp(-1) = 0.37 action units
    disc_hidden: tuple[int, ...] = (128, 128)
    disc_lr: float = 3e-4
    disc_updates: int = 10  # discriminator minibatch steps per PPO iteration
    disc_batch_size: int = 512
    # behaviour-cloning warm start (0: none); 10, not 2: PPO starts with a std nearer the expert's spread, so
    # D wins later and the held-out error stays lower (benchmarks/README.md, "GAIL: what it learns")
    bc_epochs: int = 10
    bc_lr: float = 1e-3
    bc_batch_size: int = 512
    checkpoint_seconds: float = 60.0  # [s] between checkpoints (also at the end and on Ctrl-C)

    def __post_init__(self) -> None:
        for name in ("hidden", "disc_hidden"):
            object.__setattr__(self, name, check_hidden(name, getattr(self, name)))
        if self.activation not in ACTIVATIONS:
            raise ValueError(f"activation must be one of {sorted(ACTIVATIONS)}, got {self.activation!r}")
        for name, low, high in (
            ("timesteps", 0, MAX_TIMESTEPS), ("n_envs", 1, MAX_ENVS), ("n_steps", 2, MAX_N_STEPS),
            ("batch_size", 2, MAX_BATCH_SIZE), ("n_epochs", 1, MAX_EPOCHS),
            ("disc_updates", 0, MAX_DISC_UPDATES), ("disc_batch_size", 1, MAX_BATCH_SIZE),
            ("bc_epochs", 0, MAX_EPOCHS), ("bc_batch_size", 1, MAX_BATCH_SIZE),
        ):  # fmt: skip
            object.__setattr__(self, name, check_count(name, getattr(self, name), low, high))
        check_number("log_std_init", self.log_std_init, -20.0, 5.0)  # std from 2e-9 to 148 action units
        if not self.checkpoint_seconds > 0:
            raise ValueError(f"checkpoint_seconds must be positive, got {self.checkpoint_seconds!r}")


def ppo_policy_kwargs(config: dict[str, Any]) -> dict[str, Any]:
    """The ActorCriticPolicy architecture, the same for PPO and for reloading the saved policy."""
    return {
        "net_arch": {"pi": list(config["hidden"]), "vf": list(config["hidden"])},
        "activation_fn": ACTIVATIONS[config["activation"]],
        "log_std_init": config["log_std_init"],
    }


WARM_START_FOLDER = "gail-warm-starts"  # under hdsumo's cache root
MAX_WARM_STARTS = 32  # kept in the cache, the most recently used first (about 0.2 MB each at the defaults)
MAX_WARM_START_BYTES = 16 << 20  # a larger warm start (networks near their size bounds) is not cached


def warm_start_dir() -> Path | None:
    """Where the GAIL family's behaviour-cloning warm starts are cached; None where hdsumo's cache folder
    cannot be named (no home folder): then every run computes its own."""
    try:
        return cache_root() / WARM_START_FOLDER
    except RuntimeError:  # Path.home() without HOME or a passwd entry
        return None


def _machine() -> list[str]:
    """What picks the kernels beyond torch's version: the CPU model and BLAS build, and on CUDA the device
    and the precision settings."""
    cpu = platform.processor()
    with contextlib.suppress(OSError), open("/proc/cpuinfo") as info:  # Linux; elsewhere platform's name
        cpu = next((line.split(":", 1)[1].strip() for line in info if line.startswith("model name")), cpu)
    out = [platform.machine(), cpu, torch.__config__.show(), torch.get_float32_matmul_precision()]
    out.append(str(torch.are_deterministic_algorithms_enabled()))
    if torch.cuda.is_available():
        out += [
            str(torch.version.cuda),
            torch.cuda.get_device_name(),
            str(torch.cuda.get_device_capability()),
        ]
        out += [str(torch.backends.cuda.matmul.allow_tf32), str(torch.backends.cudnn.allow_tf32)]
    return out


def warm_start_key(
    trainer: GAILTrainer,
    policy: nn.Module,
    obs: torch.Tensor,
    act: torch.Tensor,
    policy_config: dict[str, Any],
) -> str:
    """sha256 of everything a warm start's outcome depends on: the code that computes it (this module, the
    trainer's and the policy's classes), the versions of the libraries it runs on, torch's threads, CPU
    kernels and machine (:func:`_machine`), the warm start's settings and the policy's architecture, the
    policy's initial weights, the expert pairs (normalised observations, executed actions) and the
    trainer's generator state."""
    import stable_baselines3

    import hdsumo

    c = trainer.config
    clone = type(trainer)._clone
    digest = hashlib.sha256(Path(__file__).read_bytes())
    context = {
        "code": [clone.__module__, clone.__qualname__, type(policy).__module__, type(policy).__qualname__],
        "versions": [hdsumo.__version__, torch.__version__, stable_baselines3.__version__, np.__version__],
        "torch": [torch.get_num_threads(), torch.backends.cpu.get_cpu_capability(), str(obs.device)],
        "machine": _machine(),
        "settings": [c.bc_epochs, c.bc_lr, c.bc_batch_size],
        # the action type and grid reach the key through the executed actions and the action net's shape
        "policy": {k: policy_config.get(k) for k in ("hidden", "activation", "log_std_init")},
        "rng": trainer.rng.bit_generator.state,
    }
    digest.update(json.dumps(context, sort_keys=True, default=str).encode())
    for name, tensor in [*policy.state_dict().items(), ("obs", obs), ("act", act)]:
        t = tensor.detach().cpu().contiguous()
        digest.update(f"{name}:{t.dtype}:{tuple(t.shape)}".encode())
        digest.update(t.numpy())  # its buffer, not a copy
    return digest.hexdigest()


def _cached_entries(folder: Path) -> list[Path]:
    """The folder's cache entries, the most recently used first (not the temporaries of writes under way,
    whose names start with a dot)."""
    entries = []
    for path in folder.glob("[!.]*.pt"):
        with contextlib.suppress(OSError):
            entries.append((path.stat().st_mtime, path))
    return [path for _, path in sorted(entries, reverse=True)]


def _store_warm_start(path: Path, policy: nn.Module, rng: np.random.Generator, losses: list[float]) -> None:
    """Cache a warm start (tensors, the generator state, the losses) and keep the MAX_WARM_STARTS most
    recently used. A cache that cannot be written only costs the next run the warm start."""
    weights = {k: v.detach().cpu().clone() for k, v in policy.state_dict().items()}
    if _nbytes(weights) > MAX_WARM_START_BYTES:
        return
    with contextlib.suppress(OSError):
        path.parent.mkdir(parents=True, exist_ok=True)
        save_torch({"weights": weights, "rng": rng.bit_generator.state, "nll": losses}, path)
        for old in _cached_entries(path.parent)[MAX_WARM_STARTS:]:
            with contextlib.suppress(OSError):
                old.unlink()


def _nbytes(tensors: dict[str, torch.Tensor]) -> int:
    """The bytes of a state dict's tensors."""
    return sum(t.numel() * t.element_size() for t in tensors.values())


def _fits(saved: object, current: torch.Tensor) -> bool:
    """Whether a loaded tensor can replace ``current`` as it is: dense, on the CPU, finite, same shape and
    dtype (load_state_dict would otherwise fail part-way, after copying the layers before it)."""
    return (
        isinstance(saved, torch.Tensor)
        and saved.layout is torch.strided
        and saved.device.type == "cpu"
        and saved.shape == current.shape
        and saved.dtype == current.dtype
        and bool(torch.isfinite(saved).all())
    )


class GAILPolicy(TorchPolicy):
    """PPO's actor-critic; acting uses the actor (deterministic: the Gaussian mean or the argmax)."""

    algo = "gail"
    config_class = GAILConfig

    def build_net(self) -> nn.Module:
        obs_space = spaces.Box(-np.inf, np.inf, shape=(self.config["obs_dim"],), dtype=np.float32)
        act_space = self.action_spec.action_space()
        return RolloutPolicy(obs_space, act_space, lambda _: 0.0, **ppo_policy_kwargs(self.config))

    @torch.no_grad()
    def _act(self, obs: np.ndarray, deterministic: bool) -> np.ndarray:
        # SB3's predict() would sample with torch's global generator, which seed() does not reach (a sampled
        # evaluation did not repeat), and switch the network to eval mode at every call (a walk over its 16
        # modules: about 0.1 ms, a tenth of an evaluation decision). Its network has no dropout or batch
        # norm, so the mode changes no output: it is switched only when it is not eval.
        net = self.net
        if net.training:
            net.set_training_mode(False)
        discrete = self.action_spec.action_type == "discrete"
        x = self.tensor(obs)
        if isinstance(net, RolloutPolicy) and net.plain_actor:
            # SB3's distribution's numbers from the same kernels (RolloutPolicy.actor), without its layers
            out = net.actor(x)
            # the parameters torch.distributions' argument checks refuse on SB3's path: NaN normalised
            # logits (NaN, +inf or all -inf ones), a NaN mean, a scale not positive (NaN, or exp underflowing)
            if discrete:  # Categorical(logits=out): normalised logits, then their softmax
                logits = _normalised(out)
                _refuse_if(logits.isnan().any(), "logits", logits)
                probs = F.softmax(logits, dim=-1)
                actions = torch.argmax(probs, dim=1).cpu() if deterministic else self.draw(probs)
            else:  # DiagGaussianDistribution: mean out, scale ones_like(mean) * exp(log_std)
                scale = torch.ones_like(out) * net.log_std.exp()
                _refuse_if(out.isnan().any(), "mean", out)
                _refuse_if(~(scale > 0).all(), "scale", scale)
                if deterministic:  # the Gaussian's mode: its mean
                    actions = out.cpu()
                else:
                    actions = torch.normal(out.cpu(), scale.cpu(), generator=self.generator)
        else:
            dist = net.get_distribution(x)
            if deterministic:
                actions = dist.mode().cpu()
            elif discrete:
                actions = self.draw(dist.distribution.probs)
            else:  # drawn on the CPU with the policy's generator, as draw() does
                normal = dist.distribution
                actions = torch.normal(normal.loc.cpu(), normal.scale.cpu(), generator=self.generator)
        if not discrete:
            # predict()'s last step for an unsquashed Gaussian: the action clipped to the action space
            space = net.action_space
            return np.clip(actions.numpy().reshape(-1, 2), space.low, space.high).astype(np.float32)
        return actions.numpy().astype(np.int64).reshape(-1)


@contextlib.contextmanager
def _unchecked_distributions() -> Iterator[None]:
    """torch.distributions without their argument checks: they cost 15 % of PPO's batch-of-two forward
    at every rollout step; they only check (the draws and log-probabilities are the same)."""
    checked = Distribution._validate_args
    Distribution.set_default_validate_args(False)
    try:
        yield
    finally:
        Distribution.set_default_validate_args(checked)


def _make_env(env_config: EnvConfig) -> HighDEnv:
    return HighDEnv(env_config)


class DiscriminatorReward(VecEnvWrapper):
    """Normalises observations with the expert statistics and replaces rewards by the trainer's, which
    :meth:`rollout_rewards` computes for a whole rollout at its end (``step`` returns zeros).

    Also keeps episode statistics (discriminator return, env return, collisions, off-road) and the wall
    time spent inside the wrapped environments' ``reset``/``step``.
    """

    def __init__(self, venv: VecEnv, trainer: GAILTrainer) -> None:
        super().__init__(venv)
        self.trainer = trainer
        self.env_seconds = 0.0
        self.reward_seconds = 0.0  # outside the environments: step_wait's normalisation, rollout_rewards
        self.episodes: list[dict[str, float]] = []
        self._obs = np.zeros((venv.num_envs, venv.observation_space.shape[0]), dtype=np.float32)
        self._actions: np.ndarray | None = None
        # the steps whose rewards rollout_rewards() has still to compute: (obs_n, actions, env rewards,
        # dones, infos), the arrays the reward would have seen at the step itself
        self._steps: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[dict]]] = []
        self._observed = 0  # how many of them observe_pending has handed to the trainer
        self._ret = np.zeros(venv.num_envs)
        self._env_ret = np.zeros(venv.num_envs)
        self._len = np.zeros(venv.num_envs, dtype=np.int64)

    def reset(self) -> np.ndarray:
        t0 = time.perf_counter()
        obs = self.venv.reset()
        self.env_seconds += time.perf_counter() - t0
        self._obs = self.trainer.data.normaliser(obs)
        self._steps, self._observed = [], 0  # an interrupted rollout's: PPO never asks for their rewards
        return self._obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)
        t0 = time.perf_counter()
        self.venv.step_async(actions)
        self.env_seconds += time.perf_counter() - t0

    def step_wait(self):
        t0 = time.perf_counter()
        obs, env_rewards, dones, infos = self.venv.step_wait()
        t1 = time.perf_counter()
        self.env_seconds += t1 - t0
        norm = self.trainer.data.normaliser
        obs = norm(obs)
        for info in infos:
            if info.get("terminal_observation") is not None:
                info["terminal_observation"] = norm(info["terminal_observation"])
        self._steps.append((self._obs, self._actions, env_rewards, dones, infos))
        self._obs = obs
        self.reward_seconds += time.perf_counter() - t1
        # the discriminator's reward comes at the rollout's end (rollout_rewards): PPO reads no reward
        # before its returns, and SB3 only adds the bootstrap of truncated episodes to the zero
        return obs, np.zeros(self.num_envs, dtype=np.float32), dones, infos

    def rollout_rewards(self) -> np.ndarray:
        """The rewards (steps, n_envs) float32 of the steps taken since the last call, computed now.

        The trainer's :meth:`~GAILTrainer.reward` of the steps' pairs in blocks of whole steps, at most
        :data:`REWARD_BLOCK` pairs each: the discriminator is the one each step would have used (it changes
        only after the rollout), one call per block instead of one per step (a GAIL run's reward time falls
        from about 4 % of its PPO loop to about 1 %, most of it the episodes' bookkeeping; the sums of a
        batch are not those of a pair, so the rewards differ from step-by-step ones in their last bits:
        ``docs/results.md``). The trainer's :meth:`~GAILTrainer.observe_transitions` sees each step not yet
        seen (:meth:`observe_pending`) in turn, and the episodes that ended are closed.
        """
        t0 = time.perf_counter()
        self.observe_pending()
        steps, self._steps, self._observed = self._steps, [], 0
        rewards = np.zeros((len(steps), self.num_envs), dtype=np.float32)
        per_block = max(REWARD_BLOCK // self.num_envs, 1)  # steps a block
        for a in range(0, len(steps), per_block):
            block = steps[a : a + per_block]
            pairs_obs = np.concatenate([step[0] for step in block])
            pairs_act = np.concatenate([step[1] for step in block])
            block_infos = [info for step in block for info in step[4]]
            rewards[a : a + per_block] = self.trainer.reward(pairs_obs, pairs_act, block_infos).reshape(
                len(block), self.num_envs
            )
        for t, (_, _, env_rewards, dones, infos) in enumerate(steps):
            reward = rewards[t]
            self._ret += reward
            self._env_ret += env_rewards
            self._len += 1
            for i in np.flatnonzero(dones):
                self.episodes.append(
                    {
                        "return": float(self._ret[i]),
                        "env_return": float(self._env_ret[i]),
                        "length": float(self._len[i]),
                        "collision": float(bool(infos[i].get("collision"))),
                        "off_road": float(bool(infos[i].get("off_road"))),
                    }
                )
                self._ret[i], self._env_ret[i], self._len[i] = 0.0, 0.0, 0
        self.reward_seconds += time.perf_counter() - t0
        return rewards

    def observe_pending(self) -> None:
        """Hand the steps taken and not yet seen to the trainer's :meth:`~GAILTrainer.observe_transitions`,
        in step order: at a rollout's end, before the discriminator's update that may use them (in the
        caches, not between two SUMO steps), and before a checkpoint taken mid-rollout (Ctrl-C), so that
        it holds what the steps it counts showed (AIR-GAIL's failure buffer)."""
        for obs_n, actions, _, dones, infos in self._steps[self._observed :]:
            self.trainer.observe_transitions(obs_n, actions, dones, infos)
        self._observed = len(self._steps)


def _refuse_if(invalid: torch.Tensor, name: str, values: torch.Tensor) -> None:
    """Raise ValueError, as torch.distributions' argument checks do, when ``invalid`` (a bool) holds."""
    if bool(invalid):
        raise ValueError(f"the policy's action distribution has an invalid {name}: {values[:4].tolist()}")


def _normalised(logits: torch.Tensor) -> torch.Tensor:
    """The log-probabilities ``Categorical(logits=...)`` keeps: the logits less their logsumexp."""
    return logits - logits.logsumexp(dim=-1, keepdim=True)


def draw_categorical(probs: torch.Tensor) -> torch.Tensor:
    """One index per row of ``probs`` (B, N), int64 (B,): ``torch.multinomial(probs, 1)``'s draw from torch's
    generator. For one sample torch divides the probabilities by Exp(1) noise and takes the argmax; here
    that alone, without its argument checks (reductions and synchronisations: after a SUMO step 24 us
    against 45 us, ``benchmarks/bench_cold_calls.py``). A rollout with NaN log-probabilities, which is what
    the checks refused, is refused at its end (:class:`_CompletedAtRolloutEnd`)."""
    return (probs / torch.empty_like(probs).exponential_(1)).argmax(dim=-1)


def _through(layers: nn.Sequential, x: torch.Tensor) -> torch.Tensor:
    """``layers(x)`` with each linear layer as the one function call its forward makes."""
    for layer in layers:
        x = F.linear(x, layer.weight, layer.bias) if type(layer) is nn.Linear else layer(x)
    return x


_NUMPY_ACTIVATIONS: dict[type[nn.Module], Callable[[np.ndarray], np.ndarray]] = {
    nn.Tanh: np.tanh,
    nn.ReLU: lambda x: np.maximum(x, 0.0, dtype=x.dtype),
    nn.ELU: lambda x: np.where(x > 0, x, np.expm1(np.minimum(x, 0.0))).astype(x.dtype, copy=False),
}


class NumpyRollout:
    """The rollout step of a :class:`RolloutPolicy` in numpy, over views of its CPU parameters.

    A PPO rollout calls the policy once a step between two SUMO steps, where torch's dispatch finds its code
    out of the caches: the same network in numpy costs about two thirds of :meth:`RolloutPolicy.forward`'s
    time there and two fifths at warm caches (``benchmarks/bench_cold_calls.py``).
    The views share the parameters' memory, so PPO's in-place updates reach them; float32 throughout, but
    numpy's sums are not torch's, so actions can differ from :meth:`RolloutPolicy.forward`'s in the last bits
    of a probability (a GAIL run differs then, as another seed's would: ``docs/results.md``). The draw is
    torch's Exp(1) noise and an argmax, as :func:`draw_categorical`, from torch's generator.
    """

    def __init__(self, policy: RolloutPolicy) -> None:
        extractor = policy.mlp_extractor
        self.pi = _numpy_layers([*extractor.policy_net, policy.action_net])
        self.vf = _numpy_layers([*extractor.value_net, policy.value_net])

    @staticmethod
    def supports(policy: RolloutPolicy) -> bool:
        """Whether the policy's rollout step can run here: its plain categorical case, on the CPU, with
        activations numpy has."""
        modules = [*policy.mlp_extractor.policy_net, *policy.mlp_extractor.value_net]
        modules += [policy.action_net, policy.value_net]
        return (
            policy._plain
            and policy.device.type == "cpu"
            and all(_numpy_has(m) for m in modules)
            and all(p.dtype == torch.float32 for p in policy.parameters())
        )

    def __call__(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(actions (B,) int64, values (B, 1), log-probabilities (B,)) of observations (B, OBS_DIM)."""
        x = obs.float().flatten(1).numpy()
        logits, values = _numpy_through(self.pi, x), _numpy_through(self.vf, x)
        z = logits - logits.max(axis=-1, keepdims=True)
        log_p = z - np.log(np.exp(z).sum(axis=-1, keepdims=True))
        noise = torch.empty(log_p.shape).exponential_(1).numpy()  # draw_categorical's, from torch's generator
        actions = (np.exp(log_p) / noise).argmax(axis=-1).astype(np.int64, copy=False)
        log_prob = log_p[np.arange(len(actions)), actions]
        return torch.from_numpy(actions), torch.from_numpy(values), torch.from_numpy(log_prob)


def _numpy_has(m: nn.Module) -> bool:
    """Whether :func:`_numpy_layers` computes ``m`` as torch does: a linear layer with a bias, or an
    activation of :data:`_NUMPY_ACTIVATIONS` with torch's defaults (ELU's alpha 1)."""
    if type(m) is nn.Linear:
        return m.bias is not None
    return type(m) in _NUMPY_ACTIVATIONS and (type(m) is not nn.ELU or m.alpha == 1.0)


def _numpy_layers(modules: list[nn.Module]) -> list[tuple[np.ndarray, np.ndarray] | Callable]:
    """(weight.T, bias) views of each linear layer, numpy's function for each activation."""
    return [
        (m.weight.detach().numpy().T, m.bias.detach().numpy())
        if type(m) is nn.Linear
        else _NUMPY_ACTIVATIONS[type(m)]
        for m in modules
    ]


def _numpy_through(layers: list, x: np.ndarray) -> np.ndarray:
    for layer in layers:
        x = x @ layer[0] + layer[1] if type(layer) is tuple else layer(x)
    return x


class RolloutPolicy(ActorCriticPolicy):
    """SB3's actor-critic with a shorter :meth:`forward` for a discrete action drawn at a rollout step.

    PPO calls ``forward`` once a step, between two SUMO steps, where every torch call finds its code out of
    the caches; SB3's path through its feature extractor, modules and ``torch.distributions.Categorical``
    makes about twice the Python calls around the same kernels. Here the same kernels run on the same
    tensors in the same order (one draw from torch's generator), so actions, values and log-probabilities
    are SB3's bit for bit (``tests/test_agents.py``); measured: benchmarks/README.md. Anything but the
    plain case (flattened Box observations, MLP extractor, categorical actions, sampled) is SB3's own
    forward. The same parameters and state dict as :class:`ActorCriticPolicy`, which loads its weights.
    GAIL's trainer goes one step further, :meth:`rollout_in_numpy`: the same network in numpy, not bit for
    bit SB3's.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        #: whether :meth:`actor` is SB3's actor path (flattened Box observations through an MLP extractor)
        self.plain_actor = (
            isinstance(self.action_dist, (CategoricalDistribution, DiagGaussianDistribution))
            and isinstance(self.observation_space, spaces.Box)
            and self.share_features_extractor
            and type(self.features_extractor) is FlattenExtractor
            and type(self.mlp_extractor) is MlpExtractor
        )
        self._plain = self.plain_actor and isinstance(self.action_dist, CategoricalDistribution)
        self._numpy: NumpyRollout | None = None

    def rollout_in_numpy(self, enabled: bool = True) -> bool:
        """Let sampled rollout steps run :class:`NumpyRollout` (where it :meth:`~NumpyRollout.supports` this
        policy; otherwise, or ``enabled=False``, SB3's numbers bit for bit); returns whether they do. Call it
        again after the parameters are replaced (``load_state_dict`` copies into them: no need)."""
        self._numpy = NumpyRollout(self) if enabled and NumpyRollout.supports(self) else None
        return self.rolls_out_in_numpy

    @property
    def rolls_out_in_numpy(self) -> bool:
        """Whether sampled rollout steps run :class:`NumpyRollout`."""
        return self._numpy is not None

    def actor(self, obs: torch.Tensor) -> torch.Tensor:
        """The action net's output for observations (B, OBS_DIM): logits (B, N) or Gaussian means (B, 2), as
        ``get_distribution`` computes them (only where :attr:`plain_actor`)."""
        latent_pi = _through(self.mlp_extractor.policy_net, obs.float().flatten(1))  # preprocess, flatten
        return F.linear(latent_pi, self.action_net.weight, self.action_net.bias)

    def forward(self, obs: torch.Tensor, deterministic: bool = False):
        if deterministic or not self._plain:
            return super().forward(obs, deterministic)
        if self._numpy is not None:
            return self._numpy(obs)
        logits = _normalised(self.actor(obs))
        latent_vf = _through(self.mlp_extractor.value_net, obs.float().flatten(1))
        values = F.linear(latent_vf, self.value_net.weight, self.value_net.bias)
        actions = draw_categorical(F.softmax(logits, dim=-1))  # its sample()
        log_prob = logits.gather(-1, actions.unsqueeze(-1)).squeeze(-1)  # its log_prob()
        return actions, values, log_prob


class _CompletedAtRolloutEnd(RolloutBuffer):
    """SB3's rollout buffer that lets the trainer complete a rollout's rewards (left to the rollout's end,
    :meth:`GAILTrainer.complete_rollout`) before it computes returns."""

    def __init__(self, *args: Any, complete: Callable[[RolloutBuffer], None], **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.complete = complete

    def compute_returns_and_advantage(self, last_values: torch.Tensor, dones: np.ndarray) -> None:
        # what torch.multinomial refused at the step (draw_categorical); a Gaussian's NaN too
        if np.isnan(self.log_probs).any():
            raise ValueError(
                "the policy's action distribution became invalid during the rollout (NaN log-probabilities)"
            )
        self.complete(self)
        super().compute_returns_and_advantage(last_values, dones)


class _IterationCallback(BaseCallback):
    """After each rollout: update D, log, checkpoint."""

    def __init__(self, trainer: GAILTrainer, checkpoint) -> None:
        super().__init__()
        self.trainer = trainer
        self.checkpoint = checkpoint
        self.t0 = self.saved = time.perf_counter()
        self.env0 = 0.0

        self.mark = 0.0  # [s] perf_counter at the end of the last timed stretch

    def _on_training_start(self) -> None:
        self.t0, self.env0 = time.perf_counter(), self.trainer.wrapper.env_seconds
        self.mark = self.t0

    def _on_rollout_start(self) -> None:
        self.mark = self.trainer.add_seconds("ppo_update", self.mark)  # since the last rollout's end
        self.env_rollout0 = self.trainer.wrapper.env_seconds + self.trainer.wrapper.reward_seconds

    def _on_training_end(self) -> None:
        self.mark = self.trainer.add_seconds("ppo_update", self.mark)

    def _on_step(self) -> bool:
        self.trainer.progress = int(self.model.num_timesteps)
        return True

    def _on_rollout_end(self) -> None:
        tr = self.trainer
        tr.progress = int(self.model.num_timesteps)
        inside = tr.wrapper.env_seconds + tr.wrapper.reward_seconds - self.env_rollout0
        self.mark = tr.add_seconds("policy", self.mark + inside)  # the rollout less the wrapper's share
        metrics = tr.update_discriminator(self.model.rollout_buffer)
        self.mark = tr.add_seconds("disc_update", self.mark)
        eps, tr.wrapper.episodes = tr.wrapper.episodes, []
        if eps:
            for key in ("return", "env_return", "length", "collision", "off_road"):
                metrics[f"rollout/ep_{key}"] = float(np.mean([e[key] for e in eps]))
        wall = time.perf_counter() - self.t0
        env = tr.wrapper.env_seconds - self.env0
        metrics["time/env_steps_per_s"] = (tr.progress - tr.progress_at_start) / max(wall, 1e-9)
        metrics["time/outside_env_fraction"] = 1.0 - env / max(wall, 1e-9)
        # a checkpoint costs tens of ms: saving every iteration would eat into the env-stepping share
        if time.perf_counter() - self.saved >= tr.config.checkpoint_seconds:
            self.checkpoint()
            self.saved = time.perf_counter()
        tr.logger.log(tr.progress, metrics)
        self.mark = tr.add_seconds("checkpoint", self.mark)


class GAILTrainer(Trainer):
    algo = "gail"
    config_class = GAILConfig
    budget_field = "timesteps"
    policy_class = GAILPolicy
    # PPO acts on one observation per step beside SUMO: a second torch thread only waits for a core that
    # SUMO holds (measured: benchmarks/README.md).
    threads = 1

    def __init__(self, config: GAILConfig, data, logger, seed: int = 0) -> None:
        t0 = time.perf_counter()
        super().__init__(config, data, logger, seed)
        spec = data.action_spec
        expert_acc = spec.from_env(spec.to_env(data.train.actions))  # what the env can execute
        self.act_mean = expert_acc.mean(axis=0)
        self.act_std = np.maximum(expert_acc.std(axis=0), 1e-2)
        # discrete: every grid index's standardised acceleration, looked up by pairs() (the same float32
        # operations as on the looked-up accelerations, done once instead of at every step)
        self._act_table = (
            ((spec.grid().astype(np.float32) - self.act_mean) / self.act_std).astype(np.float32)
            if spec.action_type == "discrete"
            else None
        )
        self.expert = self.policy.tensor(
            self.pairs(data.normaliser(data.train.obs), spec.to_env(data.train.actions))
        )
        self.discriminator = mlp(self.expert.shape[1], config.disc_hidden, 1, config.activation)
        self.discriminator.to(self.device)
        self.disc_optimizer = torch.optim.Adam(self.discriminator.parameters(), lr=config.disc_lr)
        self.rng = np.random.default_rng(seed)
        self.model: PPO | None = None
        self.warm_start_loaded = False  # whether the last warm start came from the cache
        self.wrapper: DiscriminatorReward | None = None
        self.progress_at_start = 0
        self._ppo_state: dict[str, Any] | None = None  # PPO's saved state, when resuming
        # [s] of this trainer's wall time, by TIMED's parts (benchmarks/bench_train.py prints them)
        self.seconds = dict.fromkeys(TIMED, 0.0)
        self.add_seconds("setup", t0)

    def add_seconds(self, part: str, since: float) -> float:
        """Count the time from ``since`` (a perf_counter) to now into ``seconds[part]``; returns now."""
        now = time.perf_counter()
        self.seconds[part] += now - since
        return now

    # ------------------------------------------------------------------ hooks (AIR-GAIL overrides these)

    def pairs(self, obs_n: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """Discriminator inputs (B, OBS_DIM + 2): normalised obs and standardised executed accelerations."""
        if self._act_table is not None:
            acts = self._act_table[np.asarray(actions, dtype=np.int64).reshape(-1)]
        else:
            acts = (self.data.action_spec.from_env(actions) - self.act_mean) / self.act_std
        return np.concatenate([obs_n, acts], axis=1).astype(np.float32, copy=False)

    @torch.no_grad()
    def reward(self, obs_n: np.ndarray, actions: np.ndarray, infos: list[dict]) -> np.ndarray:
        """Per-env reward (n_envs,) of the pairs just taken: ``-log(1 - D) = softplus(logit)``."""
        # its layers' functions without the modules' calls around them (the same kernels: the same logits)
        logits = _through(self.discriminator, self.policy.tensor(self.pairs(obs_n, actions)))[:, 0]
        return F.softplus(logits).cpu().numpy()

    def observe_transitions(
        self, obs_n: np.ndarray, actions: np.ndarray, dones: np.ndarray, infos: list[dict]
    ) -> None:
        """Sees every vector step's pairs and outcomes, in step order, at the end of the rollout that took
        them (before the discriminator's update); GAIL keeps nothing."""

    def negatives(self, policy_pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The discriminator's label-0 pairs (N, D) and their loss weights (N,): the rollout's pairs."""
        return policy_pairs, np.ones(len(policy_pairs), dtype=np.float32)

    # ------------------------------------------------------------------ training

    def update_discriminator(self, buffer) -> dict[str, float]:
        """``disc_updates`` minibatch steps, expert pairs (label 1) against :meth:`negatives` (label 0)."""
        c = self.config
        actions = buffer.actions.reshape(-1, buffer.actions.shape[-1])
        if self.data.action_spec.action_type == "discrete":
            actions = actions[:, 0].astype(np.int64)
        obs = buffer.observations.reshape(-1, buffer.observations.shape[-1])
        neg, weight = self.negatives(self.pairs(obs, actions))
        neg, weight = self.policy.tensor(neg), self.policy.tensor(weight)
        metrics: dict[str, float] = {}
        for _ in range(c.disc_updates):
            e = self.expert[self.rng.integers(len(self.expert), size=c.disc_batch_size)]
            j = self.policy.tensor(self.rng.integers(len(neg), size=c.disc_batch_size))
            le, ln = self.discriminator(e)[:, 0], self.discriminator(neg[j])[:, 0]
            loss = (
                F.binary_cross_entropy_with_logits(le, torch.ones_like(le))
                + (
                    F.binary_cross_entropy_with_logits(ln, torch.zeros_like(ln), reduction="none") * weight[j]
                ).mean()
            )
            self.disc_optimizer.zero_grad(set_to_none=True)
            loss.backward()
            self.disc_optimizer.step()
            metrics = {
                "disc/loss": loss.item(),
                "disc/expert_accuracy": (le > 0).float().mean().item(),
                "disc/policy_accuracy": (ln < 0).float().mean().item(),
            }
        return metrics

    def complete_rollout(self, buffer: RolloutBuffer) -> None:
        """Add the rollout's rewards (:meth:`DiscriminatorReward.rollout_rewards`, left to its end) to the
        buffer's, which hold SB3's bootstrap of truncated episodes: float32, the sum SB3 makes at each step
        (reward plus bootstrap), in the other order."""
        rewards = self.wrapper.rollout_rewards()
        if rewards.shape != buffer.rewards.shape:
            raise RuntimeError(f"rollout rewards of shape {rewards.shape}, buffer {buffer.rewards.shape}")
        buffer.rewards += rewards

    def behaviour_clone(self, policy: ActorCriticPolicy) -> None:
        """Warm start: ``bc_epochs`` of maximum likelihood of the expert actions under PPO's policy.

        Its outcome (the policy's weights, this trainer's generator state) depends only on what
        :func:`warm_start_key` hashes, and GAIL and AIR-GAIL of one seed on the same expert pairs share
        all of it; so it is kept in hdsumo's cache, and a run with the same inputs loads it instead of
        computing it again (bit for bit the same; a study's AIR-GAIL runs save 25 s each:
        benchmarks/README.md).
        """
        obs = self.policy.tensor(self.data.normaliser(self.data.train.obs))
        act = self.policy.tensor(np.asarray(self.data.action_spec.to_env(self.data.train.actions)))
        path = None
        if (folder := warm_start_dir()) is not None:
            path = folder / f"{warm_start_key(self, policy, obs, act, self.policy.config)}.pt"
        losses = None if path is None else self._load_warm_start(policy, path)
        self.warm_start_loaded = losses is not None
        if losses is None:
            losses = self._clone(policy, obs, act)
            if path is not None:
                _store_warm_start(path, policy, self.rng, losses)
        for epoch, nll in enumerate(losses):
            self.logger.log(epoch + 1, {"bc_warmstart/nll": nll})

    def _clone(self, policy: ActorCriticPolicy, obs: torch.Tensor, act: torch.Tensor) -> list[float]:
        """:meth:`behaviour_clone`'s epochs; returns each epoch's mean negative log-likelihood."""
        c = self.config
        optimizer = torch.optim.Adam(policy.parameters(), lr=c.bc_lr)
        policy.set_training_mode(True)
        losses: list[float] = []
        for _ in range(c.bc_epochs):
            total = 0.0
            for idx in np.array_split(self.rng.permutation(len(obs)), max(len(obs) // c.bc_batch_size, 1)):
                # the actor alone: evaluate_actions' values and entropy are not in the loss (the same
                # gradients and weights, a third less time)
                log_prob = policy.get_distribution(obs[idx]).log_prob(act[idx])
                loss = -log_prob.mean()
                optimizer.zero_grad(set_to_none=True)
                loss.backward()
                torch.nn.utils.clip_grad_norm_(policy.parameters(), 1.0)
                optimizer.step()
                total += loss.item() * len(idx)
            losses.append(total / len(obs))
        optimizer.zero_grad(set_to_none=True)  # no gradients left behind, as a loaded warm start has none
        policy.set_training_mode(False)
        return losses

    def _load_warm_start(self, policy: ActorCriticPolicy, path: Path) -> list[float] | None:
        """The cached warm start at ``path`` applied to ``policy`` and this trainer's generator; returns its
        epochs' losses, or None (and changes nothing) when there is none or it is not a whole one."""
        current = policy.state_dict()
        try:
            # its tensors, the generator state, the losses: far under twice the tensors and a MB
            if path.stat().st_size > 2 * _nbytes(current) + (1 << 20):
                return None
            entry = load_torch(path)
        except (OSError, ValueError):  # none, or not one save_torch wrote
            return None
        if not isinstance(entry, dict) or entry.keys() != {"weights", "rng", "nll"}:
            return None
        weights, state, losses = entry["weights"], entry["rng"], entry["nll"]
        whole = (
            isinstance(weights, dict)
            and weights.keys() == current.keys()
            and all(_fits(weights[k], t) for k, t in current.items())
            and isinstance(losses, list)
            and len(losses) == self.config.bc_epochs
            and all(type(x) is float for x in losses)
            and isinstance(state, dict)
        )
        if not whole:
            return None
        try:  # a generator of this kind takes the state, or refuses it (another kind, another shape)
            type(self.rng.bit_generator)().state = state  # (a throwaway generator, seeded from the OS)
        except (TypeError, ValueError, KeyError, OverflowError):
            return None
        policy.load_state_dict(weights)
        policy.set_training_mode(False)  # as _clone leaves it
        self.rng.bit_generator.state = state
        with contextlib.suppress(OSError):  # the most recently used entries stay in the cache
            os.utime(path)
        return list(losses)

    def make_venv(self) -> VecEnv:
        """``n_envs`` environments: the first in this process, the others in forkserver workers."""
        return SumoVecEnv(
            [functools.partial(_make_env, self.data.env_config) for _ in range(self.config.n_envs)]
        )

    def fit(self, checkpoint) -> None:
        c = self.config
        t0 = time.perf_counter()
        self.wrapper = DiscriminatorReward(self.make_venv(), self)
        self.model = PPO(
            RolloutPolicy,
            self.wrapper,
            n_steps=c.n_steps,
            batch_size=c.batch_size,
            n_epochs=c.n_epochs,
            learning_rate=c.learning_rate,
            gamma=c.gamma,
            gae_lambda=c.gae_lambda,
            clip_range=c.clip_range,
            ent_coef=c.ent_coef,
            policy_kwargs=ppo_policy_kwargs(self.policy.config),
            rollout_buffer_class=_CompletedAtRolloutEnd,
            rollout_buffer_kwargs={"complete": self.complete_rollout},
            seed=self.seed,
            device=self.device,  # PPO's actor-critic and its batches; the rollout buffer stays numpy
        )
        if self._ppo_state is not None:  # resumed: PPO rebuilt from the config, its state from tensors
            self.model.policy.load_state_dict(self.policy.net.state_dict())  # weights.pt: PPO's policy
            self.model.policy.optimizer.load_state_dict(self._ppo_state["optimizer"])
            self.model.num_timesteps = int(self._ppo_state["num_timesteps"])
            self.model._n_updates = int(self._ppo_state["n_updates"])
        t0 = self.add_seconds("setup", t0)
        with _unchecked_distributions():
            self._fit(checkpoint, t0)
        self.policy.net.eval()

    def _fit(self, checkpoint, t0: float) -> None:
        """:meth:`fit` from the warm start on, PPO built."""
        c = self.config
        if self._ppo_state is None and c.bc_epochs:
            self.behaviour_clone(self.model.policy)
            self.add_seconds("bc_warmstart", t0)
        self.policy.net = self.model.policy  # the saved policy is PPO's, updated in place, on self.device
        if self.logger.tb_dir is not None:
            self.model.set_logger(Logger(None, [TensorBoardOutputFormat(str(self.logger.tb_dir / "ppo"))]))
        self.progress = self.progress_at_start = int(self.model.num_timesteps)
        remaining = self.budget - self.progress
        if remaining > 0:
            self.model.policy.rollout_in_numpy()  # after the warm start: views of the weights PPO updates
            env0 = self.wrapper.env_seconds
            self.model.learn(
                remaining, callback=_IterationCallback(self, checkpoint), reset_num_timesteps=False
            )
            self.seconds["env"] += self.wrapper.env_seconds - env0
            self.seconds["reward"] += self.wrapper.reward_seconds

    # ------------------------------------------------------------------ checkpoints

    def state_dict(self) -> dict[str, Any]:
        # PPO's state as tensors and numbers (its policy is the saved policy, weights.pt), never SB3's
        # PPO.save zip: PPO.load unpickles what that zip holds, so a crafted one runs any code.
        if self.wrapper is not None:  # mid-rollout (Ctrl-C): what the steps so far showed, seen first
            self.wrapper.observe_pending()
        state = super().state_dict() | {
            "discriminator": self.discriminator.state_dict(),
            "disc_optimizer": self.disc_optimizer.state_dict(),
            "rng": self.rng.bit_generator.state,
        }
        # PPO's state only once PPO's policy is the saved one (after the warm start): a checkpoint before
        # (Ctrl-C during the warm start) would otherwise resume PPO from the trainer's own network and skip
        # the warm start
        if self.model is not None and self.policy.net is self.model.policy:
            state["ppo"] = {
                "optimizer": self.model.policy.optimizer.state_dict(),
                "num_timesteps": int(self.model.num_timesteps),
                "n_updates": int(self.model._n_updates),
            }
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        self.discriminator.load_state_dict(state["discriminator"])
        self.disc_optimizer.load_state_dict(state["disc_optimizer"])
        self.rng.bit_generator.state = state["rng"]
        self._ppo_state = state.get("ppo")  # None: saved before PPO was built, which then starts afresh

    def load_state(self, directory: Path) -> None:
        if (directory / LEGACY_PPO_FILE).exists():
            raise ValueError(
                f"{directory / LEGACY_PPO_FILE}: not loaded: an SB3 PPO zip holds pickled objects that can "
                f"run code; this run was saved by an older hdsumo and cannot be resumed (its policy, "
                f"{WEIGHTS_FILE}, still evaluates): train a new run"
            )
        super().load_state(directory)

    def close(self) -> None:
        if self.wrapper is not None:
            try:
                self.wrapper.close()
            except (EOFError, BrokenPipeError, ConnectionResetError):
                pass  # workers already gone (Ctrl-C reaches them too)
            self.wrapper = None
