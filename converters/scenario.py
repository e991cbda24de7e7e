"""highD recording -> SUMO scenario folder (``sumo_nets/track_NN/``; see
:data:`hdsumo.common.paths.SCENARIO_ROOT`).

A scenario folder holds::

    track_NN.nod.xml, track_NN.edg.xml   plain XML that netconvert reads
    track_NN.net.xml                     one one-way edge per direction (dir1, dir2)
    track_NN.rou.xml                     vTypes Car/Truck, one vType and one vehicle per recorded vehicle
    track_NN.sumocfg                     step length 1/frameRate, collisions warned, no teleports
    trajectories.parquet                 per frame and vehicle: SUMO-frame pose, speed, lane, class, size
    scenario.json                        source, counts, lanes, frame rate, hdsumo version

Geometry: SUMO x = highD x, SUMO y = -highD y. A vehicle's SUMO position is its front-bumper centre, the
recorded box centre moved half a length along the heading, so that SUMO's own centre is highD's centre.
Heading: the direction of travel (90 deg for direction 2, 270 deg for direction 1, navigational degrees)
turned by the velocity's small lateral component.
"""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

import hdsumo
from hdsumo.common.atomic import naming
from hdsumo.common.deprecation import moved_attributes
from hdsumo.common.paths import SCENARIO_ROOT
from hdsumo.converters.highd_format import Recording, sumo_lane_index
from hdsumo.converters.network import Carriageway, write_network
from hdsumo.datatypes.geometry import centre_to_bumper
from hdsumo.datatypes.scenario import (
    SCENARIO_FILE,
    TRAJECTORY_FILE,
    edge_id,
    route_id,
    scenario_dir,
)
from hdsumo.sim.sumo_setup import SUMO_OPTIONS, VEHICLE_TYPES, vtype_xml

MIN_HEADING_SPEED = 1.0
"""Below this speed [m/s] the velocity's direction is noise; the heading falls back to the road's."""


@dataclass(frozen=True)
class ConvertConfig:
    """How a recording becomes a scenario.

    Attributes:
        margin: road beyond the recorded stretch at both ends [m], so vehicles enter and leave on asphalt.
        min_lane_speed: lower bound of every lane's speed limit [m/s]; it is raised to 1.5 x the fastest
            recorded speed so that SUMO never caps a replayed vehicle.
    """

    margin: float = 100.0  # [m]
    min_lane_speed: float = 70.0  # [m/s]

    def __post_init__(self) -> None:
        if self.margin < 10:
            raise ValueError(f"margin must be at least 10 m, got {self.margin}")
        if self.min_lane_speed <= 0:
            raise ValueError(f"min_lane_speed must be positive, got {self.min_lane_speed}")


def carriageways(recording: Recording, margin: float) -> list[Carriageway]:
    """The recording's two carriageways, extended by ``margin`` beyond the outermost recorded boxes."""
    x = recording.tracks["x"].to_numpy()
    length = recording.tracks["width"].to_numpy()
    x_min, x_max = float(x.min()) - margin, float((x + length).max()) + margin
    return [Carriageway(d, recording.meta.markings(d), x_min, x_max) for d in (1, 2)]


def trajectories(recording: Recording, roads: list[Carriageway]) -> pd.DataFrame:
    """Per frame and vehicle, the SUMO-frame state that the replay engine forces, sorted by (frame, id).

    Columns (units): frame, id, time [s] (frame 1 at 0), x, y (front-bumper centre, SUMO frame) [m],
    angle [navigational deg], speed [m/s], lane (SUMO index, -1 off the lanes), lane_pos (front bumper
    along the edge) [m], direction (its edge: :func:`hdsumo.datatypes.scenario.edge_id`), class, length,
    width [m]. Readers take the road frame from ``Scenario.road_log`` (:mod:`hdsumo.datatypes.road_log`),
    which turns these back once. (0.2 also wrote lat_speed, acc_lon and acc_lat, and 0.2 and 0.3's first
    versions edge and lane_id, which nothing read; their scenario folders still load.)
    """
    t = recording.tracks
    tm = recording.tracks_meta.set_index("id")
    vid = t["id"].to_numpy()
    direction = tm.loc[vid, "drivingDirection"].to_numpy().astype(np.int8)
    length = t["width"].to_numpy()
    width = t["height"].to_numpy()
    cx = t["x"].to_numpy() + length / 2
    cy = -(t["y"].to_numpy() + width / 2)  # SUMO y is up
    vx = t["xVelocity"].to_numpy()
    vy = -t["yVelocity"].to_numpy()
    forward = np.where(direction == 2, 1.0, -1.0)  # sign of x along travel
    v_lon = vx * forward
    v_lat = vy * forward  # left of travel is +y for direction 2, -y for direction 1
    # Heading from the velocity, relative to the road, so that a stopped vehicle keeps the road's heading.
    rel = np.where(np.abs(v_lon) >= MIN_HEADING_SPEED, np.arctan2(v_lat, np.maximum(v_lon, 1e-9)), 0.0)
    road_heading = np.where(direction == 2, 0.0, np.pi)  # mathematical angle of travel
    heading = road_heading + rel
    front_x, front_y, angle = centre_to_bumper(cx, cy, heading, length)
    n_up = len(recording.meta.upper_lane_markings)
    n_low = len(recording.meta.lower_lane_markings)
    lane = sumo_lane_index(t["laneId"].to_numpy(), direction, n_up, n_low).astype(np.int8)
    road = {cw.direction: cw for cw in roads}
    lane_pos = np.where(direction == 2, road[2].lane_position(front_x), road[1].lane_position(front_x))
    frame = t["frame"].to_numpy()
    out = pd.DataFrame(
        {
            "frame": frame.astype(np.int32),
            "id": vid.astype(np.int32),
            "time": (frame - 1) / recording.meta.frame_rate,
            "x": front_x,
            "y": front_y,
            "angle": angle,
            "speed": np.hypot(vx, vy),
            "lane": lane,
            "lane_pos": lane_pos,
            "direction": direction,
            "class": pd.Categorical(tm.loc[vid, "class"].to_numpy(), categories=list(VEHICLE_TYPES)),
            "length": length,
            "width": width,
        }
    )
    return out.sort_values(["frame", "id"], kind="stable").reset_index(drop=True)


def _routes_xml(recording: Recording, traj: pd.DataFrame, max_speed: float) -> str:
    first = traj.sort_values(["id", "frame"], kind="stable").groupby("id", sort=True).first()
    tm = recording.tracks_meta.set_index("id")
    # Departures as recorded: never capped by the vType (speedFactor 1, maxSpeed the lanes'), and recorded
    # gaps accepted (minGap 0.5 m).
    driving = {"maxSpeed": f"{max_speed:.1f}", "minGap": "0.5", "speedFactor": "1"}
    lines = ['<routes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance">']
    lines += [f"    {vtype_xml(cls, cls, **driving)}" for cls in VEHICLE_TYPES]
    for d in (1, 2):
        lines.append(f'    <route id="{route_id(d)}" edges="{edge_id(d)}"/>')
    order = np.lexsort((first.index.to_numpy(), first["time"].to_numpy()))
    for vid in first.index.to_numpy()[order]:
        row = first.loc[vid]
        cls = tm.at[vid, "class"]
        size = {"length": f"{row['length']:.2f}", "width": f"{row['width']:.2f}"}
        lines.append(f"    {vtype_xml(f'{cls}_{vid}', cls, **size, **driving)}")
        lines.append(
            f'    <vehicle id="{vid}" type="{cls}_{vid}" route="{route_id(int(row["direction"]))}"'
            f' depart="{row["time"]:.2f}"'
            f' departLane="{max(int(row["lane"]), 0)}" departPos="{max(row["lane_pos"], 0.0):.2f}"'
            f' departSpeed="{row["speed"]:.2f}"/>'
        )
    lines.append("</routes>")
    return "\n".join(lines) + "\n"


def _sumocfg_xml(name: str, step_length: float, end: float) -> str:
    """The scenario's configuration: its files and times, then :data:`hdsumo.sim.sumo_setup.SUMO_OPTIONS`
    (SUMO reads options in any section)."""
    options = "\n".join(f"        <{k} value={quoteattr(v)}/>" for k, v in SUMO_OPTIONS.items())
    return f"""<configuration>
    <input>
        <net-file value="{name}.net.xml"/>
        <route-files value="{name}.rou.xml"/>
    </input>
    <time>
        <begin value="0"/>
        <end value="{end:.2f}"/>
        <step-length value="{step_length:g}"/>
    </time>
    <processing>
{options}
    </processing>
</configuration>
"""


def convert_recording(
    recording: Recording, out_root: Path | str = SCENARIO_ROOT, force: bool = False,
    config: ConvertConfig | None = None,
) -> tuple[Path, bool]:  # fmt: skip
    """Write the scenario folder of a validated recording, atomically.

    Args:
        recording: from :func:`hdsumo.converters.highd.load_recording`.
        out_root: parent folder; the scenario goes to ``out_root/track_NN``.
        force: overwrite an existing scenario folder; otherwise an existing one is left as it is.

    Returns:
        The scenario folder, and whether it was written (False: it existed already).
    """
    config = config or ConvertConfig()
    out_root = Path(out_root)
    final = scenario_dir(out_root, recording.id)
    out_root.mkdir(parents=True, exist_ok=True)
    name = recording.name
    with _conversion_lock(out_root, name):  # also orders two converts of one recording
        _remove_stale_temporaries(out_root, name)
        if final.exists() and not force:
            return final, False
        with naming(final):  # a failed write (a full disk) names the scenario, not its temporary folder
            return _write_scenario(recording, out_root, final, config), True


@contextmanager
def _conversion_lock(out_root: Path, name: str) -> Iterator[None]:
    """Hold the recording's lock file (waiting for another convert of the same recording); the kernel
    drops it when its holder dies, even by ``kill -9``, so a held lock always means a live converter."""
    path = out_root / f".{name}.lock"
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        fcntl.flock(fd, fcntl.LOCK_EX)
        try:  # the previous holder may have removed the file after we opened it: lock the current one
            if os.stat(path).st_ino == os.fstat(fd).st_ino:
                break
        except FileNotFoundError:
            pass
        os.close(fd)
    try:
        yield
    finally:
        path.unlink(missing_ok=True)  # while still held, so nobody waits on a removed file
        os.close(fd)


def _remove_stale_temporaries(out_root: Path, name: str) -> None:
    """Remove the recording's temporary folders (``.track_NN.*``) that an interrupted convert left.

    Only the holder of the recording's lock creates them, so under the lock every one is stale; other
    recordings' temporaries have other names and are left to their own converts.
    """
    for path in out_root.glob(f".{name}.*"):
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path, ignore_errors=True)


def _write_scenario(recording: Recording, out_root: Path, final: Path, config: ConvertConfig) -> Path:
    name = recording.name
    # Build next to the destination (same filesystem) so that the final rename is atomic.
    tmp = Path(tempfile.mkdtemp(prefix=f".{name}.", dir=out_root))
    os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp's 0700 would stay the folder's after the rename
    try:
        roads = carriageways(recording, config.margin)
        traj = trajectories(recording, roads)
        max_speed = max(config.min_lane_speed, 1.5 * float(traj["speed"].max()))
        write_network(tmp, name, roads, lane_speed=max_speed)
        (tmp / f"{name}.rou.xml").write_text(_routes_xml(recording, traj, max_speed))
        step = 1.0 / recording.meta.frame_rate
        end = float(traj["time"].max()) + step
        (tmp / f"{name}.sumocfg").write_text(_sumocfg_xml(name, step, end))
        pq.write_table(pa.Table.from_pandas(traj, preserve_index=False), tmp / TRAJECTORY_FILE)
        (tmp / SCENARIO_FILE).write_text(json.dumps(_scenario_json(recording, roads, traj, step), indent=2))
        if final.exists():
            trash = Path(tempfile.mkdtemp(prefix=f".{name}.old.", dir=out_root))
            final.rename(trash / name)
            tmp.rename(final)
            shutil.rmtree(trash, ignore_errors=True)
        else:
            tmp.rename(final)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return final


def _umask() -> int:
    """The process's umask (os.umask can only be read by setting it)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _scenario_json(recording: Recording, roads: list[Carriageway], traj: pd.DataFrame, step: float) -> dict:
    meta = recording.meta
    notes = []
    if meta.location_id == 6:
        notes.append(
            "location 6: the merging lane of the upper carriageway is modelled as a full-length lane "
            "(its marking bands are kept; vehicles are placed by moveToXY, so its real extent only "
            "matters to vehicles driven by SUMO itself)"
        )
    return {
        "name": recording.name,
        "recording_id": meta.id,
        "source": {k: str(Path(v).resolve()) for k, v in recording.files.items()},
        "generator": recording.generator,  # what made a synthetic recording; None: real highD files
        "location_id": meta.location_id,
        "speed_limit": meta.speed_limit,
        "frame_rate": meta.frame_rate,
        "step_length": step,
        "num_frames": int(traj["frame"].max()),
        "duration": meta.duration,
        "num_vehicles": int(len(recording.tracks_meta)),
        "num_cars": int((recording.tracks_meta["class"] == "Car").sum()),
        "num_trucks": int((recording.tracks_meta["class"] == "Truck").sum()),
        "num_rows": int(len(traj)),
        "lanes": {
            edge_id(cw.direction): {
                "direction": cw.direction,
                "num_lanes": cw.num_lanes,
                "markings_image_y": [round(float(v), 4) for v in cw.markings],
                "lane_widths": [round(float(v), 4) for v in cw.lane_widths()],
                "x_min": cw.x_min,
                "x_max": cw.x_max,
            }
            for cw in roads
        },
        "files": {
            "net": f"{recording.name}.net.xml",
            "routes": f"{recording.name}.rou.xml",
            "config": f"{recording.name}.sumocfg",
            "trajectories": TRAJECTORY_FILE,
        },
        "approximations": notes,
        "hdsumo_version": hdsumo.__version__,
    }


# the scenario model moved to the data model in 0.3: runtime code reads scenarios without the converter
__getattr__ = moved_attributes(
    __name__,
    {
        "Scenario": "hdsumo.datatypes.scenario",
        "ScenarioError": "hdsumo.datatypes.scenario",
        "SCENARIO_FILE_KEYS": "hdsumo.datatypes.scenario",
        "load_scenario": "hdsumo.datatypes.scenario",
        "resolve_scenario": "hdsumo.datatypes.scenario",
    },
)
