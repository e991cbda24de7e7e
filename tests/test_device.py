"""``--device``: the one place that names a torch device, policies moved to one, weights that load on any,
and the command line refusing a bad device before any work."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from conftest import first_recording_with
from hdsumo.agents.common import ActionSpec, Normaliser, RunLogger, load_policy
from hdsumo.agents.nets import check_device, on_cpu, resolve_device, save_torch
from hdsumo.agents.train import TrainConfig, TrainingData, get_trainer
from hdsumo.data.dataset import ExpertDataset
from hdsumo.env import EnvConfig
from hdsumo.eval.evaluate import EvalConfig

CUDA = torch.cuda.is_available()
needs_cuda = pytest.mark.skipif(not CUDA, reason="torch sees no CUDA device here")
without_cuda = pytest.mark.skipif(CUDA, reason="this machine has CUDA: the refusal cannot happen")


@pytest.fixture(autouse=True)
def _one_thread():
    torch.set_num_threads(1)


def _data(device: str = "cpu", action_type: str = "continuous", n: int = 400) -> TrainingData:
    """Synthetic expert pairs (no SUMO: offline learners never open the environment)."""
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(n, 46)).astype(np.float32)
    actions = rng.normal(0, 0.5, size=(n, 2)).astype(np.float32)
    zeros = np.zeros(n)
    ds = ExpertDataset(
        obs, actions, zeros == 0, zeros.astype(np.int16), np.arange(n, dtype=np.int32),
        zeros.astype(np.int32), obs.mean(0), obs.std(0),
    )  # fmt: skip
    env = EnvConfig(scenarios=("track_07",), scenario_root=".", control=ActionSpec(action_type))
    return TrainingData(
        ds, ds, Normaliser.from_dataset(ds), ActionSpec(action_type), env, device=resolve_device(device)
    )


def _fit(algo: str, data: TrainingData, **fields):
    cls = get_trainer(algo)
    trainer = cls(cls.config_class(epochs=1, hidden=(16,), batch_size=128, **fields), data, RunLogger())
    trainer.fit(lambda: None)
    return trainer


def _tensors(obj) -> list[torch.Tensor]:
    if isinstance(obj, torch.Tensor):
        return [obj]
    if isinstance(obj, dict):
        return [t for v in obj.values() for t in _tensors(v)]
    if isinstance(obj, (list, tuple)):
        return [t for v in obj for t in _tensors(v)]
    return []


# ------------------------------------------------------------------------------------ resolve_device


def test_device_names_resolve_or_are_refused_by_name() -> None:
    assert resolve_device("cpu") == torch.device("cpu") == resolve_device(" CPU ")
    assert resolve_device("auto").type == ("cuda" if CUDA else "cpu")
    assert resolve_device(torch.device("meta")) == torch.device("meta")  # a torch.device passes as it is
    for bad in ("bogus", "gpu", "cuda:x", "cuda:", "", "mps"):
        with pytest.raises(ValueError, match=r"device must be auto, cpu, cuda or cuda:N"):
            resolve_device(bad)
    assert check_device("cuda:1") == "cuda:1"  # its form only: a config naming CUDA reads anywhere
    assert TrainConfig(algo="bc", device="cuda").device == "cuda"
    with pytest.raises(ValueError, match="device must be"):
        TrainConfig(algo="bc", device="bogus")
    with pytest.raises(ValueError, match="device must be"):
        EvalConfig(recordings=(7,), device="gpu")
    assert TrainConfig(algo="bc").device == EvalConfig(recordings=(7,)).device == "cpu"


@without_cuda
def test_cuda_without_cuda_is_a_clear_error() -> None:
    for name in ("cuda", "cuda:0"):
        with pytest.raises(ValueError, match=r"CUDA is not available to torch here.*'cpu', or 'auto'"):
            resolve_device(name)
    with pytest.raises(ValueError, match="CUDA is not available"):
        load_policy("/nonexistent/policy", device="cuda")  # refused before any file is read


@needs_cuda
def test_a_cuda_index_torch_does_not_have_is_refused() -> None:
    with pytest.raises(ValueError, match="CUDA device"):
        resolve_device(f"cuda:{torch.cuda.device_count()}")


# ------------------------------------------------------------------------------------ saving and loading


def test_saving_keeps_cpu_bytes_and_layer_metadata(tmp_path: Path) -> None:
    """A CPU state goes to torch.save untouched (a CPU run saves the bytes it always saved), and a state
    dict keeps the layer versions load_state_dict reads."""
    net = torch.nn.Sequential(torch.nn.Linear(3, 4), torch.nn.LayerNorm(4))
    opt = torch.optim.Adam(net.parameters())
    net(torch.ones(2, 3)).sum().backward()
    opt.step()
    state = {"net": net.state_dict(), "opt": opt.state_dict(), "rng": torch.get_rng_state(), "n": (1, [2])}
    assert on_cpu(state) is state
    save_torch(state, tmp_path / "a.pt")
    buffer = io.BytesIO()
    torch.save(state, buffer)  # as save_torch writes it: into memory, then the bytes whole
    assert (tmp_path / "a.pt").read_bytes() == buffer.getvalue()
    back = torch.load(tmp_path / "a.pt", weights_only=True)  # no map_location: CPU tensors as saved
    assert back["net"]._metadata == net.state_dict()._metadata
    assert all(t.device.type == "cpu" for t in _tensors(back))


@pytest.mark.parametrize(
    ("algo", "action_type", "fields"),
    [
        ("bc", "continuous", {}),
        ("bc", "discrete", {}),
        ("mdn-bc", "continuous", {}),
        ("gan", "continuous", {"variant": "wgan-gp"}),
    ],
)
def test_a_policy_moved_saved_and_loaded_acts_the_same(
    tmp_path: Path, algo: str, action_type: str, fields: dict
) -> None:
    trainer = _fit(algo, _data("cpu", action_type), **fields)
    policy = trainer.policy
    assert policy.to("cpu") is policy and policy.device == torch.device("cpu")
    policy.save(tmp_path)
    weights = torch.load(tmp_path / "weights.pt", weights_only=True)  # no map_location: as saved
    assert weights and all(t.device.type == "cpu" for t in weights.values())
    state = torch.load(trainer_state(trainer, tmp_path), weights_only=True)
    assert all(t.device.type == "cpu" for t in _tensors(state))

    back = load_policy(tmp_path, device="cpu")
    assert back.device == torch.device("cpu")
    assert all(p.device.type == "cpu" for p in back.net.parameters())
    obs = trainer.data.train.obs[:32]
    np.testing.assert_array_equal(back.act(obs), policy.act(obs))
    policy.seed(5)
    back.seed(5)
    np.testing.assert_array_equal(back.act(obs, deterministic=False), policy.act(obs, deterministic=False))

    # to() moves the network and tensor() the batches: onto meta, which every torch build has
    back.to(torch.device("meta"))
    assert back.device.type == "meta" and all(p.device.type == "meta" for p in back.net.parameters())
    assert back.tensor(back.normaliser(obs)).device.type == "meta"
    with pytest.raises(ValueError, match="device must be"):
        load_policy(tmp_path, device="bogus")


def trainer_state(trainer, folder: Path) -> Path:
    trainer.save_state(folder)
    return folder / "trainer_state.pt"


def test_a_policy_without_a_network_takes_a_device_too(tmp_path: Path) -> None:
    from hdsumo.agents.constant import ConstantVelocityPolicy

    policy = ConstantVelocityPolicy.create().save(tmp_path)
    back = load_policy(policy, device="auto")
    assert back.act(np.zeros(46, dtype=np.float32)).shape == (2,)
    with pytest.raises(ValueError, match="device must be"):
        back.to("gpu")


@needs_cuda
@pytest.mark.parametrize("algo", ["bc", "mdn-bc", "gan"])
def test_trained_on_cuda_saved_for_the_cpu(tmp_path: Path, algo: str) -> None:
    trainer = _fit(algo, _data("cuda"))
    assert all(p.device.type == "cuda" for p in trainer.policy.net.parameters())
    trainer.policy.save(tmp_path)
    buffer = io.BytesIO((tmp_path / "weights.pt").read_bytes())
    assert all(t.device.type == "cpu" for t in torch.load(buffer, weights_only=True).values())
    state = torch.load(trainer_state(trainer, tmp_path), weights_only=True)
    assert all(t.device.type == "cpu" for t in _tensors(state))
    cpu, cuda = load_policy(tmp_path), load_policy(tmp_path, device="cuda")
    obs = trainer.data.train.obs[:32]
    np.testing.assert_allclose(cpu.act(obs), cuda.act(obs), atol=1e-5)
    assert isinstance(cuda.act(obs), np.ndarray)


# ------------------------------------------------------------------------------------ the command line


def _hdsumo(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "hdsumo", *args], capture_output=True, text=True, timeout=300,
        env=os.environ | {"OMP_NUM_THREADS": "1"},
    )  # fmt: skip


def test_a_bad_device_is_refused_before_any_work(tmp_path: Path) -> None:
    out, results = tmp_path / "run", tmp_path / "results"
    bad = [("bogus", "device must be auto, cpu, cuda or cuda:N")]
    if not CUDA:
        bad.append(("cuda", "CUDA is not available"))
    for device, message in bad:
        res = _hdsumo("train", "--algo", "bc", "--device", device, "--out", str(out),
                      "--scenario-root", str(tmp_path / "nets"))  # fmt: skip
        assert res.returncode == 2, res.stderr
        assert "--device" in res.stderr and message in res.stderr and "Traceback" not in res.stderr
        assert "building expert data" not in res.stderr and not out.exists()
        res = _hdsumo("evaluate", "-r", "7", "--device", device, "--constant-velocity", "--out", str(results),
                      "--scenario-root", str(tmp_path / "nets"))  # fmt: skip
        assert res.returncode == 2, res.stderr
        assert "--device" in res.stderr and message in res.stderr and not results.exists()
        study = tmp_path / "study"
        res = _hdsumo("experiment", "demo", "--quick", "--device", device, "--out", str(study),
                      "--scenario-root", str(tmp_path / "nets"))  # fmt: skip
        assert res.returncode == 2, res.stderr
        assert "--device" in res.stderr and message in res.stderr and not study.exists()
    assert not (tmp_path / "nets").exists()


def test_device_cpu_trains_resumes_and_evaluates_through_the_cli(highd_dir: Path, tmp_path: Path) -> None:
    root, out = tmp_path / "nets", tmp_path / "bc"
    train = ["train", "--algo", "bc", "--highd-dir", str(highd_dir), "--scenario-root", str(root),
             "--train-recordings", "7", "--val-recordings", str(first_recording_with(2)), "--out", str(out),
             "--val-episodes", "0"]  # fmt: skip
    res = _hdsumo(*train, "--epochs", "1", "--device", "cpu")
    assert res.returncode == 0, res.stderr
    assert json.loads((out / "config.json").read_text())["run"]["device"] == "cpu"
    assert json.loads((out / "validation.json").read_text())["device"] == "cpu"
    # the device is the resuming machine's, not the one the run folder names
    res = _hdsumo(*train, "--epochs", "2", "--device", "auto", "--resume")
    assert res.returncode == 0, res.stderr
    assert json.loads((out / "config.json").read_text())["run"]["device"] == "auto"
    assert json.loads((out / "validation.json").read_text())["device"] == ("cuda" if CUDA else "cpu")

    results = tmp_path / "results"
    res = _hdsumo("evaluate", "-p", str(out), "-r", "7", "-n", "1", "--scenario-root", str(root),
                  "--out", str(results), "--device", "cpu")  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert "2 episodes run (0 failed)" in res.stdout  # Human and bc, one ego
    assert (results / "summary.csv").is_file()


@without_cuda
def test_evaluation_workers_load_their_policies_on_the_task_device(nets: Path, tmp_path: Path) -> None:
    """The device travels with the tasks and each worker resolves it: asked for CUDA where there is none
    (the driver checks only its form, as for Ray's nodes), every policy episode fails saying so, in the
    worker, while the recorded drivers still run."""
    from hdsumo.agents.bc import BCConfig, BCPolicy
    from hdsumo.env.observation import OBS_DIM
    from hdsumo.eval.evaluate import evaluate

    config = {"hidden": [8], "activation": BCConfig.activation, "obs_dim": OBS_DIM, "seed": 0}
    ones = np.ones(OBS_DIM, dtype=np.float32)
    folder = BCPolicy(config, Normaliser(0 * ones, ones), ActionSpec()).save(tmp_path / "bc")
    run = EvalConfig(policies=(str(folder),), recordings=(7,), egos_per_recording=2, scenario_root=str(nets),
                     workers=2, device="cuda")  # fmt: skip
    result = evaluate(run, tmp_path / "out")
    assert result.failed == 2 and {f["policy"] for f in result.failures} == {"bc"}
    assert all("CUDA is not available" in f["error"] for f in result.failures)
    assert (result.episodes["policy"] == "Human").sum() == 2
