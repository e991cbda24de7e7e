"""A converted scenario as every reader sees it: recording ids and names, the scenario folder's files, and
:class:`Scenario` (its ``scenario.json`` and trajectories, checked on load), with the road frame it gives
and its road-frame log.

The converter (:mod:`hdsumo.converters.scenario`) writes these folders; the replay, the environments, the
expert data and the evaluation read them through :func:`load_scenario`.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from hdsumo.common.checks import is_whole
from hdsumo.common.paths import SCENARIO_ROOT, file_inside, fingerprint, finite_json
from hdsumo.datatypes.geometry import Road
from hdsumo.datatypes.road_log import Others, road_log

# --------------------------------------------------------------------------- recording ids and names


def recording_name(rid: int) -> str:
    """hdsumo's name of recording ``rid`` (and of its scenario folder): ``track_07``."""
    return f"track_{int(rid):02d}"


MAX_RECORDING_ID = 99
"""The largest recording id: highD's files are named ``NN_*.csv`` with two digits (highD has 60), so that a
spec names at most 99 recordings."""


def parse_recording_id(value: str | int) -> int:
    """Recording id of ``track_07``, ``07``, ``7`` or ``7``; raises ValueError otherwise."""
    # at most 3 digits after leading zeros: a longer number is no id (and int() refuses 4,300 digits)
    m = re.fullmatch(r"(?:track_?)?0*(\d{1,3})", str(value).strip())
    if m is None or not 1 <= int(m.group(1)) <= MAX_RECORDING_ID:
        raise ValueError(
            f"not a recording id: {str(value)[:40]!r} "
            f"(expected e.g. track_07, 07 or 7, from 1 to {MAX_RECORDING_ID})"
        )
    return int(m.group(1))


def check_recording_ids(name: str, ids: Iterable[object]) -> tuple[int, ...]:
    """Recording ids given as numbers (a config's, a protocol's) as ints; raises ValueError naming ``name``
    unless each is a whole number from 1 to :data:`MAX_RECORDING_ID`."""
    out = []
    for r in ids:
        if not is_whole(r) or not 1 <= r <= MAX_RECORDING_ID:
            raise ValueError(
                f"{name}: not a recording id: {r!r} (expected a whole number from 1 to {MAX_RECORDING_ID})"
            )
        out.append(int(r))
    return tuple(out)


# --------------------------------------------------------------------------- SUMO ids of a scenario's network


def edge_id(direction: int) -> str:
    """SUMO edge of a highD driving direction (1: upper carriageway towards -x, 2: lower towards +x)."""
    return f"dir{direction}"


def route_id(direction: int) -> str:
    """SUMO route of a highD driving direction: its one edge, :func:`edge_id`."""
    return f"route_{edge_id(direction)}"


# --------------------------------------------------------------------------- a scenario folder's files


TRAJECTORY_FILE = "trajectories.parquet"
SCENARIO_FILE = "scenario.json"


def scenario_dir(out_root: Path, recording_id: int) -> Path:
    return Path(out_root) / recording_name(recording_id)


def scenario_files(scenario: Any) -> dict[str, str]:
    """sha256 of a loaded scenario's files that the environment reads: scenario.json and those it names."""
    return fingerprint(scenario.folder, [SCENARIO_FILE, *scenario.info["files"].values()])


# --------------------------------------------------------------------------- reading a scenario folder


SCENARIO_FILE_KEYS = ("net", "routes", "config", "trajectories")
"""The files a scenario folder's ``scenario.json`` names (``files``), every one written by the converter."""


class ScenarioError(ValueError):
    """A scenario folder is missing, incomplete or corrupt."""


@dataclass(frozen=True)
class Scenario:
    """A converted scenario, as the replay engine and the environment read it.

    Attributes:
        folder: the scenario folder.
        info: the parsed ``scenario.json``.
        trajectories: see :func:`trajectories`; sorted by (frame, id).
        frame_offsets: rows of frame f are ``trajectories[frame_offsets[f - 1]:frame_offsets[f]]``,
            shape (num_frames + 1,).
    """

    folder: Path
    info: dict
    trajectories: pd.DataFrame = field(repr=False)
    frame_offsets: np.ndarray = field(repr=False)

    @property
    def name(self) -> str:
        return str(self.info["name"])

    @property
    def net_file(self) -> Path:
        return self.folder / self.info["files"]["net"]

    @property
    def step_length(self) -> float:
        return float(self.info["step_length"])

    @property
    def num_frames(self) -> int:
        return len(self.frame_offsets) - 1

    def lane_markings(self, direction: int) -> np.ndarray:
        """Image y of a carriageway's lane markings, ascending, shape (num_lanes + 1,) [m]."""
        return np.array(self.info["lanes"][edge_id(direction)]["markings_image_y"], dtype=float)

    def road(self, direction: int, s_range: tuple[float, float] = (0.0, 0.0)) -> Road:
        """The road frame of a carriageway (1 or 2), over ``s_range`` [m] along it."""
        return Road.from_markings(direction, self.lane_markings(direction), *s_range)

    @cached_property
    def road_log(self) -> Others:
        """Every trajectory row in its carriageway's road frame (:func:`hdsumo.datatypes.road_log.road_log`),
        computed at its first use and kept: the one turn from SUMO's frame back to the road's."""
        return road_log(self)

    def frame_slice(self, frame: int) -> slice:
        """Rows of ``trajectories`` at a frame (1-based); empty outside the recording."""
        if not 1 <= frame <= self.num_frames:
            return slice(0, 0)
        return slice(int(self.frame_offsets[frame - 1]), int(self.frame_offsets[frame]))


def resolve_scenario(name_or_path: str | Path, root: Path | str = SCENARIO_ROOT) -> Path:
    """Scenario folder of ``track_07``/``07``/``7`` under ``root``, or an explicit folder path."""
    path = Path(name_or_path)
    if path.is_dir():
        return path
    try:
        return scenario_dir(Path(root), parse_recording_id(str(name_or_path)))
    except ValueError:
        raise ScenarioError(f"{name_or_path}: neither a scenario folder nor a recording id") from None


def load_scenario(name_or_path: str | Path, root: Path | str = SCENARIO_ROOT) -> Scenario:
    """Read a scenario folder written by :func:`convert_recording`.

    Raises:
        ScenarioError: the folder or one of its files is missing or unreadable.
    """
    folder = resolve_scenario(name_or_path, root)
    if not folder.is_dir():
        raise ScenarioError(f"{folder}: no such scenario folder (run `hdsumo convert {folder.name}` first)")
    info_file = folder / SCENARIO_FILE
    try:
        info = finite_json(info_file.read_text())
    except (OSError, ValueError) as err:
        raise ScenarioError(
            f"{info_file}: missing or corrupt ({err}); re-run `hdsumo convert --force`"
        ) from None
    _check_info(info_file, info)
    files = dict(info["files"])
    for key in sorted(files):  # every file it names lies in this folder (SUMO opens them too)
        file_inside(folder, files[key], f"{info_file} (files.{key})", ScenarioError)
    for key in sorted({*SCENARIO_FILE_KEYS, *files}):  # SUMO reads routes and config, the env the rest
        if key not in files or not (folder / files[key]).is_file():
            missing = folder / files.get(key, f"<{key}>")
            raise ScenarioError(f"{missing}: file missing; re-run `hdsumo convert --force`")
    try:
        traj = pq.read_table(folder / files["trajectories"]).to_pandas()
    except (OSError, pa.ArrowException) as err:
        raise ScenarioError(f"{folder / files['trajectories']}: unreadable ({err})") from None
    # what the readers read (older folders' unread columns, e.g. edge and lane_id, are loaded and ignored)
    expected = {"frame", "id", "x", "y", "angle", "speed", "lane", "lane_pos", "direction", "length"}
    if not expected <= set(traj.columns):
        missing = ", ".join(sorted(expected - set(traj.columns)))
        raise ScenarioError(f"{folder / files['trajectories']}: missing column(s) {missing}")
    _check_time_scale(folder, info, traj)
    frames = traj["frame"].to_numpy()
    num_frames = int(frames.max())
    offsets = np.searchsorted(frames, np.arange(1, num_frames + 2), side="left")
    return Scenario(folder=folder, info=info, trajectories=traj, frame_offsets=offsets)


_REQUIRED_INFO = {  # key -> (type, what the readers need it for)
    "name": (str, "the scenario's name"),
    "recording_id": (int, "the expert pairs' recording"),
    "frame_rate": ((int, float), "the recording's frames per second"),
    "step_length": ((int, float), "SUMO's step [s]"),
    "files": (dict, "net and trajectories file names"),
    "lanes": (dict, "each direction's lane markings"),
}


def _info_error(info_file: Path, key: str, problem: str) -> ScenarioError:
    return ScenarioError(f"{info_file}: key {key!r}: {problem}; re-run `hdsumo convert --force`")


def _check_info(info_file: Path, info: object) -> None:
    """The keys the replay, the environment and the dataset read, with their types and lanes."""
    if not isinstance(info, dict):
        raise ScenarioError(f"{info_file}: expected a JSON object; re-run `hdsumo convert --force`")
    for key, (kind, what) in _REQUIRED_INFO.items():
        if key not in info:
            raise _info_error(info_file, key, f"missing ({what})")
        if not isinstance(info[key], kind) or isinstance(info[key], bool):
            raise _info_error(info_file, key, f"{info[key]!r} is not {what}")
    for key in ("net", "trajectories"):
        if not isinstance(info["files"].get(key), str):
            raise _info_error(info_file, f"files.{key}", "missing (a file name in the folder)")
    for d in (1, 2):
        lanes = info["lanes"].get(edge_id(d))
        markings = lanes.get("markings_image_y") if isinstance(lanes, dict) else None
        try:
            ok = len(markings) >= 2 and bool(np.all(np.diff(np.asarray(markings, dtype=float)) > 0))
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise _info_error(
                info_file,
                f"lanes.{edge_id(d)}.markings_image_y",
                "missing or not ascending image y markings [m]",
            )
    rate, step = info["frame_rate"], info["step_length"]
    if rate <= 0 or step <= 0 or abs(rate * step - 1) > 1e-6:
        raise _info_error(
            info_file, "frame_rate", f"{rate} Hz disagrees with step_length {step} s (expected 1/frame_rate)"
        )


def _check_time_scale(folder: Path, info: dict, traj: pd.DataFrame) -> None:
    """The .sumocfg's step and the trajectories' times agree with scenario.json's frame rate, so that
    nothing replays at another time scale."""
    rate = info["frame_rate"]
    config = folder / str(info["files"].get("config", ""))
    if config.is_file() and config.suffix == ".sumocfg":
        try:
            node = ElementTree.parse(config).find("time/step-length")
        except ElementTree.ParseError as err:
            raise ScenarioError(f"{config}: not readable XML ({err})") from None
        value = node.get("value") if node is not None else None
        try:
            ok = value is not None and abs(float(value) * rate - 1) <= 1e-6
        except ValueError:
            ok = False
        if not ok:
            raise ScenarioError(
                f"{config}: step-length {value} disagrees with {SCENARIO_FILE}'s frame_rate {rate} "
                f"(expected {1 / rate:g} s); re-run `hdsumo convert --force`"
            )
    if not len(traj):
        raise ScenarioError(f"{folder / info['files']['trajectories']}: no rows")
    if "time" in traj.columns:
        drift = np.abs(traj["time"].to_numpy() - (traj["frame"].to_numpy() - 1) / rate)
        if drift.max() > 1e-6:
            i = int(drift.argmax())
            raise ScenarioError(
                f"{folder / info['files']['trajectories']}: column 'time' {traj['time'].iloc[i]} s at "
                f"frame {traj['frame'].iloc[i]} disagrees with {SCENARIO_FILE}'s frame_rate {rate} "
                "(expected (frame - 1) / frame_rate); re-run `hdsumo convert --force`"
            )
