"""Where hdsumo keeps its scenario folders; paths that data files name, resolved inside the folder that
holds them, never anywhere else; and the JSON of files that travel, read with finite numbers only."""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

SCENARIO_ROOT = "sumo_nets"
"""Default folder of the converted scenarios (``sumo_nets/track_07/`` ...), relative to the working folder."""


def file_inside(
    folder: Path, entry: object, named_in: Path | str, error: type[Exception] = ValueError
) -> Path:
    """``folder / entry``, refusing anything that leads out of ``folder``.

    Files travel between people: an entry like ``../../etc/hostname``, an absolute path or a symlink out
    of the folder would have hdsumo open (and parse) a file the sender chose on the reader's machine.

    Args:
        folder: the folder the entry must stay in.
        entry: the relative path as the data file gives it.
        named_in: the data file (or folder) that names it, for the error message.
        error: the exception class raised.
    """
    if not isinstance(entry, str) or not entry or Path(entry).is_absolute():
        raise error(f"{named_in}: {entry!r} is not a relative file name inside {folder}")
    path = folder / entry
    root = folder.resolve()
    if root not in path.resolve().parents:  # "." (the folder itself) names no file inside it either
        raise error(f"{named_in}: {entry!r} leads out of {folder} (to {path.resolve()})")
    return path


def _refuse_constant(name: str) -> float:
    raise ValueError(f"{name} is not a finite number (JSON has no NaN or Infinity)")


def _finite_float(text: str) -> float:
    value = float(text)
    if value in (float("inf"), float("-inf")):  # 1e999 reads as infinity
        raise ValueError(f"{text} is not a finite number")
    return value


def finite_json(text: str | bytes) -> Any:
    """``json.loads`` refusing NaN, Infinity and numbers too large for a float: Python's json module takes
    them, JSON itself does not, and one in a manifest, policy or scenario would reach every figure computed
    from it. Raises ValueError."""
    return json.loads(text, parse_constant=_refuse_constant, parse_float=_finite_float)


def fingerprint(folder: Path, names: Iterable[str]) -> dict[str, str]:
    """sha256 of each named file of ``folder`` that exists, by name."""
    out = {}
    for name in sorted(names):
        path = folder / name
        if path.is_file():
            digest = hashlib.sha256()
            with path.open("rb") as f:
                while chunk := f.read(1 << 20):
                    digest.update(chunk)
            out[name] = digest.hexdigest()
    return out


def cache_root() -> Path:
    """hdsumo's cache folder: ``$HDSUMO_CACHE_DIR``, default ``~/.cache/hdsumo`` (the built-in recordings,
    and the files a Ray node receives)."""
    return Path(os.environ.get("HDSUMO_CACHE_DIR") or Path.home() / ".cache" / "hdsumo").expanduser()
