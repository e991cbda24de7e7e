"""Built-in highD recordings: SUMO drives the traffic, this package writes it in the exact highD format.

A recording is defined by a :class:`RecordingPlan` (:mod:`.plan`), derived deterministically from its id
(which fixes the location and whether traffic is free-flowing or dense) and a seed (which fixes everything
random: the origin offset, the demand, the vehicles). :func:`synthesize_recording` then

1. draws the vehicles and their drivers (:mod:`.demand`: one vType per vehicle for its size, desired speed
   and headway, and its driver's own lane-changing and reaction time);
2. builds a highD-shaped network (one straight edge per direction, lanes on the plan's markings) with a
   long run-up and a run-out beyond the recorded window, so that insertion and lane choice settle unseen,
   and lets IDM + LC2013 with gradual lane changes drive the vehicles, sampling front bumpers at 25 Hz
   (:mod:`.traffic`);
3. turns the samples into highD columns with numpy (:mod:`.columns`: SUMO's constant-speed lane changes
   reshaped into S-curves, upper-left boxes in image axes, kinematics by finite differences, laneIds,
   neighbours, headways) and writes the three CSVs plus ``NN_highway.png`` (:mod:`.picture`).

Image axes as in highD: x to the right, y downwards; SUMO y = -image y (see ``docs/highd_format.md``).
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import hdsumo
from hdsumo.common.atomic import naming, write_text
from hdsumo.converters.highd import generator_file, write_recording
from hdsumo.data.synth.columns import compute_tracks, recording_meta
from hdsumo.data.synth.demand import Demand, generate_demand
from hdsumo.data.synth.picture import highway_image, write_png
from hdsumo.data.synth.plan import (
    DEFAULT_DURATION,
    FRAME_RATE,
    LOCATIONS,
    CongestionEvent,
    Location,
    RecordingPlan,
    default_seed,
    is_dense,
    location_of,
    recording_plan,
)
from hdsumo.data.synth.traffic import Samples, simulate

SYNTH_FORMAT_VERSION = 4
"""Bump when the generator's output changes, so that stale caches of built-in recordings are not reused.

2: tracksMeta's speed summaries as magnitudes, ``NN_highway.png`` at highD's scale (tracks as in 1).
3: ``NN_generator.json`` beside the files, saying what made them (tracks as in 1).
4: heterogeneous drivers (each vehicle its own IDM/LC2013 parameters and reaction time), S-shaped lane
   changes, a 1.6 km run-up: new tracks."""

__all__ = [
    "DEFAULT_DURATION", "FRAME_RATE", "LOCATIONS", "SYNTH_FORMAT_VERSION", "CongestionEvent", "Demand",
    "Location", "RecordingPlan", "Samples", "compute_tracks", "default_seed", "generate_demand",
    "highway_image", "is_dense", "location_of", "recording_meta", "recording_plan", "simulate",
    "synthesize_recording", "write_png",
]  # fmt: skip


def synthesize_recording(
    recording_id: int, out_dir: Path, duration: float | None = None, seed: int | None = None
) -> dict[str, Path]:
    """Simulate one recording and write ``NN_recordingMeta/tracksMeta/tracks.csv`` and ``NN_highway.png``.

    Args:
        recording_id: highD id; fixes the location and free/dense (see :func:`recording_plan`).
        out_dir: folder to write into (created if missing).
        duration: recorded length [s]; None: :data:`DEFAULT_DURATION`.
        seed: None: derived from the id; the same (id, seed, duration) gives byte-identical files.

    Returns:
        The three CSV files by kind, as :func:`hdsumo.converters.highd.recording_files`.
    """
    out_dir = Path(out_dir)
    plan = recording_plan(recording_id, duration, seed)
    demand = generate_demand(plan)
    with tempfile.TemporaryDirectory(prefix="hdsumo_synth_") as tmp:
        with naming(tmp):  # its SUMO files: a full temporary folder is named as the place that is full
            samples = simulate(plan, demand, Path(tmp))
    tracks_meta, tracks = compute_tracks(plan, demand, samples)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = write_recording(out_dir, recording_meta(plan, tracks_meta), tracks_meta, tracks)
    write_png(out_dir / f"{recording_id:02d}_highway.png", highway_image(plan))
    # last and whole (renamed into place): the built-in cache takes its presence for a complete recording
    record = generator_file(out_dir, recording_id)
    write_text(record, json.dumps(generator_record(plan), indent=2) + "\n")
    return files


def generator_record(plan: RecordingPlan) -> dict[str, str | int | float | bool]:
    """What made a synthetic recording (its ``NN_generator.json``; the converter copies it into the
    scenario, so a result on built-in data says which generator made its recordings)."""
    return {
        "generator": "hdsumo.data.synth",
        "version": SYNTH_FORMAT_VERSION,
        "hdsumo_version": hdsumo.__version__,
        "recording_id": plan.recording_id,
        "seed": plan.seed,
        "duration": plan.duration,
        "location_id": plan.location.id,
        "dense": plan.dense,
    }
