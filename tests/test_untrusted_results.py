"""Results folders travel between people: nothing they hold decides which code runs, and a report prints
only what their manifest declares, escaped, from JSON with finite numbers only."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import HardBrake, _config, _identity
from hdsumo.agents.common import ActionSpec
from hdsumo.common.errors import ResultsError
from hdsumo.common.paths import finite_json
from hdsumo.converters.highd import HighDFormatError, generator_file, load_recording
from hdsumo.datatypes.scenario import SCENARIO_FILE, ScenarioError, load_scenario
from hdsumo.eval.evaluate import evaluate
from hdsumo.eval.metrics import HUMAN
from hdsumo.eval.results import MANIFEST
from hdsumo.study.report import ReportError, write_report


def _brake(folder: Path, **config) -> Path:
    return HardBrake(config, _identity(), ActionSpec()).save(folder)


def test_a_manifest_naming_a_module_is_refused_and_nothing_is_imported(nets: Path, tmp_path: Path) -> None:
    from hdsumo.agents.constant import ConstantVelocityPolicy
    from hdsumo.study.videos import write_videos

    first, second = (ConstantVelocityPolicy.create(5).save(tmp_path / n) for n in ("cv", "cv2"))
    out = tmp_path / "downloaded"
    evaluate(_config(nets, [first], egos_per_recording=1), out)
    manifest = json.loads((out / MANIFEST).read_text())
    assert all("module" not in p for p in manifest["policies"])  # nothing written names code
    # a results folder as a sender could ship it: a module of its own, and a manifest naming it
    marker = tmp_path / "it-ran"
    (out / "shipped.py").write_text(f"open({str(marker)!r}, 'w').close()\n")
    manifest["policies"][0]["module"] = "shipped"
    (out / MANIFEST).write_text(json.dumps(manifest))
    args = ["evaluate", "-p", str(second), "-r", "7", "-n", "1", "--scenario-root", str(nets)]
    res = subprocess.run(  # a rerun keeps the folder's other policies, and films them
        [sys.executable, "-m", "hdsumo", *args, "--out", str(out), "--videos", "1"],
        capture_output=True, text=True, timeout=240, env=os.environ | {"PYTHONPATH": str(out)},
    )  # fmt: skip
    assert res.returncode == 2, res.stderr
    assert f"{out / MANIFEST}: policy 'cv' names a module to import" in res.stderr, res.stderr
    assert "Traceback" not in res.stderr
    with pytest.raises(ResultsError, match="names a module to import"):
        write_videos(out, 1)
    with pytest.raises(ReportError, match="names a module to import"):
        write_report([out], tmp_path / "report")
    assert not marker.exists() and "shipped" not in sys.modules


def test_workers_import_only_what_this_process_registered() -> None:
    from hdsumo.agents.registry import POLICIES, registered_here

    POLICIES.resolve("bc")  # a built-in, imported: workers find it through the registry's table
    modules = registered_here()
    assert "conftest" in modules  # the test policies registered in this process
    assert not any(m.startswith("hdsumo.") for m in modules), modules


def test_a_report_shows_only_what_the_manifest_declares(nets: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    evaluate(_config(nets, [_brake(tmp_path / "brake")], egos_per_recording=1), out)
    part = next((out / "episodes").glob("part-*.parquet"))
    row = pd.read_parquet(part).iloc[0].to_dict()
    row = {k: v.tolist() if hasattr(v, "tolist") else v for k, v in row.items()}
    journal = out / "episodes" / "journal-extra.jsonl"
    for field, value in (("policy", "intruder"), ("recording", "track_99")):
        journal.write_text(json.dumps(row | {field: value}, default=str) + "\n")
        with pytest.raises(ReportError, match=rf"journal-extra\.jsonl: episodes of {field} \['"):
            write_report([out], tmp_path / "report")
        assert not (tmp_path / "report" / "report.md").exists()
    journal.unlink()
    assert (write_report([out], tmp_path / "report")[0]).is_file()


def test_what_files_say_is_escaped_in_the_report(nets: Path, tmp_path: Path) -> None:
    root = tmp_path / "nets"
    shutil.copytree(nets / "track_07", root / "track_07")
    info = json.loads((root / "track_07" / SCENARIO_FILE).read_text())
    info["generator"] = {"generator": "<script>alert(1)</script>", "version": "[x](javascript:y)"}
    (root / "track_07" / SCENARIO_FILE).write_text(json.dumps(info))
    policy = _brake(tmp_path / "a|b<img src=x>")  # a folder name is any text: it becomes the label
    out = tmp_path / "out"
    evaluate(_config(root, [policy], egos_per_recording=1), out)
    md = (write_report([out], tmp_path / "report")[0]).read_text()
    assert "<script>" not in md and "<img" not in md and "[x](javascript" not in md
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in md and r"\[x\](javascript:y)" in md
    assert r"| metric | unit | Human | a\|b&lt;img src=x&gt; |" in md


def test_json_with_non_finite_numbers_is_refused(recording_copy, scenario_copy_root: Path) -> None:
    for text in ('{"v": NaN}', '{"v": Infinity}', '{"v": -Infinity}', '{"v": 1e999}'):
        with pytest.raises(ValueError, match="not a finite number"):
            finite_json(text)
    assert finite_json('{"v": 1.5e3, "n": null}') == {"v": 1500.0, "n": None}
    folder, _ = recording_copy()
    generator_file(folder, 7).write_text('{"generator": "x", "version": NaN}')
    with pytest.raises(HighDFormatError, match="07_generator.json.*not a finite number"):
        load_recording(folder, 7)
    scenario = scenario_copy_root / "track_07"
    text = (scenario / SCENARIO_FILE).read_text()
    (scenario / SCENARIO_FILE).write_text(text.replace("{", '{"x": Infinity, ', 1))
    with pytest.raises(ScenarioError, match="scenario.json: missing or corrupt.*not a finite number"):
        load_scenario(scenario)
    from hdsumo.agents.common import Normaliser, load_policy
    from hdsumo.env.observation import OBS_DIM

    nan = Normaliser(np.zeros(OBS_DIM, np.float32), np.full(OBS_DIM, np.nan, np.float32))
    policy = HardBrake({}, nan, ActionSpec()).save(scenario_copy_root / "nan-policy")
    with pytest.raises(ValueError, match=r"policy\.json: not valid JSON \(NaN is not a finite number"):
        load_policy(policy)


@pytest.fixture
def scenario_copy_root(nets: Path, tmp_path: Path) -> Path:
    root = tmp_path / "scenarios"
    shutil.copytree(nets / "track_07", root / "track_07")
    return root


def test_one_label_from_two_studies_is_told_apart_by_its_study(nets: Path, tmp_path: Path) -> None:
    evaluations = []
    for study, config in (("study-a", {}), ("study-b", {"other": 1})):  # two policies, one label
        policy = _brake(tmp_path / study / "runs" / "BC-s0", **config)
        evaluations.append(tmp_path / study / "eval" / "replay")
        evaluate(_config(nets, [policy], egos_per_recording=1), evaluations[-1])
    files = write_report(evaluations, tmp_path / "report")
    table = pd.read_csv(tmp_path / "report" / "comparison.csv", index_col="metric")
    assert list(table.columns) == ["unit", HUMAN, "BC-s0", "BC-s0 (study-b/eval/replay)"]
    md = files[0].read_text()
    assert "### study-a/eval/replay: traffic replay" in md and "### study-b/eval/replay: traffic replay" in md
    pngs = {f.name for f in files if f.name.startswith("table3_")}
    assert pngs == {"table3_study-a_eval_replay.png", "table3_study-b_eval_replay.png"}
    assert set(json.loads((tmp_path / "report" / "table3.json").read_text())) == {
        "study-a/eval/replay", "study-b/eval/replay"
    }  # fmt: skip


def test_manifest_labels_are_folder_names_of_their_own(nets: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    evaluate(_config(nets, [_brake(tmp_path / "brake")], egos_per_recording=1), out)
    manifest = json.loads((out / MANIFEST).read_text())
    for label in (HUMAN, "../../../tmp/x", "", "brake-twice"):
        policies = [p | {"label": label} for p in manifest["policies"]]
        if label == "brake-twice":
            policies = [policies[0], policies[0]]
        (out / MANIFEST).write_text(json.dumps(manifest | {"policies": policies}))
        with pytest.raises(ReportError, match="is not a folder name of its own"):
            write_report([out], tmp_path / "report")


def test_a_policy_that_cannot_drive_is_refused_at_load(tmp_path: Path) -> None:
    from hdsumo.agents.common import Normaliser, load_policy
    from hdsumo.env.observation import OBS_DIM

    mean = np.zeros(OBS_DIM, np.float32)
    for std in (0.0, -1.0):  # every observation NaN, or mirrored
        folder = HardBrake({}, Normaliser(mean, np.full(OBS_DIM, std, np.float32)), ActionSpec()).save(
            tmp_path / f"std{std}"
        )
        with pytest.raises(ValueError, match=r"policy\.json: normaliser: .* every std a positive number"):
            load_policy(folder)
    folder = _brake(tmp_path / "fast")
    meta = json.loads((folder / "policy.json").read_text())
    meta["action_spec"]["max_acc_lon"] = 1e300  # an action range no car has
    (folder / "policy.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match=r"policy\.json: max_acc_lon and max_acc_lat must be positive"):
        load_policy(folder)
