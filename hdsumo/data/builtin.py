"""The built-in recordings: synthetic highD-format recordings generated on first use into a cache folder.

They stand in for the licensed highD data, so that every command works offline on a fresh machine. The cache
lives in ``$HDSUMO_CACHE_DIR`` (default ``~/.cache/hdsumo``), one folder per generator version and duration;
``$HDSUMO_BUILTIN_DURATION`` [s] shortens or lengthens them (default :data:`BUILTIN_DURATION`).
"""

from __future__ import annotations

import fcntl
import os
import re
import sys
from collections.abc import Iterable
from pathlib import Path

from hdsumo.common.paths import SCENARIO_ROOT, finite_json
from hdsumo.converters.highd import (
    ENV_HIGHD_DIR,
    generator_file,
    load_recording,
    recording_files,
    resolve_data_dir,
)
from hdsumo.converters.scenario import convert_recording
from hdsumo.data.synth import SYNTH_FORMAT_VERSION, synthesize_recording
from hdsumo.data.synth.plan import check_duration
from hdsumo.datatypes.scenario import SCENARIO_FILE, Scenario, load_scenario, scenario_dir

BUILTIN_DURATION = 300.0
"""Length of a built-in recording [s]: short enough to generate in seconds, long enough to train on."""


def cache_root() -> Path:
    return Path(os.environ.get("HDSUMO_CACHE_DIR") or Path.home() / ".cache" / "hdsumo").expanduser()


def builtin_duration() -> float:
    raw = os.environ.get("HDSUMO_BUILTIN_DURATION")
    if not raw:
        return BUILTIN_DURATION
    try:
        return check_duration(raw)
    except ValueError as err:
        raise ValueError(f"HDSUMO_BUILTIN_DURATION: {err}") from None


def builtin_data_dir(recording_ids: Iterable[int]) -> Path:
    """The cache's data folder, with the given built-in recordings generated if they are not there yet."""
    duration = builtin_duration()
    data_dir = cache_root() / f"highd-synth-v{SYNTH_FORMAT_VERSION}-{duration:g}s" / "data"
    data_dir.mkdir(parents=True, exist_ok=True)
    # A lock, so that parallel workers asking for the same recording generate it once.
    with (data_dir / ".lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        for rid in recording_ids:
            if not all(
                p.is_file() for p in (*recording_files(data_dir, rid).values(), generator_file(data_dir, rid))
            ):
                synthesize_recording(rid, data_dir, duration=duration)
    return data_dir


def highd_data_dir(source: str | Path | None, recording_id: int) -> Path:
    """The folder to read a recording from: ``source``, else ``$HDSUMO_HIGHD_DIR``
    (:func:`hdsumo.converters.highd.resolve_data_dir`), else the built-in recordings' cache folder, with
    the recording generated if needed and a one-line notice on stderr."""
    data_dir = resolve_data_dir(source)
    if data_dir is None:
        data_dir = builtin_data_dir([recording_id])
        print(f"hdsumo: no --highd-dir or ${ENV_HIGHD_DIR} given; using built-in recording "
              f"{recording_id:02d} from {data_dir}", file=sys.stderr)  # fmt: skip
    return data_dir


def ensure_scenarios(
    recording_ids: list[int], highd_dir: Path | str | None = None, root: Path | str = SCENARIO_ROOT
) -> list[Scenario]:
    """Load the scenarios of the given recordings, converting those not converted yet under ``root``, and
    again those converted from another version of the built-in recordings when the built-in ones are used.

    ``highd_dir`` as for :func:`highd_data_dir` (None: ``$HDSUMO_HIGHD_DIR``, else the
    built-in recordings).
    """
    builtin = highd_dir is None and not os.environ.get(ENV_HIGHD_DIR)
    out = []
    for rid in recording_ids:
        folder = scenario_dir(Path(root), rid)
        stale = builtin and older_builtin_version(folder)
        if stale:
            print(f"hdsumo: {folder} was converted from version {stale} of the built-in recordings; "
                  f"converting version {SYNTH_FORMAT_VERSION}", file=sys.stderr)  # fmt: skip
        if stale or not (folder / SCENARIO_FILE).is_file():
            recording = load_recording(highd_data_dir(highd_dir, rid), rid)
            convert_recording(recording, root, force=folder.exists())
        out.append(load_scenario(folder))
    return out


def older_builtin_version(folder: Path) -> int | None:
    """The generator version of a scenario converted from another version of the built-in recordings
    (None if it is current, real data, or not converted): its trajectories are not today's built-ins'."""
    try:
        info = finite_json((folder / SCENARIO_FILE).read_text())
        generator, source = info.get("generator"), info.get("source")
    except (OSError, ValueError, AttributeError):
        return None  # not converted, or unreadable: load_scenario says what is wrong
    if not isinstance(source, dict):
        source = {}
    if isinstance(generator, dict):
        version = generator.get("version") if generator.get("generator") == "hdsumo.data.synth" else None
    else:  # converted before the generator recorded itself (version 3): its cache folder's name says
        found = [re.search(r"highd-synth-v(\d+)-", str(path)) for path in source.values()]
        version = int(found[0].group(1)) if found and found[0] else None
    return version if isinstance(version, int) and version != SYNTH_FORMAT_VERSION else None
