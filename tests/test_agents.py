"""The five drivers: registries, save/load round trips, fit quality, MDN numerics, GAIL and AIR-GAIL."""

from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np
import pytest
import torch

from conftest import save_tiny_policy
from hdsumo.agents.common import (
    POLICIES,
    ActionSpec,
    Normaliser,
    RunLogger,
    load_policy,
    split_by_vehicle,
)
from hdsumo.agents.mdn import mixture_nll, mixture_params
from hdsumo.agents.train import TRAINERS, TrainConfig, TrainingData, action_errors, get_trainer
from hdsumo.data.dataset import DatasetConfig, ExpertDataset, build_dataset
from hdsumo.env import EnvConfig
from helpers import BAD_POLICIES

ALGOS = {"bc", "mdn-bc", "gan", "gail", "air-gail", "catk-bc"}


@pytest.fixture(autouse=True)
def _one_thread():
    torch.set_num_threads(1)


@pytest.fixture(scope="module")
def expert(nets: Path) -> ExpertDataset:
    return build_dataset(["track_07"], root=nets)


def _data(ds: ExpertDataset, nets: Path | None = None, action_type: str = "continuous", val=None):
    return TrainingData(
        train=ds,
        val=val,
        normaliser=Normaliser.from_dataset(ds),
        action_spec=ActionSpec(action_type),
        env_config=EnvConfig(
            scenarios=("track_07",), scenario_root=str(nets or "."), control=ActionSpec(action_type)
        ),
    )


def _trainer(algo: str, data: TrainingData, **fields):
    cls = get_trainer(algo)
    return cls(cls.config_class(**fields), data, RunLogger(), seed=0)


def test_registries_hold_the_six_algorithms() -> None:
    from hdsumo.agents.registry import BUILTIN

    get_trainer("bc")
    # the six are what is built in to train; other tests may register test trainers and policies
    assert {algo for algo, (_, _, trainer) in BUILTIN.items() if trainer} == ALGOS
    assert ALGOS <= set(TRAINERS) and ALGOS <= set(POLICIES)
    with pytest.raises(ValueError, match="unknown algo"):
        get_trainer("dagger")


@pytest.mark.parametrize("action_type", ["continuous", "discrete"])
@pytest.mark.parametrize("algo", sorted(ALGOS))
def test_sampled_actions_are_the_policys_own_seeded_draws(algo: str, action_type: str) -> None:
    """A sampling policy draws from its own generator (``seed``), not torch's global one: the same seed gives
    the same actions whatever torch's global state (SB3's sample() draws from that one, and GAIL's sampled
    evaluations did not repeat), another seed other actions."""
    from hdsumo.env.observation import OBS_DIM

    config = asdict(TRAINERS[algo].config_class()) | {
        "obs_dim": OBS_DIM, "seed": 0, "action_mean": [0.0, 0.0], "action_std": [1.0, 1.0]  # GAN's scaling
    }  # fmt: skip
    norm = Normaliser(np.zeros(OBS_DIM, np.float32), np.ones(OBS_DIM, np.float32))
    policy = POLICIES[algo](config, norm, ActionSpec(action_type))
    obs = np.random.default_rng(0).normal(size=(64, OBS_DIM)).astype(np.float32)
    draws = []
    for seed, global_seed in ((5, 0), (5, 1), (6, 1)):
        policy.seed(seed)
        torch.manual_seed(global_seed)
        draws.append(policy.act(obs, deterministic=False))
    assert np.array_equal(draws[0], draws[1])
    # BC and CAT-K regress continuous actions (they sample only on the discrete grid)
    samples = action_type == "discrete" or algo not in ("bc", "catk-bc")
    assert np.array_equal(draws[1], draws[2]) != samples
    assert draws[0].shape == ((64,) if action_type == "discrete" else (64, 2))


def test_the_registry_table_names_each_class_by_its_algo() -> None:
    from hdsumo.agents.common import register_policy
    from hdsumo.agents.registry import BUILTIN

    for algo, (module, policy, trainer) in BUILTIN.items():
        assert POLICIES[algo].algo == algo and POLICIES[algo].__module__ == module
        assert POLICIES[algo].__name__ == policy
        if trainer is not None:
            assert TRAINERS[algo].algo == algo and TRAINERS[algo].policy_class is POLICIES[algo]
            assert TRAINERS[algo].__name__ == trainer
    with pytest.raises(ValueError, match="registered twice"):
        register_policy(POLICIES["bc"])


def test_gan_config_holds_the_values_it_trains_with() -> None:
    from hdsumo.agents.gan import GANConfig

    assert (GANConfig().betas, GANConfig().n_critic) == ((0.5, 0.9), 1)
    wgan = GANConfig(variant="wgan-gp")
    assert (wgan.betas, wgan.n_critic) == ((0.0, 0.9), 5)  # what README promises for the variant
    assert GANConfig(**asdict(wgan)) == wgan  # a saved config rebuilds the same
    assert GANConfig(variant="wgan-gp", n_critic=2).n_critic == 2


def test_train_config_refuses_zero_threads() -> None:
    assert TrainConfig("bc").threads is None  # None: the learner's own default
    with pytest.raises(ValueError, match="threads must be >= 1"):
        TrainConfig("bc", threads=0)


def test_mixture_nll_matches_brute_force() -> None:
    rng = np.random.default_rng(0)
    b, k = 7, 3
    out = torch.from_numpy(rng.normal(size=(b, 5 * k)))
    y = torch.from_numpy(rng.normal(size=(b, 2)))
    log_w, mu, sigma = mixture_params(out, k, sigma_floor=0.05)
    nll = mixture_nll(log_w, mu, sigma, y).numpy()
    w, m, s, t = log_w.exp().numpy(), mu.numpy(), sigma.numpy(), y.numpy()
    for i in range(b):  # sum over components of weight x product of 1-D normal densities
        p = sum(
            w[i, j]
            * math.prod(
                math.exp(-0.5 * ((t[i, d] - m[i, j, d]) / s[i, j, d]) ** 2)
                / (s[i, j, d] * math.sqrt(2 * math.pi))
                for d in range(2)
            )
            for j in range(k)
        )
        assert nll[i] == pytest.approx(-math.log(p), rel=1e-9, abs=1e-9)
    assert (sigma >= 0.05).all()
    # far from every mean, probabilities underflow but the log-space NLL stays finite
    assert torch.isfinite(mixture_nll(log_w, mu, torch.full_like(sigma, 0.01), y + 1e3)).all()


@pytest.mark.parametrize(
    "algo,action_type,fields",
    [
        ("bc", "continuous", {}),
        ("bc", "discrete", {}),
        ("mdn-bc", "continuous", {}),
        ("mdn-bc", "discrete", {}),
        ("gan", "continuous", {}),
        ("gan", "continuous", {"variant": "wgan-gp"}),
    ],
)
def test_offline_policy_reloads_and_acts_identically(
    expert: ExpertDataset, tmp_path: Path, algo: str, action_type: str, fields: dict
) -> None:
    trainer = _trainer(algo, _data(expert, action_type=action_type), epochs=1, hidden=(32,), **fields)
    trainer.fit(lambda: None)
    assert trainer.progress == 1
    trainer.policy.save(tmp_path)
    back = load_policy(tmp_path)
    assert type(back) is type(trainer.policy) and back.env_kwargs["action_type"] == action_type
    obs = expert.obs[:64]
    a, b = trainer.policy.act(obs), back.act(obs)
    np.testing.assert_array_equal(a, b)
    single = back.act(obs[0])
    if action_type == "continuous":
        assert a.shape == (64, 2) and a.dtype == np.float32 and np.abs(a).max() <= 1.0
        assert single.shape == (2,)
    else:
        assert a.shape == (64,) and a.dtype == np.int64 and a.max() < ActionSpec("discrete").n_discrete
        assert single.shape == ()
    np.testing.assert_allclose(single, a[0], atol=1e-6)  # batched matmuls round differently
    back.act(obs, deterministic=False)  # the stochastic path runs too


@pytest.fixture(scope="module")
def expert_300s(tmp_path_factory: pytest.TempPathFactory) -> ExpertDataset:
    """A 300 s recording (about 20k pairs): the 40 s fixture is too small to beat a constant on held-out
    vehicles, whose few seconds each are mostly steady driving."""
    from hdsumo.converters.highd import load_recording
    from hdsumo.converters.scenario import convert_recording
    from hdsumo.data.synth import synthesize_recording

    root = tmp_path_factory.mktemp("highd300")
    synthesize_recording(1, root / "data", duration=300.0)
    convert_recording(load_recording(root, 1), root / "nets")
    # cars and trucks, as this test was calibrated on (with cars alone, 5 epochs of MDN-BC come out level
    # with the constant's rmse_lon: the fit is what is tested here, not whose pairs)
    return build_dataset(["track_01"], DatasetConfig(classes=("Car", "Truck")), root=root / "nets")


def test_bc_and_mdn_fit_held_out_better_than_constant(expert_300s: ExpertDataset) -> None:
    train, held = split_by_vehicle(expert_300s, 0.3, seed=0)
    constant = train.actions.mean(axis=0)
    bc = _trainer("bc", _data(train), epochs=5, batch_size=256)
    bc.fit(lambda: None)
    assert action_errors(bc.policy, held, constant)["mse_ratio"] < 0.85

    # 15 epochs: the built-in drivers' steadier accelerations (hdsumo.data.synth 4) make the constant a tight
    # baseline; at 5 the mixture is not yet past it
    mdn = _trainer("mdn-bc", _data(train), epochs=15, batch_size=256)
    mdn.fit(lambda: None)
    errors = action_errors(mdn.policy, held, constant)
    assert errors["rmse_lon"] < 0.95 * errors["baseline_rmse_lon"]
    # the likelihood baseline of a constant action: one Gaussian fitted to the training actions
    y, y_train = mdn.targets(held.actions), mdn.targets(train.actions)
    mu, sd = y_train.mean(axis=0), y_train.std(axis=0)
    nll_const = (0.5 * ((y - mu) / sd) ** 2 + np.log(sd) + 0.5 * np.log(2 * np.pi)).sum(axis=1).mean()
    assert mdn.validate(held)["nll"] < nll_const - 0.3


def _pairs(obs: np.ndarray, actions: np.ndarray) -> ExpertDataset:
    """Synthetic expert pairs: one episode of one vehicle, normalised with their own statistics."""
    n, zeros = len(obs), np.zeros(len(obs))
    return ExpertDataset(
        obs, actions, zeros == 0, zeros.astype(np.int16), np.arange(n, dtype=np.int32),
        zeros.astype(np.int32), obs.mean(0), obs.std(0),
    )  # fmt: skip


def test_fitted_grid_keeps_what_the_fixed_grid_snaps_away(expert_300s: ExpertDataset) -> None:
    fixed, fitted = ActionSpec("discrete"), ActionSpec.fitted(expert_300s.actions)
    snapped = fixed.from_env(fixed.to_env(expert_300s.actions))
    assert (snapped[:, 0] == 0).mean() > 0.9  # the fixed grid: nearly every label is "keep the speed"
    assert -fitted.max_acc_lon in fitted.discrete_acc_lon  # hard braking stays possible
    err = np.abs(fitted.from_env(fitted.to_env(expert_300s.actions)) - expert_300s.actions).mean(axis=0)
    assert err[0] < 0.5 * np.abs(snapped - expert_300s.actions).mean(axis=0)[0]
    assert list(fitted.discrete_acc_lon) == sorted(set(fitted.discrete_acc_lon))
    # steering both ways alike: the lateral levels mirror each other, with enough reach for a lane change
    lat = np.array(fitted.discrete_acc_lat)
    np.testing.assert_array_equal(lat, -lat[::-1])
    assert 0.0 in lat and len(lat) == 5
    # reaches the lane changes (labels are float32, the grid float64)
    assert lat.max() >= np.quantile(np.abs(expert_300s.actions[:, 1]), 0.99) - 1e-6


def test_discrete_bc_brakes_and_accelerates_with_the_expert(expert_300s: ExpertDataset) -> None:
    """On held-out vehicles, a discrete BC on the fitted grid brakes where the expert brakes and speeds up
    where it speeds up (on the fixed grid it keeps its speed where the expert speeds up, mostly)."""
    train, held = split_by_vehicle(expert_300s, 0.3, seed=0)
    signs = {}
    for name, spec in (("fitted", ActionSpec.fitted(train.actions)), ("fixed", ActionSpec("discrete"))):
        data = _data(train, action_type="discrete")
        data.action_spec = spec
        bc = _trainer("bc", data, epochs=4, batch_size=256)
        bc.fit(lambda: None)
        predicted = spec.from_env(bc.policy.act(held.obs))[:, 0]
        brake, accelerate = held.actions[:, 0] < -0.3, held.actions[:, 0] > 0.3
        assert brake.sum() > 50 and accelerate.sum() > 50
        signs[name] = ((predicted[brake] < 0).mean(), (predicted[accelerate] > 0).mean())  # shares agreeing
    assert signs["fitted"][0] > 0.8 and signs["fitted"][1] > 0.4, signs
    assert signs["fixed"][1] < min(0.5, 0.5 * signs["fitted"][1]), signs
    assert signs["fitted"][0] > signs["fixed"][0], signs


def test_mdn_captures_bimodal_actions_that_bc_averages() -> None:
    # one state feature decides nothing; half the experts steer left, half right (a lane change either way)
    rng = np.random.default_rng(0)
    n = 4000
    obs = rng.normal(size=(n, 46)).astype(np.float32)
    side = rng.choice([-1.0, 1.0], size=n)
    actions = np.stack([rng.normal(0, 0.1, n), side * 0.9 + rng.normal(0, 0.05, n)], axis=1).astype(
        np.float32
    )
    ds = _pairs(obs, actions)
    bc = _trainer("bc", _data(ds), epochs=15, batch_size=256, hidden=(64,))
    bc.fit(lambda: None)
    mdn = _trainer("mdn-bc", _data(ds), epochs=15, batch_size=256, hidden=(64,))
    mdn.fit(lambda: None)
    test = rng.normal(size=(500, 46)).astype(np.float32)
    lat_bc = bc.policy.act(test)[:, 1] * 1.5
    lat_mode = mdn.policy.act(test)[:, 1] * 1.5
    lat_sample = mdn.policy.act(test, mode="sample")[:, 1] * 1.5
    assert np.abs(lat_bc).mean() < 0.35  # the average of -0.9 and +0.9
    assert np.abs(np.abs(lat_mode) - 0.9).mean() < 0.2  # one of the two modes, never in between
    assert 0.3 < (lat_sample > 0).mean() < 0.7 and np.abs(np.abs(lat_sample) - 0.9).mean() < 0.25


def test_wgan_gp_generator_approaches_the_expert() -> None:
    # a smooth action of three of the 46 features plus a little noise; the rest is distraction
    rng = np.random.default_rng(0)

    def pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
        obs = rng.normal(size=(n, 46)).astype(np.float32)
        lon = 0.5 * np.tanh(obs[:, 0] + 0.5 * obs[:, 1]) + rng.normal(0, 0.02, n)
        lat = 0.3 * np.sin(obs[:, 2]) + rng.normal(0, 0.02, n)
        return obs, (np.stack([lon, lat], axis=1) * ActionSpec().scale).astype(np.float32)

    train, (test_obs, test_acc) = _pairs(*pairs(3000)), pairs(1000)
    logged: list[dict[str, float]] = []
    cls = get_trainer("gan")
    config = cls.config_class(
        variant="wgan-gp", epochs=50, hidden=(64, 64), disc_hidden=(64, 64), batch_size=128, lr=1e-3,
        disc_lr=3e-3,
    )  # fmt: skip
    trainer = cls(config, _data(train), RunLogger(listener=lambda _, m: logged.append(m)), seed=0)
    # the critic learns faster than the generator (two time scales): with equal rates G outruns it
    assert [o.param_groups[0]["lr"] for o in (trainer.optimizer, trainer.disc_optimizer)] == [1e-3, 3e-3]
    trainer.fit(lambda: None)  # about 230 generator steps, 5 critic steps each

    expert = test_acc / ActionSpec().scale
    mae = np.abs(trainer.policy.act(test_obs) - expert).mean()
    baseline = np.abs(train.actions.mean(axis=0) / ActionSpec().scale - expert).mean()
    assert mae < 0.6 * baseline, (mae, baseline)  # measured 0.33-0.44 over six seeds
    # the critic's Wasserstein estimate rises while it learns, then shrinks as the generator catches up
    w = np.array([m["train/w_dist"] for m in logged])
    assert w.max() > 0.5 and w[-10:].mean() < 0.5 * w.max(), w.round(3)
    assert max(m["train/gp"] for m in logged[5:]) < 0.2  # the critic stays near 1-Lipschitz
    samples = trainer.policy.act(test_obs, deterministic=False)  # z ~ N(0, I): near the expert too
    assert np.abs(samples - expert).mean() < 0.8 * baseline


def _discriminator_probs(trainer, ds: ExpertDataset, actions: np.ndarray) -> float:
    pairs = trainer.pairs(trainer.data.normaliser(ds.obs), actions)
    with torch.no_grad():
        return float(torch.sigmoid(trainer.discriminator(torch.from_numpy(pairs))).mean())


GAIL_TINY = {
    "timesteps": 256,
    "n_envs": 1,
    "n_steps": 128,
    "batch_size": 64,
    "n_epochs": 2,
    "hidden": (32,),
    "disc_hidden": (32,),
    "bc_epochs": 1,
}


def _warm_started(algo: str, data: TrainingData, **fields):
    """A trainer and the PPO policy it warm-started (built as PPO builds it, from torch's seed 0)."""
    trainer = _trainer(algo, data, **fields)
    torch.manual_seed(0)
    net = trainer.policy.build_net()
    trainer.behaviour_clone(net)
    return trainer, net


def test_gail_family_shares_its_warm_start_through_the_cache(
    expert: ExpertDataset, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """GAIL's and AIR-GAIL's warm starts of one seed are one computation: the second run loads the first's
    from hdsumo's cache, bit for bit what it would have computed itself; other settings, a torn entry and a
    full cache are computed (and the cache keeps its MAX_WARM_STARTS most recently used)."""
    from hdsumo.agents.gail import MAX_WARM_STARTS, warm_start_dir

    monkeypatch.setenv("HDSUMO_CACHE_DIR", str(tmp_path / "cache"))
    data = _data(expert, action_type="discrete")
    fields = GAIL_TINY | {"bc_epochs": 2}
    first, computed = _warm_started("gail", data, **fields)
    second, loaded = _warm_started("air-gail", data, **fields)
    assert not first.warm_start_loaded and second.warm_start_loaded
    monkeypatch.setenv("HDSUMO_CACHE_DIR", str(tmp_path / "empty"))
    alone, own = _warm_started("air-gail", data, **fields)
    assert not alone.warm_start_loaded
    torch.manual_seed(0)
    initial = first.policy.build_net().state_dict()
    for name, weights in computed.state_dict().items():
        assert torch.equal(weights, loaded.state_dict()[name]) and torch.equal(
            weights, own.state_dict()[name]
        )
    assert any(not torch.equal(w, initial[k]) for k, w in computed.state_dict().items())  # it trained
    states = [t.rng.bit_generator.state for t in (first, second, alone)]
    assert states[0] == states[1] == states[2]
    assert first.rng.integers(1 << 62) == second.rng.integers(1 << 62) == alone.rng.integers(1 << 62)

    monkeypatch.setenv("HDSUMO_CACHE_DIR", str(tmp_path / "cache"))
    assert not _warm_started("gail", data, **(fields | {"bc_lr": 5e-4}))[0].warm_start_loaded
    cache = warm_start_dir()
    for entry in cache.glob("*.pt"):
        entry.write_bytes(b"torn")
    again, recomputed = _warm_started("gail", data, **fields)
    assert not again.warm_start_loaded
    assert all(torch.equal(w, recomputed.state_dict()[k]) for k, w in computed.state_dict().items())
    assert _warm_started("gail", data, **fields)[0].warm_start_loaded  # the torn entry was replaced
    # entries that load but do not fit (other shapes, a NaN, a sparse tensor, a foreign generator state,
    # other losses, another layout) are computed again
    entry = max(cache.glob("*.pt"), key=lambda p: p.stat().st_mtime)  # the one just loaded
    whole = torch.load(entry, weights_only=True)
    name = next(iter(whole["weights"]))
    bad_weights = [
        {name: torch.zeros(3)},
        {name: whole["weights"][name] * float("nan")},
        {name: whole["weights"][name].to_sparse()},
    ]
    for bad in [
        *({"weights": whole["weights"] | b, "rng": whole["rng"], "nll": whole["nll"]} for b in bad_weights),
        whole | {"rng": {"bit_generator": "MT19937", "state": 3}},
        whole | {"nll": whole["nll"][:1]},
        whole | {"extra": 1},
        torch.zeros(2),
    ]:
        torch.save(bad, entry)
        again, recomputed = _warm_started("gail", data, **fields)
        assert not again.warm_start_loaded
        assert all(torch.equal(w, recomputed.state_dict()[k]) for k, w in computed.state_dict().items())

    for i in range(MAX_WARM_STARTS + 5):
        old = cache / f"old-{i}.pt"
        old.write_bytes(b"")
        os.utime(old, (1_000_000 + i, 1_000_000 + i))
    assert not _warm_started("gail", data, **(fields | {"bc_lr": 2e-3}))[0].warm_start_loaded
    kept = list(cache.glob("*.pt"))
    assert len(kept) == MAX_WARM_STARTS and not (cache / "old-0.pt").exists()


def test_gail_refuses_a_rollout_of_an_invalid_policy(expert: ExpertDataset, nets: Path) -> None:
    """A policy whose probabilities are NaN (here from observations normalised by NaN statistics) stops
    training with an error, as torch.multinomial's checks stopped it, not with a rollout of arbitrary
    actions."""
    data = replace(
        _data(expert, nets, action_type="discrete"),
        normaliser=Normaliser(np.full_like(expert.obs_mean, np.nan), expert.obs_std),
    )
    trainer = _trainer("gail", data, **(GAIL_TINY | {"bc_epochs": 0}))
    try:
        with pytest.raises(ValueError, match="NaN log-probabilities"):
            trainer.fit(lambda: None)
    finally:
        trainer.close()


def test_gail_interrupted_in_its_warm_start_resumes_warm_started(
    expert: ExpertDataset, nets: Path, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """Ctrl-C before PPO's first rollout (here as the warm start logs its losses) checkpoints no PPO state:
    the resumed run warm-starts again, instead of training PPO from the trainer's own network, never
    warm-started."""
    monkeypatch.setenv("HDSUMO_CACHE_DIR", str(tmp_path / "cache"))

    def ctrl_c(step: int, metrics: dict[str, float]) -> None:
        if "bc_warmstart/nll" in metrics:
            raise KeyboardInterrupt

    data = _data(expert, nets, action_type="discrete")
    cls = get_trainer("gail")
    first = cls(cls.config_class(**GAIL_TINY), data, RunLogger(listener=ctrl_c), seed=0)
    try:
        with pytest.raises(KeyboardInterrupt):
            first.fit(lambda: None)
    finally:
        first.close()
    again = _trainer("gail", data, **GAIL_TINY)
    again.load_state_dict(first.state_dict())
    again.policy.net.load_state_dict(first.policy.net.state_dict())  # what --resume reads from weights.pt
    try:
        again.fit(lambda: None)
    finally:
        again.close()
    assert again.seconds["bc_warmstart"] > 0 and again.progress >= GAIL_TINY["timesteps"]


def test_gail_discriminator_separates_expert_from_random(expert: ExpertDataset, nets: Path, tmp_path) -> None:
    trainer = _trainer("gail", _data(expert, nets), **GAIL_TINY, disc_updates=150, disc_lr=3e-3)
    try:
        trainer.fit(lambda: None)
    finally:
        trainer.close()
    assert trainer.progress >= 256
    spec = trainer.data.action_spec
    rng = np.random.default_rng(1)
    p_expert = _discriminator_probs(trainer, expert, spec.to_env(expert.actions))
    p_random = _discriminator_probs(trainer, expert, rng.uniform(-1, 1, size=(len(expert), 2)))
    assert p_expert > p_random + 0.2, (p_expert, p_random)
    trainer.policy.save(tmp_path)
    back = load_policy(tmp_path)
    np.testing.assert_array_equal(back.act(expert.obs[:32]), trainer.policy.act(expert.obs[:32]))


def test_air_gail_adds_collision_negatives(expert: ExpertDataset, nets: Path) -> None:
    trainer = _trainer("air-gail", _data(expert, nets, action_type="discrete"), augment_horizon=3)
    obs = trainer.data.normaliser(expert.obs[:2])
    infos = [{"collision": False}, {"collision": True}]
    base = super(type(trainer), trainer).reward(obs, np.array([0, 1]), infos)
    np.testing.assert_allclose(trainer.reward(obs, np.array([0, 1]), infos), base - [0.0, 1.0], rtol=1e-6)
    for step in range(4):  # env 1 collides at its 4th step: its last 3 pairs become negatives
        done = np.array([False, step == 3])
        trainer.observe_transitions(obs, np.array([0, step]), done, infos if step == 3 else [{}, {}])
    assert len(trainer.collision_pairs) == 3 and trainer.failures == 1
    neg, weight = trainer.negatives(np.zeros((30, obs.shape[1] + 2), dtype=np.float32))
    assert len(neg) == 40 and len(weight) == 40  # a quarter of the label-0 pairs from the buffer

    # in the environment: a wide initial policy leaves the road within a few hundred decisions
    tiny = GAIL_TINY | {"bc_epochs": 0, "log_std_init": 0.5}
    trainer = _trainer("air-gail", _data(expert, nets), **tiny)
    try:
        trainer.fit(lambda: None)
    finally:
        trainer.close()
    assert trainer.failures > 0 and len(trainer.collision_pairs) > 0
    state = trainer.state_dict()
    again = _trainer("air-gail", _data(expert, nets), **tiny)
    again.load_state_dict(state)
    assert len(again.collision_pairs) == len(trainer.collision_pairs)


@pytest.mark.parametrize("action_type", ["discrete", "continuous"])
def test_gail_rollout_forward_is_sb3s_bit_for_bit(action_type: str) -> None:
    """PPO's rollout forward (the short path for sampled discrete actions) gives SB3's actions, values and
    log-probabilities exactly, with the same draws from torch's generator; the same weights load into both."""
    from gymnasium import spaces
    from stable_baselines3.common.policies import ActorCriticPolicy

    from hdsumo.agents.gail import RolloutPolicy, ppo_policy_kwargs

    obs_space = spaces.Box(-np.inf, np.inf, shape=(46,), dtype=np.float32)
    act_space = spaces.Discrete(40) if action_type == "discrete" else ActionSpec("continuous").action_space()
    kwargs = ppo_policy_kwargs({"hidden": (128, 128), "activation": "tanh", "log_std_init": -1.0})
    ours = RolloutPolicy(obs_space, act_space, lambda _: 0.0, **kwargs)
    sb3 = ActorCriticPolicy(obs_space, act_space, lambda _: 0.0, **kwargs)
    sb3.load_state_dict(ours.state_dict())
    assert ours._plain == (action_type == "discrete")
    obs = torch.from_numpy(np.random.default_rng(0).normal(0, 2, size=(50, 2, 46)).astype(np.float32))
    out = {}
    with torch.no_grad():
        for deterministic in (False, True):
            for net in (ours, sb3):  # each over the same 50 steps from the same generator state
                torch.manual_seed(7)
                out[net is ours, deterministic] = [net(o, deterministic) for o in obs]
            for a, b in zip(out[True, deterministic], out[False, deterministic], strict=True):
                for x, y in zip(a, b, strict=True):
                    assert x.shape == y.shape and x.dtype == y.dtype and torch.equal(x, y)
    drawn = torch.stack([a for a, _, _ in out[True, False]])
    assert len(torch.unique(drawn)) > 1 and not torch.equal(
        drawn, torch.stack([a for a, _, _ in out[True, True]])
    )


@pytest.mark.parametrize("activation", ["tanh", "relu", "elu"])
def test_gail_numpy_rollout_is_the_torch_forward_in_float32(activation: str) -> None:
    """PPO's rollout step in numpy (what GAIL's rollouts run) gives the torch forward's values and
    log-probabilities to float32's precision and, drawing the same noise from torch's generator, its actions;
    it follows the parameters as PPO's optimiser changes them in place; where it cannot run (Gaussian
    actions) the forward stays SB3's."""
    from gymnasium import spaces

    from hdsumo.agents.gail import NumpyRollout, RolloutPolicy, ppo_policy_kwargs

    obs_space = spaces.Box(-np.inf, np.inf, shape=(46,), dtype=np.float32)
    kwargs = ppo_policy_kwargs({"hidden": (64, 64), "activation": activation, "log_std_init": -1.0})
    torch.manual_seed(0)  # the same initial weights every run
    torch_net = RolloutPolicy(obs_space, spaces.Discrete(40), lambda _: 0.0, **kwargs)
    numpy_net = RolloutPolicy(obs_space, spaces.Discrete(40), lambda _: 0.0, **kwargs)
    numpy_net.load_state_dict(torch_net.state_dict())
    assert not numpy_net.rolls_out_in_numpy and numpy_net.rollout_in_numpy()
    obs = torch.from_numpy(np.random.default_rng(0).normal(0, 2, size=(300, 2, 46)).astype(np.float32))

    def roll(net: RolloutPolicy) -> tuple[list, torch.Tensor]:
        torch.manual_seed(7)
        with torch.no_grad():
            return [net(o) for o in obs], torch.get_rng_state()

    for step in range(2):
        (ours, ours_rng), (theirs, theirs_rng) = roll(numpy_net), roll(torch_net)
        # the forward is NumpyRollout's, bit for bit, and that differs from torch's in the last bits
        direct, _ = roll(NumpyRollout(torch_net))  # type: ignore[arg-type]
        for a, b in zip(ours, direct, strict=True):
            assert all(torch.equal(x, y) for x, y in zip(a, b, strict=True))
        assert not all(torch.equal(a[1], b[1]) for a, b in zip(ours, theirs, strict=True))
        assert torch.equal(ours_rng, theirs_rng)  # the same draws from the generator
        for a, b in zip(ours, theirs, strict=True):
            assert [(x.shape, x.dtype) for x in a] == [(x.shape, x.dtype) for x in b]
            torch.testing.assert_close(a[1], b[1], rtol=1e-5, atol=1e-5)
            torch.testing.assert_close(a[2], b[2], rtol=1e-5, atol=1e-5)
        same = np.mean([torch.equal(a[0], b[0]) for a, b in zip(ours, theirs, strict=True)])
        assert same > 0.99 and len(torch.unique(torch.stack([a[0] for a in ours]))) > 5
        if step == 0:  # an optimiser's step, in place, on both: the numpy views see it
            for net in (numpy_net, torch_net):
                torch.manual_seed(3)
                with torch.no_grad():
                    for p in net.parameters():
                        p.add_(torch.randn_like(p) * 0.3)
    gaussian = RolloutPolicy(obs_space, ActionSpec("continuous").action_space(), lambda _: 0.0, **kwargs)
    assert not gaussian.rollout_in_numpy() and not gaussian.rolls_out_in_numpy


def test_gail_trains_its_discrete_policy_through_the_numpy_rollout(expert: ExpertDataset, nets: Path) -> None:
    """GAIL's PPO rolls out its categorical policy in numpy, on the weights PPO trained (the views follow
    its updates: the torch forward's numbers to float32's precision); two runs of one seed are the same
    bit for bit."""
    from hdsumo.agents.gail import NumpyRollout

    tiny = GAIL_TINY | {"bc_epochs": 0}
    weights = []
    obs = torch.from_numpy(np.random.default_rng(0).normal(0, 1, size=(40, 1, 46)).astype(np.float32))
    for _ in range(2):
        trainer = _trainer("gail", _data(expert, nets, "discrete"), **tiny)
        try:
            trainer.fit(lambda: None)
            policy = trainer.model.policy
            assert policy.rolls_out_in_numpy
            out = {}
            with torch.no_grad():
                for name, net in (("policy", policy), ("fresh", NumpyRollout(policy))):
                    torch.manual_seed(5)
                    out[name] = [net(o) for o in obs]
                policy.rollout_in_numpy(False)
                torch.manual_seed(5)
                out["torch"] = [policy(o) for o in obs]
            for a, b, c in zip(out["policy"], out["fresh"], out["torch"], strict=True):
                assert all(torch.equal(x, y) for x, y in zip(a, b, strict=True))
                torch.testing.assert_close(a[1], c[1], rtol=1e-5, atol=1e-5)
                torch.testing.assert_close(a[2], c[2], rtol=1e-5, atol=1e-5)
            weights.append(trainer.policy.net.state_dict())
        finally:
            trainer.close()
    torch.testing.assert_close(weights[0], weights[1], rtol=0, atol=0)


@pytest.mark.parametrize("action_type", ["discrete", "continuous"])
def test_gail_act_is_sb3s_distribution_bit_for_bit(action_type: str) -> None:
    """A GAIL policy's ``act`` through RolloutPolicy's actor gives the actions SB3's ``get_distribution``
    gives (its mode, and the same draws from the policy's generator), and refuses NaN parameters as SB3's
    distributions do."""
    from stable_baselines3.common.policies import ActorCriticPolicy

    from hdsumo.agents.gail import GAILPolicy, RolloutPolicy, ppo_policy_kwargs
    from hdsumo.env.observation import OBS_DIM

    config = {"obs_dim": OBS_DIM, "hidden": [32, 32], "activation": "tanh", "log_std_init": -0.5}
    norm = Normaliser(np.zeros(OBS_DIM, np.float32), np.ones(OBS_DIM, np.float32))
    spec = ActionSpec(action_type)
    policy = GAILPolicy(config, norm, spec)
    ours = policy.net
    assert isinstance(ours, RolloutPolicy) and ours.plain_actor
    kwargs = ppo_policy_kwargs(config)
    sb3 = ActorCriticPolicy(ours.observation_space, ours.action_space, lambda _: 0.0, **kwargs)
    sb3.load_state_dict(ours.state_dict())
    sb3.eval()
    obs = np.random.default_rng(1).normal(0, 3, size=(200, OBS_DIM)).astype(np.float32)
    acted = {}
    for net in (ours, sb3):
        policy.net = net
        for deterministic in (True, False):
            policy.seed(11)
            acted[net is ours, deterministic] = np.stack([policy.act(o, deterministic) for o in obs])
    for deterministic in (True, False):
        a, b = acted[True, deterministic], acted[False, deterministic]
        assert a.dtype == b.dtype and np.array_equal(a, b)
    assert not np.array_equal(acted[True, True], acted[True, False])
    # what SB3's distributions refuse, refused on both paths: NaN parameters; +inf logits (NaN once
    # normalised; a network without hidden layers passes an infinite observation through); a NaN or
    # underflowing Gaussian scale
    nan, inf = np.full(OBS_DIM, np.nan, np.float32), np.zeros(OBS_DIM, np.float32)
    inf[0] = np.inf
    cases = [(policy, ours, sb3, nan)]
    if action_type == "discrete":  # (an infinite Gaussian mean is no invalid parameter)
        bare = GAILPolicy(config | {"hidden": []}, norm, spec)
        bare_sb3 = ActorCriticPolicy(ours.observation_space, ours.action_space, lambda _: 0.0, **kwargs | {
            "net_arch": {"pi": [], "vf": []}})  # fmt: skip
        bare_sb3.load_state_dict(bare.net.state_dict())
        cases.append((bare, bare.net, bare_sb3, inf))
    else:
        for log_std in (np.nan, -200.0):
            nets = [RolloutPolicy(ours.observation_space, ours.action_space, lambda _: 0.0, **kwargs)]
            nets.append(ActorCriticPolicy(ours.observation_space, ours.action_space, lambda _: 0.0, **kwargs))
            for net in nets:
                with torch.no_grad():
                    net.log_std.fill_(log_std)
            cases.append((policy, *nets, np.zeros(OBS_DIM, np.float32)))
    for owner, a, b, o in cases:
        for net in (a, b):
            owner.net = net.eval()
            for deterministic in (True, False):
                with pytest.raises(ValueError):
                    owner.act(o, deterministic)


@pytest.mark.parametrize("block", [4096, 7])
def test_gail_rollouts_complete_each_steps_reward(
    expert: ExpertDataset, nets: Path, block: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The discriminator's rewards, left to a rollout's end, are those of each step's observation and
    action, in the buffer's (step, env) cell, added to SB3's bootstrap of truncations; also when the
    rollout's pairs take several of the reward's blocks (7 pairs: blocks of 3 steps), one call a block; and
    the trainer observes each step once, in order, before the rollout is completed."""
    from hdsumo.agents import gail

    monkeypatch.setattr(gail, "REWARD_BLOCK", block)
    tiny = GAIL_TINY | {"n_envs": 2, "n_steps": 64, "timesteps": 256, "bc_epochs": 0, "log_std_init": 0.5}
    trainer = _trainer("gail", _data(expert, nets), **tiny)
    complete, rollouts = trainer.complete_rollout, []
    reward, observe = trainer.reward, trainer.observe_transitions
    calls, observed = [0], []

    def counted(*args):
        calls[0] += 1
        return reward(*args)

    def seen(obs_n, actions, dones, infos) -> None:
        observed.append((obs_n.copy(), np.array(actions)))
        observe(obs_n, actions, dones, infos)

    trainer.reward, trainer.observe_transitions = counted, seen

    @torch.no_grad()
    def checked(buffer) -> None:  # with the rollout's discriminator, before it is updated
        before = buffer.rewards.copy()
        calls[0] = 0
        observed.clear()
        complete(buffer)
        assert calls[0] == -(-64 // max(block // 2, 1))  # a call per block of whole steps
        space = trainer.model.action_space  # the env saw the actions clipped, the buffer keeps them raw
        assert len(observed) == 64
        for (o, a), bo, ba in zip(observed, buffer.observations, buffer.actions, strict=True):
            assert np.array_equal(o, bo) and np.array_equal(a, np.clip(ba, space.low, space.high))
        pairs = np.stack([trainer.pairs(o, np.clip(a, space.low, space.high))
                          for o, a in zip(buffer.observations, buffer.actions, strict=True)])  # fmt: skip
        logits = trainer.discriminator(torch.from_numpy(pairs.reshape(-1, pairs.shape[-1]))).numpy()
        added = buffer.rewards - before
        np.testing.assert_allclose(added, np.logaddexp(0.0, logits).reshape(64, 2), rtol=1e-5, atol=1e-6)
        assert added.std() > 0  # not one value everywhere
        rollouts.append(buffer.episode_starts[1:].any())

    trainer.complete_rollout = checked
    try:
        trainer.fit(lambda: None)
    finally:
        trainer.close()
    assert len(rollouts) == 2 and any(rollouts)  # episodes ended inside the rollouts


def test_gail_checkpoint_mid_rollout_has_seen_the_rollouts_steps(expert: ExpertDataset, nets: Path) -> None:
    """A checkpoint taken mid-rollout (Ctrl-C before the rollout's end) comes after the trainer has
    observed every step taken so far, once: AIR-GAIL's failure buffer holds what the counted steps showed."""
    tiny = GAIL_TINY | {"bc_epochs": 0, "augment_horizon": 4}
    trainer = _trainer("air-gail", _data(expert, nets, "discrete"), **tiny)
    observe, seen = trainer.observe_transitions, []

    def counted(obs_n, actions, dones, infos) -> None:
        seen.append(len(obs_n))
        observe(obs_n, actions, dones, infos)

    def cut(buffer) -> None:  # Ctrl-C lands before the rollout is completed
        raise KeyboardInterrupt

    trainer.observe_transitions, trainer.complete_rollout = counted, cut
    try:
        with pytest.raises(KeyboardInterrupt):
            trainer.fit(lambda: None)
        assert seen == []  # left to the rollout's end
        trainer.state_dict()
        assert len(seen) == GAIL_TINY["n_steps"]  # every step of the cut rollout, once
        trainer.state_dict()
        assert len(seen) == GAIL_TINY["n_steps"]
    finally:
        trainer.close()


@pytest.mark.parametrize("algo", ["bc", "gan"])
def test_ctrl_c_mid_epoch_then_resume_equals_an_uninterrupted_run(
    algo: str, highd_dir: Path, nets: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from hdsumo.agents.common import WEIGHTS_FILE, load_torch
    from hdsumo.agents.train import STATE_FILE, run_training

    cfg = TrainConfig(algo=algo, train_recordings=(7,), val_recordings=(), highd_dir=str(highd_dir),
                      scenario_root=str(nets), threads=1)  # fmt: skip
    tiny = {"epochs": 3, "batch_size": 256, "hidden": (16,)}
    if algo == "gan":
        tiny |= {"disc_hidden": (16,)}
    run_training(cfg, tiny, tmp_path / "straight", status=lambda _: None)

    trainer_cls = get_trainer(algo)

    class CtrlCInSecondEpoch(trainer_cls):  # the real loop, interrupted where a user's Ctrl-C lands
        steps_in_second_epoch = 0

        def update(self, obs: torch.Tensor, target: torch.Tensor) -> dict[str, float]:
            if self.progress == 1:
                if self.steps_in_second_epoch == 2:
                    raise KeyboardInterrupt
                self.steps_in_second_epoch += 1
            return super().update(obs, target)

    monkeypatch.setitem(TRAINERS, algo, CtrlCInSecondEpoch)
    with pytest.raises(KeyboardInterrupt):
        run_training(cfg, tiny, tmp_path / "cut", status=lambda _: None)
    assert load_torch(tmp_path / "cut" / STATE_FILE)["progress"] == 1
    monkeypatch.setitem(TRAINERS, algo, trainer_cls)
    run_training(cfg, {}, tmp_path / "cut", resume=True, status=lambda _: None)

    straight, resumed = (load_torch(tmp_path / run / WEIGHTS_FILE) for run in ("straight", "cut"))
    torch.testing.assert_close(resumed, straight, rtol=0, atol=0)
    straight, resumed = (load_torch(tmp_path / run / STATE_FILE) for run in ("straight", "cut"))
    assert resumed["progress"] == straight["progress"] == 3 and resumed["rng"] == straight["rng"]
    rest = [k for k in straight if k not in ("progress", "rng")]  # optimisers, torch RNG, gan's critic
    torch.testing.assert_close({k: resumed[k] for k in rest}, {k: straight[k] for k in rest}, rtol=0, atol=0)


def test_policy_json_keeps_the_interval_in_config(tmp_path: Path) -> None:
    """policy.json is written as before the control held the interval (results folders fingerprint it):
    ``action_spec`` without it, ``config["frames_per_action"]`` with it."""
    from hdsumo.agents.constant import ConstantVelocityPolicy

    folder = ConstantVelocityPolicy.create(3).save(tmp_path / "cv")
    meta = json.loads((folder / "policy.json").read_text())
    assert meta["config"] == {"frames_per_action": 3} and "frames_per_action" not in meta["action_spec"]
    back = load_policy(folder)
    assert back.env_kwargs == asdict(ActionSpec(frames_per_action=3)) == back.action_spec.env_kwargs


@pytest.mark.parametrize(("corrupt", "file", "pattern"), [c[1:] for c in BAD_POLICIES],
                         ids=[c[0] for c in BAD_POLICIES])  # fmt: skip
def test_corrupt_policy_files_are_named(tmp_path: Path, corrupt, file: str, pattern: str) -> None:
    folder = save_tiny_policy(tmp_path / "bc")
    assert load_policy(folder).act(np.zeros(46, dtype=np.float32)).shape == (2,)
    corrupt(folder)
    with pytest.raises(ValueError, match=pattern) as info:
        load_policy(folder)
    assert str(folder / file) in str(info.value)


@pytest.mark.parametrize(
    ("module", "name", "fields", "named"),
    [
        ("gail", "GAILConfig", {"n_steps": 10**9}, "n_steps"),
        ("gail", "GAILConfig", {"disc_batch_size": 10**12}, "disc_batch_size"),  # rng.integers(size=...)
        ("gail", "GAILConfig", {"n_epochs": 10**9}, "n_epochs"),
        ("air_gail", "AIRGAILConfig", {"max_negatives": 10**12}, "max_negatives"),
        ("air_gail", "AIRGAILConfig", {"augment_horizon": 10**9}, "augment_horizon"),
        ("mdn", "MDNConfig", {"components": 10**6}, "components"),
        ("gan", "GANConfig", {"noise_dim": 10**9}, "noise_dim"),
        ("gan", "GANConfig", {"disc_hidden": [64] * 100}, "disc_hidden"),
        ("bc", "BCConfig", {"epochs": 10**9}, "epochs"),
        ("bc", "BCConfig", {"hidden": [8.5]}, r"hidden\[0\]"),
    ],
)
def test_algorithm_configs_are_bounded(module: str, name: str, fields: dict, named: str) -> None:
    """Every size a --config JSON or a protocol sets, refused in the config itself (so also for protocols)."""
    import importlib

    config_class = getattr(importlib.import_module(f"hdsumo.agents.{module}"), name)
    config_class()  # the defaults pass
    with pytest.raises(ValueError, match=rf"^{named} must"):
        config_class(**fields)


def test_train_config_recordings_are_recording_ids() -> None:
    for bad in ((1000,), (7, 0), (True,), ("7",)):
        with pytest.raises(ValueError, match=r"train_recordings: not a recording id"):
            TrainConfig("bc", train_recordings=bad)
