"""Recordings converted to scenarios as ``hdsumo convert`` does: which recordings a highD folder holds, and
one conversion with the line that says what it did.
"""

from __future__ import annotations

from pathlib import Path

from hdsumo.common.defaults import BUILTIN_IDS
from hdsumo.converters.highd import load_recording, resolve_data_dir
from hdsumo.converters.scenario import convert_recording
from hdsumo.data.builtin import highd_data_dir, older_builtin_version
from hdsumo.data.synth import SYNTH_FORMAT_VERSION
from hdsumo.datatypes.scenario import parse_recording_id


def available_recordings(highd_dir: Path | None) -> list[int]:
    """The ids of the recordings in ``highd_dir`` (None: ``$HDSUMO_HIGHD_DIR``, else the built-in ones);
    raises ValueError for a folder without any."""
    data_dir = resolve_data_dir(highd_dir)
    if data_dir is None:
        return list(BUILTIN_IDS)
    ids = sorted(parse_recording_id(p.name.split("_", 1)[0]) for p in data_dir.glob("*_recordingMeta.csv"))
    if not ids:
        raise ValueError(f"{data_dir}: no NN_recordingMeta.csv files found")
    return ids


def convert_one(rid: int, highd_dir: Path | None, root: Path, force: bool) -> tuple[Path, str]:
    """Convert recording ``rid`` into ``root`` (an existing folder is kept unless ``force``); returns its
    folder and what was done, e.g. ``written, 1047 vehicles``.

    Raises:
        HighDFormatError, SumoError: the recording cannot be read or converted.
    """
    recording = load_recording(highd_data_dir(highd_dir, rid), rid)
    folder, written = convert_recording(recording, root, force=force)
    older = None if written else older_builtin_version(folder)
    what = (
        "written" if written
        else f"exists, converted from version {older} of the built-in recordings, kept (use "
        f"--force to convert version {SYNTH_FORMAT_VERSION})" if older
        else "exists, kept (use --force to overwrite)"
    )  # fmt: skip
    return folder, f"{what}, {len(recording.tracks_meta)} vehicles"
