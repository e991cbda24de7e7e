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
from dataclasses import dataclass
from pathlib import Path

from hdsumo.common.paths import SCENARIO_ROOT, cache_root, finite_json
from hdsumo.converters.highd import (
    ENV_HIGHD_DIR,
    generator_file,
    load_recording,
    recording_files,
    resolve_data_dir,
)
from hdsumo.converters.scenario import convert_recording
from hdsumo.data.synth import SYNTH_FORMAT_VERSION, synthesize_recording
from hdsumo.data.synth.plan import check_duration, is_dense
from hdsumo.datatypes.scenario import SCENARIO_FILE, Scenario, load_scenario, scenario_dir

BUILTIN_DURATION = 300.0
"""Length of a built-in recording [s]: short enough to generate in seconds, long enough to train on."""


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
    for rid in recording_ids:
        # A lock per recording: parallel workers asking for the same one generate it once, and different
        # ones at the same time.
        with (data_dir / f".{rid:02d}.lock").open("w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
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
    recording_ids: list[int],
    highd_dir: Path | str | None = None,
    root: Path | str = SCENARIO_ROOT,
    workers: int = 1,
) -> list[Scenario]:
    """Load the scenarios of the given recordings, converting those not converted yet under ``root``, and
    again those converted from another version of the built-in recordings when the built-in ones are used.

    ``highd_dir`` as for :func:`highd_data_dir` (None: ``$HDSUMO_HIGHD_DIR``, else the
    built-in recordings). ``workers`` > 1: the recordings to generate or convert are prepared on that many
    local processes (each one's files are its own, so the result is the same).
    """
    builtin = highd_dir is None and not os.environ.get(ENV_HIGHD_DIR)
    todo = [rid for rid in recording_ids if _needs_conversion(scenario_dir(Path(root), rid), builtin)]
    if workers > 1 and len(todo) > 1:
        from hdsumo.data.backends import local_pool

        # Dense built-in recordings take about three times as long: they go first, so that no worker is
        # left with one at the end.
        todo.sort(key=lambda rid: builtin and not is_dense(rid))
        source = None if highd_dir is None else str(highd_dir)
        settings = tuple((name, os.environ.get(name)) for name in _SETTINGS)
        jobs = [_Preparation(rid, source, str(root), settings) for rid in todo]
        with local_pool(min(workers, len(jobs))) as map_:
            for _ in map_(prepare_scenario, jobs):
                pass
    else:
        for rid in todo:
            prepare_scenario(_Preparation(rid, highd_dir, root))
    return [load_scenario(scenario_dir(Path(root), rid)) for rid in recording_ids]


@dataclass(frozen=True)
class _Preparation:
    """One recording to convert (and, built-in, generate first): a pool worker's work item."""

    rid: int
    highd_dir: Path | str | None
    root: Path | str
    # The caller's settings of _SETTINGS: a worker forked from a server started earlier may hold others.
    settings: tuple[tuple[str, str | None], ...] = ()


_SETTINGS = ("HDSUMO_CACHE_DIR", "HDSUMO_BUILTIN_DURATION", ENV_HIGHD_DIR)


def _needs_conversion(folder: Path, builtin: bool) -> bool:
    stale = builtin and older_builtin_version(folder)
    if stale:
        print(f"hdsumo: {folder} was converted from version {stale} of the built-in recordings; "
              f"converting version {SYNTH_FORMAT_VERSION}", file=sys.stderr)  # fmt: skip
    return bool(stale) or not (folder / SCENARIO_FILE).is_file()


def prepare_scenario(job: _Preparation) -> int:
    """Convert one recording (generating a built-in one first if needed); its id."""
    for name, value in job.settings:
        if value is None:
            os.environ.pop(name, None)
        else:
            os.environ[name] = value
    folder = scenario_dir(Path(job.root), job.rid)
    recording = load_recording(highd_data_dir(job.highd_dir, job.rid), job.rid)
    convert_recording(recording, job.root, force=folder.exists())
    return job.rid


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
