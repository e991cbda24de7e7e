"""What the benchmarks share: full-size recordings generated once into a cache folder, and their scenarios."""

from __future__ import annotations

from pathlib import Path

from hdsumo.converters.highd import load_recording, recording_files
from hdsumo.converters.scenario import convert_recording
from hdsumo.data.synth import DEFAULT_DURATION, recording_plan, synthesize_recording
from hdsumo.datatypes.scenario import SCENARIO_FILE, Scenario, load_scenario, scenario_dir

BENCH_DIR = Path(".cache/bench-highd")


def pick_recording(dense: bool) -> int:
    """The first built-in recording id at a 3+3-lane location that is dense (or free-flowing)."""
    return next(
        rid
        for rid in range(1, 61)
        if recording_plan(rid).dense == dense and recording_plan(rid).location.lanes == (3, 3)
    )


def full_size_data(
    dense: bool, duration: float = DEFAULT_DURATION, root: Path = BENCH_DIR
) -> tuple[int, Path]:
    """(recording id, data folder) of a full-size recording, synthesised on first use."""
    rid = pick_recording(dense)
    data = root / f"{duration:g}s"
    if not recording_files(data, rid)["tracks"].is_file():
        synthesize_recording(rid, data, duration=duration)
    return rid, data


def full_size_scenario(dense: bool, duration: float = DEFAULT_DURATION, root: Path = BENCH_DIR) -> Scenario:
    """The converted scenario of :func:`full_size_data`, converted on first use."""
    rid, data = full_size_data(dense, duration, root)
    nets = root / f"{duration:g}s-nets"
    if not (scenario_dir(nets, rid) / SCENARIO_FILE).is_file():
        convert_recording(load_recording(data, rid), nets, force=True)
    return load_scenario(scenario_dir(nets, rid))
