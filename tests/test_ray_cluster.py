"""Beyond one machine: a real Ray cluster on this machine (every server on 127.0.0.1; a head node that runs
no tasks and two nodes of one CPU), whose workers get the policies and scenarios through Ray's object store
and send their episodes back, survive a worker process that dies and a node taken away, and build expert
data; the local pool builds the same expert data.

The folders an evaluation reads are moved away on the driver's side once they are shipped, so a task that
opened a driver path would fail.
"""

from __future__ import annotations

import importlib
import json
import os
import shutil
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from inspect import signature
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from conftest import EGOS, HardBrake, _config, _identity, _stable, first_recording_with
from hdsumo.agents.bc import BCConfig, BCTrainer
from hdsumo.agents.common import ActionSpec, register_policy
from hdsumo.agents.train import register_trainer
from hdsumo.cli import app
from hdsumo.converters.highd import load_recording
from hdsumo.converters.scenario import convert_recording
from hdsumo.data.backends import INPUTS_CACHE, files_key
from hdsumo.data.builtin import cache_root
from hdsumo.data.dataset import build_dataset
from hdsumo.datatypes.scenario import recording_name
from hdsumo.eval.evaluate import EvaluationError, evaluate
from hdsumo.eval.metrics import HUMAN
from hdsumo.eval.results import KEY, load_episodes
from helpers import descendants, listening, tiny_protocol, write_protocol


@register_policy
class DiesOnce(HardBrake):
    """:class:`HardBrake` whose worker process dies at its first step while the file ``config["marker"]``
    exists: the process that manages to remove it dies, so exactly one does. With ``config["always"]``
    every process that drives it dies."""

    algo = "test-dies-once"

    def _act(self, obs: np.ndarray, deterministic: bool) -> np.ndarray:
        if self.config.get("always"):
            os._exit(3)
        try:
            Path(self.config["marker"]).unlink()
        except FileNotFoundError:
            return super()._act(obs, deterministic)
        os._exit(3)


NODE = {"num_cpus": 1, "node_ip_address": "127.0.0.1"}  # every node of the test cluster


@register_policy
class StallsOnce(HardBrake):
    """:class:`HardBrake` whose first step, while the file ``config["marker"]`` exists, takes it (one
    process does), writes the id of the Ray node it runs on to ``config["where"]`` and stalls there, for the
    test to take that node away."""

    algo = "test-stalls-once"

    def _act(self, obs: np.ndarray, deterministic: bool) -> np.ndarray:
        marker = Path(self.config["marker"])
        try:
            marker.rename(marker.with_name(marker.name + ".taken"))
        except FileNotFoundError:
            return super()._act(obs, deterministic)
        import ray

        where = Path(self.config["where"])
        where.with_name(where.name + ".tmp").write_text(ray.get_runtime_context().get_node_id())
        where.with_name(where.name + ".tmp").rename(where)  # whole, when the test reads it
        time.sleep(600)
        raise AssertionError("the node of a stalled task was not taken away")


@pytest.fixture(scope="module")
def cluster() -> Iterator[Any]:
    """A Ray cluster on loopback: a head node that runs no tasks (the driver's) and two nodes of one CPU."""
    pytest.importorskip("ray")
    from ray.cluster_utils import Cluster

    mp = pytest.MonkeyPatch()
    # Ray looks its node IP up on the network unless clusters are "off": then it is 127.0.0.1, for this
    # process (read at call time) and for the processes it starts (read at their import)
    mp.setattr(importlib.import_module("ray._private.ray_constants"), "ENABLE_RAY_CLUSTER", False)
    mp.setenv("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
    # a node taken away is known dead within about a second, not Ray's default 30 s
    health = {"health_check_period_ms": 200, "health_check_failure_threshold": 5}
    head = NODE | {"num_cpus": 0, "include_dashboard": False, "_system_config": health}
    # no token: Ray would write one into ~/.ray (older Rays have neither the token nor the argument)
    no_token = {"enable_token_auth": False} if "enable_token_auth" in signature(Cluster).parameters else {}
    ray_cluster = Cluster(initialize_head=True, head_node_args=head, **no_token)
    try:
        for _ in range(2):
            ray_cluster.add_node(**NODE)
        ray_cluster.wait_for_nodes()
        addresses = listening(descendants(os.getpid()))
        mapped = [getattr(a, "ipv4_mapped", None) or a for a in addresses]
        assert addresses and all(a.is_loopback for a in mapped), addresses
        assert ray_cluster.address.startswith("127.0.0.1:")
        yield ray_cluster
    finally:
        ray_cluster.shutdown()
        mp.undo()


def _parts(out: Path) -> pd.DataFrame:
    """Every row of every part file, duplicates included."""
    tables = [pq.read_table(p) for p in sorted((out / "episodes").glob("part-*.parquet"))]
    return pa.concat_tables(tables, promote_options="permissive").to_pandas()


@pytest.mark.slow
def test_inputs_travel_and_episodes_come_back(
    cluster: Any,
    nets: Path,
    policies: dict[str, Path],  # noqa: F811 - the fixture imported above
    reference: pd.DataFrame,  # noqa: F811
    tmp_path: Path,
) -> None:
    mine = tmp_path / "mine"  # private copies: the session's folders are not to be moved
    shutil.copytree(nets / "track_07", mine / "nets" / "track_07")
    for name in ("replay", "brake"):
        shutil.copytree(policies[name], mine / "policies" / name)
    away = tmp_path / "away"

    def move_away() -> None:
        mine.rename(away)

    config = _config(mine / "nets", [mine / "policies" / "replay", mine / "policies" / "brake"],
                     workers=2, batch_size=1, backend="ray", ray_address=cluster.address)  # fmt: skip
    out = tmp_path / "ray"
    result = evaluate(config, out, on_inputs_shipped=move_away)
    assert not mine.exists() and (away / "nets" / "track_07").is_dir()  # gone for the whole run
    assert result.failed == 0 and result.ran == 3 * EGOS and result.retried == 0
    pd.testing.assert_frame_equal(_stable(result.episodes), _stable(reference))
    assert not list((out / "episodes").glob("journal-*"))  # the driver wrote finished parts only
    assert len(_parts(out)) == 3 * EGOS
    # the nodes' cache holds each folder under the key of its fingerprints in the manifest
    manifest = json.loads((out / "manifest.json").read_text())
    keys = {files_key("track_07", manifest["scenarios"]["track_07"])}
    keys |= {files_key(p["label"], p["files"]) for p in manifest["policies"]}
    cached = cache_root() / INPUTS_CACHE
    assert keys <= {p.name for p in cached.iterdir()}
    assert (cached / files_key("brake", manifest["policies"][1]["files"]) / "brake" / "policy.json").is_file()
    away.rename(mine)  # back, for the driver to check them: a rerun resumes as locally, with nothing to do
    again = evaluate(config, out)
    assert again.ran == 0 and again.skipped == 3 * EGOS


@pytest.mark.slow
def test_an_interrupted_ray_run_resumes(
    cluster: Any,
    nets: Path,
    policies: dict[str, Path],  # noqa: F811
    reference: pd.DataFrame,  # noqa: F811
    tmp_path: Path,
) -> None:
    config = _config(nets, [policies["replay"], policies["brake"]], batch_size=1, backend="ray",
                     ray_address=cluster.address)  # fmt: skip
    out = tmp_path / "ray"

    def interrupt(n: int, total: int) -> None:
        raise KeyboardInterrupt  # after the first task: the others are cancelled, unsaved

    with pytest.raises(KeyboardInterrupt):
        evaluate(config, out, on_progress=interrupt)
    first = len(load_episodes(out))
    assert 1 <= first < 3 * EGOS
    result = evaluate(config, out)
    assert result.skipped == first and result.ran == 3 * EGOS - first
    pd.testing.assert_frame_equal(_stable(result.episodes), _stable(reference))


@pytest.mark.slow
def test_a_lost_worker_is_retried(cluster: Any, nets: Path, tmp_path: Path) -> None:
    marker = tmp_path / "die-armed"
    marker.touch()
    dies = DiesOnce({"marker": str(marker)}, _identity(), ActionSpec()).save(tmp_path / "dies")
    config = _config(nets, [dies], workers=2, batch_size=2, backend="ray", ray_address=cluster.address)
    retries: list[str] = []
    out = tmp_path / "ray"
    result = evaluate(config, out, on_retry=retries.append)
    assert not marker.exists(), "no worker died"
    assert result.retried == 1 and len(retries) == 1, retries
    assert "WorkerCrashedError" in retries[0] and "track_07: dies ego" in retries[0]
    assert result.failed == 0 and result.ran == 2 * EGOS
    rows = _parts(out)  # every episode exactly once
    assert len(rows) == 2 * EGOS and not rows.duplicated(list(KEY[:3])).any()
    clean = evaluate(_config(nets, [dies]), tmp_path / "clean")  # marker gone: an uninterrupted local run
    pd.testing.assert_frame_equal(_stable(result.episodes), _stable(clean.episodes))

    marker.touch()  # the command line shows the retry and counts it
    args = ["evaluate", "-p", str(dies), "-r", "7", "-n", "2", "--scenario-root", str(nets),
            "--backend", "ray", "--ray-address", cluster.address, "--out", str(tmp_path / "cli")]  # fmt: skip
    run = CliRunner().invoke(app, args)
    assert run.exit_code == 0, run.output
    assert "retry: track_07: dies ego" in run.output and "1 Ray task(s) retried" in run.output
    assert "4 episodes run (0 failed)" in run.output


@pytest.mark.slow
def test_a_lost_node_is_retried(cluster: Any, nets: Path, tmp_path: Path) -> None:
    import ray

    marker, where = tmp_path / "stall-armed", tmp_path / "stalled-on"
    marker.touch()
    stalls = StallsOnce({"marker": str(marker), "where": str(where)}, _identity(), ActionSpec())
    config = _config(nets, [stalls.save(tmp_path / "stalls")], workers=2, batch_size=2, backend="ray",
                     ray_address=cluster.address)  # fmt: skip
    retries: list[str] = []
    ray.init(address=cluster.address, log_to_driver=False)  # here: the evaluation runs in a thread
    try:
        with ThreadPoolExecutor(1) as pool:
            running = pool.submit(evaluate, config, tmp_path / "ray", on_retry=retries.append)
            deadline = time.monotonic() + 120
            while not where.exists():
                assert not running.done(), running.result()
                assert time.monotonic() < deadline, "no task stalled"
                time.sleep(0.05)
            (node,) = [n for n in cluster.worker_nodes if n.node_id == where.read_text()]
            cluster.remove_node(node)  # the node and the stalled task's worker with it
            result = running.result(timeout=300)
    finally:
        ray.shutdown()
        cluster.add_node(**NODE)  # two nodes again
    assert result.retried == 1 and len(retries) == 1 and "track_07: stalls ego" in retries[0], retries
    assert "lost (NodeDiedError)" in retries[0] or "lost (WorkerCrashedError)" in retries[0]
    assert result.failed == 0 and result.ran == 2 * EGOS
    rows = _parts(tmp_path / "ray")  # every episode exactly once
    assert len(rows) == 2 * EGOS and not rows.duplicated(list(KEY[:3])).any()
    clean = evaluate(_config(nets, [tmp_path / "stalls"]), tmp_path / "clean")  # marker taken: no stall
    pd.testing.assert_frame_equal(_stable(result.episodes), _stable(clean.episodes))


@pytest.mark.slow
def test_a_task_lost_on_every_try_is_named(cluster: Any, nets: Path, tmp_path: Path) -> None:
    dies = DiesOnce({"always": True}, _identity(), ActionSpec()).save(tmp_path / "dies")
    config = _config(nets, [dies], egos_per_recording=1, backend="ray", ray_address=cluster.address)
    out = tmp_path / "ray"
    retries: list[str] = []
    with pytest.raises(EvaluationError, match=r"track_07: dies ego \d+ \(lost 4 times, last: WorkerCrashed"):
        evaluate(config, out, on_retry=retries.append)
    assert len(retries) == 3
    assert list(_parts(out)["policy"]) == [HUMAN]  # the task that ran is saved: a rerun resumes from it


@pytest.fixture(scope="module")
def two_recordings(
    highd_dir: Path, nets: Path, tmp_path_factory: pytest.TempPathFactory
) -> tuple[Path, list]:
    """A scenario root with track_07 and the 2+2-lane recording, and both names, the 2+2 one first."""
    root = tmp_path_factory.mktemp("two_nets")
    shutil.copytree(nets / "track_07", root / "track_07")
    other = first_recording_with(2)
    convert_recording(load_recording(highd_dir, other), root)
    return root, [recording_name(other), "track_07"]


def _same_dataset(a, b) -> None:
    for name in ("obs", "actions", "episode_starts", "recording", "vehicle", "frame", "obs_mean", "obs_std"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_expert_data_on_a_local_pool_is_the_serial_data(two_recordings: tuple[Path, list]) -> None:
    root, names = two_recordings
    serial = build_dataset(names, root=root)
    assert len(np.unique(serial.recording)) == 2 and serial.recording[0] != 7  # in the order given
    _same_dataset(build_dataset(names, root=root, workers=2), serial)


@pytest.mark.slow
def test_expert_data_on_ray_is_the_serial_data(
    cluster: Any, two_recordings: tuple[Path, list], tmp_path: Path
) -> None:
    root, names = two_recordings
    serial = build_dataset(names, root=root)
    _same_dataset(build_dataset(names, root=root, backend="ray", ray_address=cluster.address), serial)


@dataclass(frozen=True)
class DiesConfig(BCConfig):
    marker: str = ""  # while this file exists, the process that removes it dies after its 2nd checkpoint
    starts: str = ""  # each attempt appends the epoch it starts from to this file


@register_trainer
class DiesAfterCheckpoint(BCTrainer):
    """BC whose worker process dies right after its second checkpoint (once: see :class:`DiesConfig`)."""

    algo = "test-bc-dies"
    config_class = DiesConfig

    def fit(self, checkpoint) -> None:
        with open(self.config.starts, "a") as f:
            f.write(f"{self.progress}\n")

        def checkpoint_then_die() -> None:
            checkpoint()
            if self.progress == 2 and self.config.marker:
                try:
                    Path(self.config.marker).unlink()
                except FileNotFoundError:
                    return
                os._exit(3)

        super().fit(checkpoint_then_die)


@pytest.mark.slow
def test_a_training_job_lost_on_the_cluster_resumes_from_its_checkpoint(
    cluster: Any, two_recordings: tuple[Path, list], tmp_path: Path
) -> None:
    """A job whose worker dies after its 2nd epoch's checkpoint runs again from it, on inputs shipped
    before (the driver's scenarios are moved away at the retry), and ends as an uninterrupted run."""
    import torch

    from hdsumo.agents.train import TrainConfig, expert_data, run_training
    from hdsumo.study.ray_training import TrainJob, train_on_ray

    root = tmp_path / "nets"
    shutil.copytree(two_recordings[0], root)
    other, _ = two_recordings[1]
    cfg = TrainConfig("test-bc-dies", train_recordings=(7,), val_recordings=(int(other[-2:]),),
                      scenario_root=str(root), val_episodes=2, threads=1)  # fmt: skip
    expert = expert_data(cfg)
    marker = tmp_path / "die-armed"
    marker.touch()
    starts = tmp_path / "starts"
    fields = {"epochs": 4, "hidden": (32,), "batch_size": 256, "marker": str(marker), "starts": str(starts)}
    job = TrainJob(cfg, fields, tmp_path / "study" / "runs" / "BC-s0")
    lines: list[str] = []

    def status(line: str) -> None:  # called at the retry: the inputs were shipped before
        lines.append(line)
        root.rename(tmp_path / "moved")

    done = list(train_on_ray([job], expert, workers=2, address=cluster.address, status=status))
    assert not marker.exists(), "no worker died"
    assert (
        len(lines) == 1 and "BC-s0: lost (WorkerCrashedError), retry 1/3 from its last checkpoint" in lines[0]
    )
    assert starts.read_text().split() == ["0", "2"]  # the retry went on from epoch 2
    assert [j for j, _ in done] == [job]
    (summary,) = [s for _, s in done]
    assert summary["progress"] == {"epochs": 4} and summary["closed_loop"]["episodes"] == 2
    assert json.loads((job.out / "validation.json").read_text()) == summary
    assert (job.out / "trainer_state.pt").is_file() and (job.out / "policy.json").is_file()

    (tmp_path / "moved").rename(root)  # the same run here, never interrupted: the same network
    local = tmp_path / "local"
    run_training(cfg, fields, local, status=lambda m: None, expert=expert)
    ray_w = torch.load(job.out / "weights.pt", weights_only=True)
    local_w = torch.load(local / "weights.pt", weights_only=True)
    assert ray_w.keys() == local_w.keys()
    for name in ray_w:
        torch.testing.assert_close(ray_w[name], local_w[name], rtol=0, atol=0, msg=name)


@pytest.mark.slow
def test_a_study_trains_and_evaluates_on_the_cluster(cluster: Any, highd_dir: Path, tmp_path: Path) -> None:
    from hdsumo.study.experiment import run_experiment
    from hdsumo.study.protocol import load_protocol

    test = first_recording_with(2)
    protocol = load_protocol(write_protocol(tmp_path, tiny_protocol(test)))
    out, lines = tmp_path / "study", []
    run_experiment(protocol, out, scenario_root=str(tmp_path / "nets"), highd_dir=str(highd_dir),
                   status=lines.append, backend="ray", ray_address=cluster.address)  # fmt: skip
    on_ray = [line for line in lines if line.startswith("[3/5] train") and line.endswith("on Ray ...")]
    assert len(on_ray) == 4, lines
    for label in ("BC-s0", "BC-s1", "MDN-s0", "MDN-s1"):
        assert (out / "runs" / label / "validation.json").is_file(), label
    episodes = load_episodes(out / "eval" / "replay")
    assert sorted(episodes["policy"].unique()) == ["BC-s0", "BC-s1", HUMAN, "MDN-s0", "MDN-s1"]
    assert len(episodes) == 5 * 2 and (out / "report" / "report.md").is_file()
