"""``hdsumo experiment``: protocol files, a whole study on tiny budgets, resume after an interruption, a
changed protocol refused; the shipped protocols load."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from conftest import REPO, first_recording_with
from hdsumo.converters.highd import load_recording
from hdsumo.study.experiment import run_experiment
from hdsumo.study.protocol import ProtocolError, load_protocol
from helpers import tiny_protocol, write_protocol


@pytest.mark.parametrize("name", ["yildirim2023", "yildirim2023-1seed", "demo"])
def test_shipped_protocols_load(name: str) -> None:
    full = load_protocol(REPO / "experiments" / f"{name}.toml")
    quick = load_protocol(REPO / "experiments" / f"{name}.toml", quick=True)
    assert not set(full.val_recordings) & set(full.test_recordings)
    assert len(quick.test_recordings) <= len(full.test_recordings)
    offline = [d for d in quick.drivers if d.algo in ("bc", "mdn-bc", "gan")]
    assert offline and all(d.config["epochs"] == 1 for d in offline)


def test_demo_protocol_trains_what_the_readme_says() -> None:
    # BC-MDN's learning rate is what keeps its seeds on the road (experiments/demo.toml says why)
    p = load_protocol(REPO / "experiments" / "demo.toml")
    budgets = {d.algo: d.config for d in p.drivers}
    assert budgets == {"mdn-bc": {"epochs": 24, "lr": 1e-4}, "bc": {"epochs": 8}}
    assert len(p.seeds) == 2 and p.traffic == ("replay", "reactive")
    readme = " ".join((REPO / "README.md").read_text().split())
    assert "trains mdn-bc (24 epochs at learning rate 1e-4) and bc (8 epochs) with two seeds each" in readme


def test_yildirim_protocol_is_the_papers() -> None:
    p = load_protocol(REPO / "experiments" / "yildirim2023.toml")
    assert len(p.train_recordings) == 15 and len(p.test_recordings) == 15 and len(p.seeds) == 3
    assert [d.label for d in p.drivers] == ["BC", "BC-MDN", "GAN", "GAIL", "AIR-GAIL"]
    assert p.action_type == "discrete" and p.expert_classes == ("Car",)
    values = p.reference["values"]
    assert values["GAIL"]["velocity"] == 122.90 and values["Human"]["lane_changes_per_driver"] == 0.17


def test_one_seed_protocol_is_the_papers_but_its_seeds() -> None:
    from dataclasses import asdict

    full = asdict(load_protocol(REPO / "experiments" / "yildirim2023.toml"))
    one = asdict(load_protocol(REPO / "experiments" / "yildirim2023-1seed.toml"))
    assert one.pop("seeds") == (0,) and full.pop("seeds") == (0, 1, 2)
    assert one.pop("name") != full.pop("name") and one == full


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ('name = "x"\ntrain_recordings = "1"\ntest_recordings = "2"\nval_recordings = "2"\n'
         '[[drivers]]\nlabel = "BC"\nalgo = "bc"\n', "val_recordings and test_recordings share"),
        ('name = "x"\ntrain_recordings = "1"\ntest_recordings = "2"\nwheels = 4\n'
         '[[drivers]]\nlabel = "BC"\nalgo = "bc"\n', "unknown keys.*wheels"),
        ('name = "x"\ntrain_recordings = "1"\ntest_recordings = "2"\n'
         '[[drivers]]\nlabel = "BC"\nalgo = "dagger"\n', "unknown algo"),
        ('name = "x"\ntrain_recordings = "1"\ntest_recordings = "2"\n'
         '[[drivers]]\nlabel = "BC"\nalgo = "bc"\nconfig = { epoch = 3 }\n', "unknown BCConfig field"),
        ('name = "x"\ntrain_recordings = "1"\ntest_recordings = "2"\n'
         '[[drivers]]\nlabel = "BC-s1"\nalgo = "bc"\n', "not ending in -sN"),
        ('name = "x"\ntrain_recordings = "1"\ntest_recordings = "2"\n[[drivers]]\nlabel = "BC"\nalgo = "bc"\n'
         '[reference.values.BC]\ncollisions = 3\n', "unknown rows"),
        ('name = "x"\ntrain_recordings = "1"\ntest_recordings = "2"\n', "at least one"),
        ('name = "x"\ntrain_recordings = "1"\ntest_recordings = "2"\nrollouts = 0\n'
         '[[drivers]]\nlabel = "BC"\nalgo = "bc"\n', r"rollouts: expected a whole number in 1\.\."),
        ("name = \n", "study.toml"),
    ],
)  # fmt: skip
def test_bad_protocols_are_named(tmp_path: Path, text: str, match: str) -> None:
    with pytest.raises(ProtocolError, match=match) as e:
        load_protocol(write_protocol(tmp_path, text))
    assert "study.toml" in str(e.value)


def test_runs_trained_side_by_side_equal_runs_trained_in_turn(highd_dir: Path, tmp_path: Path) -> None:
    """With two workers the offline runs train on two processes, one torch thread each: their policies and
    held-out figures are those of a study that trains them in turn on two threads, byte for byte (timings
    aside)."""
    text = tiny_protocol(first_recording_with(2))
    assert "workers = 1" in text
    kw = {"scenario_root": str(tmp_path / "nets"), "highd_dir": str(highd_dir)}

    class Stop(KeyboardInterrupt):
        pass

    def status(line: str) -> None:
        lines.append(line)
        if line.startswith("[4/5]"):
            raise Stop

    for name, workers in (("in-turn", 1), ("side-by-side", 2)):
        lines: list[str] = []
        changed = text.replace("workers = 1", f"workers = {workers}")
        protocol = load_protocol(write_protocol(tmp_path, changed))
        with pytest.raises(Stop):
            run_experiment(protocol, tmp_path / name, status=status, **kw)
    assert sum("on 2 local workers" in line for line in lines) == 4  # the second study used the pool
    runs = sorted(p.name for p in (tmp_path / "in-turn" / "runs").iterdir())
    assert runs == ["BC-s0", "BC-s1", "MDN-s0", "MDN-s1"]
    for run in runs:
        a, b = tmp_path / "in-turn" / "runs" / run, tmp_path / "side-by-side" / "runs" / run
        for name in ("weights.pt", "policy.json"):
            assert (a / name).read_bytes() == (b / name).read_bytes(), f"{run}/{name}"
        held_out = [json.loads((f / "validation.json").read_text()) for f in (a, b)]
        untimed = [{k: v for k, v in h.items() if not k.endswith("_seconds")} for h in held_out]
        assert untimed[0] == untimed[1] and "progress" in untimed[0], run


def test_stage_times_csv_reads_back_a_stage_named_with_a_comma() -> None:
    import io

    from hdsumo.study.experiment import StageTimes

    times = StageTimes()
    times.add("scenarios", 32, 114.8)
    times.add("train a, b", 3, 10.0)
    table = pd.read_csv(io.StringIO(times.csv()))
    assert table["stage"].tolist() == ["scenarios", "train a, b"]
    assert table["seconds"].tolist() == [114.8, 10.0]


def test_the_pool_takes_the_longest_runs_first(tmp_path: Path) -> None:
    """Pooled runs go longest first (budget_cost x budget, in BC epochs); a learner that states no cost
    goes before all, and equal costs keep the protocol's order."""
    from hdsumo.agents.train import TrainConfig
    from hdsumo.study.local_training import expected_cost, pool_order
    from hdsumo.study.ray_training import TrainJob

    def job(algo: str, label: str, **overrides: int) -> TrainJob:
        return TrainJob(TrainConfig(algo=algo), overrides, tmp_path / label)

    jobs = [job("bc", "BC-s0"), job("mdn-bc", "MDN-s0"), job("gan", "GAN-s0"), job("bc", "BC-s1"),
            job("catk-bc", "CATK-s0"), job("gan", "GAN-short", epochs=1)]  # fmt: skip
    assert expected_cost(jobs[0]) == 20.0  # BC's 20 epochs
    assert expected_cost(jobs[2]) == pytest.approx(38.0)  # GAN's 10 epochs at 3.8 BC epochs each
    order = [j.label for j in pool_order(jobs)]
    assert order == ["CATK-s0", "GAN-s0", "BC-s0", "BC-s1", "MDN-s0", "GAN-short"]

    from hdsumo.agents.bc import BCTrainer
    from hdsumo.study.local_training import training_cost

    class Variant(BCTrainer):  # a plugin's learner built on BC's, doing other work per epoch
        pass

    assert training_cost(BCTrainer, {"epochs": 3}) == 3.0
    assert training_cost(Variant, {}) == float("inf")  # BC's cost is not inherited


def test_study_runs_resumes_and_refuses_a_changed_protocol(highd_dir: Path, tmp_path: Path) -> None:
    test = first_recording_with(2)
    protocol = load_protocol(write_protocol(tmp_path, tiny_protocol(test)))
    out, nets = tmp_path / "study", tmp_path / "nets"
    kw = {"scenario_root": str(nets), "highd_dir": str(highd_dir)}

    class Stop(KeyboardInterrupt):
        pass

    def stop_at(prefix: str):
        lines: list[str] = []

        def status(line: str) -> None:
            lines.append(line)
            if line.startswith(prefix):
                raise Stop

        return status, lines

    # interrupted before the second run trains, then before the evaluation
    status, lines = stop_at("[3/5] train 2/4")
    with pytest.raises(Stop):
        run_experiment(protocol, out, status=status, **kw)
    assert (out / "runs" / "BC-s0" / "validation.json").is_file() and not (out / "runs" / "BC-s1").exists()
    status, lines = stop_at("[4/5]")
    with pytest.raises(Stop):
        run_experiment(protocol, out, status=status, **kw)
    assert (
        "[3/5] train 1/4 BC-s0: done before" in lines
        and "expert data" in lines[2]
        and "built before" in lines[2]
    )
    assert sum("done before" in line for line in lines) == 1  # only the first run was finished before
    weights = (out / "runs" / "BC-s0" / "weights.pt").read_bytes()

    status, lines = stop_at("never")
    files = run_experiment(protocol, out, status=status, **kw)
    assert sum(": done before" in line for line in lines) == 4  # every run trained before: none again
    # where this call's time went: the stages it ran, what each did, and their shares of the total
    times = pd.read_csv(out / "report" / "stage_times.csv").set_index("stage")
    assert files[-1] == out / "report" / "stage_times.csv"
    assert list(times.index) == [
        "scenarios", "expert data", "train", "evaluate replay", "Human over all vehicles", "report"
    ]  # fmt: skip
    assert times.loc["expert data", "runs"] == 0 and times.loc["train", "runs"] == 0  # done before
    ran = next(line for line in lines if line.startswith("[4/5] evaluate, replay traffic:") and "run" in line)
    assert f"{times.loc['evaluate replay', 'runs']} episodes run" in ran
    assert times["share"].sum() == pytest.approx(1.0, abs=1e-3) and (times["seconds"] >= 0).all()
    assert lines[-1].startswith("total") and lines[-1].rstrip().endswith("100%")
    assert (out / "runs" / "BC-s0" / "weights.pt").read_bytes() == weights
    report = (out / "report" / "report.md").read_text()
    assert "## The seed paper's Table 3" in report and "BC (2 seeds)" in report and "**11.43**" in report
    assert "stochastic acting: MDN-s0, MDN-s1" in report
    manifest = json.loads((out / "eval" / "replay" / "manifest.json").read_text())
    assert {p["label"]: p["deterministic"] for p in manifest["policies"]} == {
        "BC-s0": True, "BC-s1": True, "MDN-s0": False, "MDN-s1": False,
    }  # fmt: skip
    assert files[0] == out / "report" / "report.md"
    table3 = json.loads((out / "report" / "table3.json").read_text())["replay"]
    assert table3["drivers"] == {
        "Human": ["Human"], "Human (all vehicles)": ["Human (all vehicles)"],
        "BC": ["BC-s0", "BC-s1"], "MDN": ["MDN-s0", "MDN-s1"],
    }  # fmt: skip
    # every vehicle of both recordings (cars and trucks) with a decision step, its lane changes as its
    # tracksMeta says
    counted = pd.read_parquet(out / "expert" / "human_all_vehicles.parquet")
    for r in (7, test):
        meta = load_recording(highd_dir, r).tracks_meta.set_index("id")
        mine = counted[counted["recording"] == f"track_{r:02d}"].set_index("ego_id")
        assert sorted(mine.index) == sorted(meta.index[meta["numFrames"] > 5])
        assert (mine["lane_changes"] == meta.loc[mine.index, "numLaneChanges"]).all()
    per_driver = table3["rows"]["lane_changes_per_driver"]["values"]["Human (all vehicles)"]["value"]
    assert per_driver == pytest.approx(counted["lane_changes"].sum() / len(counted))
    assert "| Human | Human (all vehicles) | BC (2 seeds) | MDN (2 seeds) |" in report

    # a rerun of the finished study runs nothing
    status, lines = stop_at("never")
    run_experiment(protocol, out, status=status, **kw)
    assert any("0 episodes run" in line and "done before" in line for line in lines)

    one_seed = tiny_protocol(test).replace("seeds = [0, 1]", "seeds = [0]")
    changed = load_protocol(write_protocol(tmp_path, one_seed))
    with pytest.raises(ProtocolError, match=r"another protocol \(protocol\.seeds"):
        run_experiment(changed, out, status=lambda m: None, **kw)


@pytest.mark.slow
def test_cli_runs_the_paper_protocol_quick(tmp_path: Path) -> None:
    """The issue's command from a clean state: built-in recordings (20 s each here), all five learners."""
    out = tmp_path / "quick"
    cmd = [sys.executable, "-m", "hdsumo", "experiment", str(REPO / "experiments" / "yildirim2023.toml"),
           "--quick", "--out", str(out), "--scenario-root", str(tmp_path / "nets")]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=1200, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    report = (out / "report" / "report.md").read_text()
    header = next(line for line in report.splitlines() if line.startswith("| paper row |"))
    assert all(f"| {label} |" in header + " |" for label in ("BC", "BC-MDN", "GAN", "GAIL")), header
    assert header.endswith("| AIR-GAIL |"), header
    assert "**34.67**" in report and "not the result" in report
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert again.returncode == 0 and again.stderr.count("done before") >= 5, again.stderr[-3000:]


def test_rollouts_reach_the_evaluation_with_the_floor(highd_dir: Path, tmp_path: Path) -> None:
    from hdsumo.agents.constant import LABEL as FLOOR
    from hdsumo.eval.results import load_episodes

    test = first_recording_with(2)
    assert load_protocol(write_protocol(tmp_path, tiny_protocol(test))).rollouts == 1  # the default
    text = tiny_protocol(test).replace("seeds = [0, 1]", "seeds = [0]")
    text = text.replace("human_all_vehicles = true", "human_all_vehicles = false\nrollouts = 2")
    protocol = load_protocol(write_protocol(tmp_path, text))
    assert protocol.rollouts == 2
    out = tmp_path / "study"
    kw = dict(scenario_root=str(tmp_path / "nets"), highd_dir=str(highd_dir), status=lambda m: None)
    run_experiment(protocol, out, **kw)
    counts = load_episodes(out / "eval" / "replay").groupby("policy").size()
    # the sampling driver twice per ego, the deterministic one and the constant-velocity floor once
    assert counts["MDN-s0"] == 2 * counts["BC-s0"] and counts["BC-s0"] == counts[FLOOR] == counts["Human"]
    assert "## Realism" in (out / "report" / "report.md").read_text()
    # a study folder from before the key (no "rollouts" in protocol.json) is one of rollouts = 1
    saved = json.loads((out / "protocol.json").read_text())
    del saved["protocol"]["rollouts"]
    (out / "protocol.json").write_text(json.dumps(saved))
    with pytest.raises(ProtocolError, match="rollouts: 1 -> 2"):
        run_experiment(protocol, out, **kw)


def test_a_study_refuses_an_unknown_backend_before_any_stage(tmp_path: Path) -> None:
    protocol = load_protocol(write_protocol(tmp_path, tiny_protocol(first_recording_with(2))))
    with pytest.raises(ValueError, match="backend must be one of"):
        run_experiment(protocol, tmp_path / "study", backend="Ray", status=lambda m: None)
    assert not (tmp_path / "study").exists()
