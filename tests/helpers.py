"""Plain helpers and corruption tables that several test modules share (fixtures live in ``conftest.py``).

Test modules import these from here, never from one another (``tests/test_test_modules.py`` checks it).
"""

from __future__ import annotations

import ipaddress
import json
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from hdsumo.datatypes.geometry import Road
from hdsumo.datatypes.road_log import Others

# ------------------------------------------------------------------------------------------ highD files


def highd_lane_ids(highd_dir: Path, recording_id: int, traj) -> np.ndarray:
    """highD's own laneId (tracks.csv) of each row of the converted recording's trajectories ``traj``,
    matched on (id, frame); (n,) int."""
    from hdsumo.converters.highd import load_recording

    tracks = load_recording(highd_dir, recording_id).tracks[["id", "frame", "laneId"]]
    rows = traj[["id", "frame"]].merge(tracks, on=["id", "frame"], how="left", validate="one_to_one")
    assert len(rows) == len(traj) and not rows["laneId"].isna().any(), "every row is one of highD's"
    return rows["laneId"].to_numpy().astype(np.int64)


Rows = list[list[str]]


def edit_csv(path: Path, change: Callable[[Rows], Rows | None]) -> None:
    rows = [line.split(",") for line in path.read_text().splitlines()]
    rows = change(rows) or rows
    path.write_text("\n".join(",".join(r) for r in rows) + "\n")


def column(rows: Rows, name: str) -> int:
    return rows[0].index(name)


def negate(value: str) -> str:
    return f"{-float(value):.2f}"


# (file, column, data row index, new value or a function of the old one, message pattern)
BAD_CELLS = [
    ("tracks", "width", 5, "-4.19", "sizes must be positive"),
    ("tracks", "height", 5, "0", "sizes must be positive"),
    ("tracks", "x", 5, "1000000000", r"outside the recorded stretch: expected -50.00 to 500.00"),
    ("tracks", "y", 5, "-40", r"outside the lane markings: expected"),
    ("tracks", "laneId", 5, "99", r"laneId 99 is not a lane of vehicle \d+'s drivingDirection"),
    ("tracks", "xVelocity", 5, negate, r"drives against vehicle \d+'s drivingDirection"),
]

# (file, data line, bytes replacing the line's last field's first character)
BAD_BYTES = [
    ("tracks", 7, b"\xff\xfe"),
    ("tracksMeta", 1, b"\xe9"),  # Latin-1 e-acute in the header
    ("recordingMeta", 2, b"\xe9"),
]


def corrupt_bytes(path: Path, line: int, raw: bytes) -> None:
    lines = path.read_bytes().split(b"\n")
    head, _, tail = lines[line - 1].rpartition(b",")
    lines[line - 1] = head + b"," + raw + tail[1:]
    path.write_bytes(b"\n".join(lines))


# ------------------------------------------------------------------------------------------ scenario folders


def _edit_info(**changes) -> Callable[[Path], None]:
    def edit(folder: Path) -> None:
        info = json.loads((folder / "scenario.json").read_text())
        for key, value in changes.items():
            if value is None:
                del info[key]
            else:
                info[key] = value
        (folder / "scenario.json").write_text(json.dumps(info))

    return edit


def _twice_the_rate(folder: Path) -> None:
    """scenario.json and .sumocfg at 50 Hz, beside trajectories timed at 25 Hz."""
    _edit_info(frame_rate=50, step_length=0.02)(folder)
    cfg = folder / "track_07.sumocfg"
    cfg.write_text(cfg.read_text().replace('step-length value="0.04"', 'step-length value="0.02"'))


# (id, corruption of a copied track_07 folder, the file named, pattern of the message)
BAD_SCENARIOS = [
    ("rate-vs-step", _edit_info(frame_rate=50), "scenario.json", r"'frame_rate': 50 Hz disagrees"),
    ("rate-vs-sumocfg", _edit_info(frame_rate=50, step_length=0.02), "track_07.sumocfg",
     r"step-length 0.04 disagrees .* frame_rate 50"),
    ("rate-vs-times", _twice_the_rate, "trajectories.parquet", r"'time' .* disagrees .* frame_rate 50"),
    ("no-lanes", _edit_info(lanes=None), "scenario.json", r"'lanes': missing"),
    ("no-markings", _edit_info(lanes={"dir1": {}, "dir2": {}}), "scenario.json",
     r"'lanes.dir1.markings_image_y'"),
    ("not-json", lambda f: (f / "scenario.json").write_text("{not json"), "scenario.json", "corrupt"),
]  # fmt: skip

# ------------------------------------------------------------------------------------------ policy folders


def edit_policy_json(change: Callable[[dict], object]) -> Callable[[Path], None]:
    """A corruption of a saved policy folder: ``change`` edits its policy.json's dict in place."""

    def edit(folder: Path) -> None:
        meta = json.loads((folder / "policy.json").read_text())
        change(meta)
        (folder / "policy.json").write_text(json.dumps(meta))

    return edit


def _truncate(folder: Path) -> None:
    weights = folder / "weights.pt"
    weights.write_bytes(weights.read_bytes()[:300])


# (id, corruption of a saved policy folder, the file named, pattern of the message)
BAD_POLICIES = [
    ("truncated-weights", _truncate, "weights.pt", "truncated or corrupt"),
    ("random-weights", lambda f: (f / "weights.pt").write_bytes(bytes(range(256)) * 4), "weights.pt",
     "truncated or corrupt"),
    ("four-byte-weights", lambda f: (f / "weights.pt").write_bytes(b"torn"), "weights.pt",
     "truncated or corrupt"),
    ("truncated-integer-weights", lambda f: (f / "weights.pt").write_bytes(b"\x80\x02J\x01"), "weights.pt",
     "truncated or corrupt"),
    ("other-hidden-size", edit_policy_json(lambda m: m["config"].update(hidden=[16])), "weights.pt",
     "does not fit the network policy.json describes .*size mismatch"),
    ("invalid-json", lambda f: (f / "policy.json").write_text('{"algo": "bc",'), "policy.json",
     "not valid JSON"),
    ("frames-per-action-0", edit_policy_json(lambda m: m["config"].update(frames_per_action=0)),
     "policy.json", "frames_per_action must be a whole number >= 1, got 0"),
]  # fmt: skip

# ------------------------------------------------------------------------------------------ road traffic

# Road: three 3.5 m lanes (lane edges at d = 0, 3.5, 7, 10.5 m)
ROAD = Road(2, np.array([0.0, 3.5, 7.0, 10.5]), 0.0, 0.0, 500.0)
LANE_1 = 5.25  # [m] centre of the middle lane


def others(*rows: tuple) -> Others:
    """Others from rows (id, s, d, psi, v_lon, v_lat[, length, width]), 4 m x 2 m by default."""
    full = [(*r, 4.0, 2.0) if len(r) == 6 else r for r in rows]
    return Others.of(*(np.array(col, dtype=float) for col in zip(*full, strict=True)))


# ------------------------------------------------------------------------------------------ study protocols


def write_protocol(tmp_path: Path, text: str) -> Path:
    """``text`` as the protocol file ``tmp_path/study.toml``."""
    path = tmp_path / "study.toml"
    path.write_text(text)
    return path


def tiny_protocol(test: int) -> str:
    """A two-seed BC and MDN study on tiny budgets: trained on recording 7, tested on ``test``."""
    return f"""
name = "tiny"
train_recordings = "7"
test_recordings = "{test}"
seeds = [0, 1]
egos_per_recording = 2
traffic = ["replay"]
val_episodes = 0
workers = 1
human_all_vehicles = true

[[drivers]]
label = "BC"
algo = "bc"
config = {{ epochs = 1, batch_size = 512 }}

[[drivers]]
label = "MDN"
algo = "mdn-bc"
stochastic = true
config = {{ epochs = 1, batch_size = 512 }}

[reference.values.BC]
collisions_per_recording = 11.43
"""


# ------------------------------------------------------------------------------------------ processes


def descendants(pid: int) -> set[int]:
    """``pid`` and every process below it (from /proc)."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue  # ended meanwhile
        children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    out, todo = set(), [pid]
    while todo:
        p = todo.pop()
        out.add(p)
        todo += children.get(p, [])
    return out


def listening(pids: set[int]) -> list[ipaddress.IPv4Address | ipaddress.IPv6Address]:
    """The local addresses of the TCP sockets these processes listen on (from /proc, no tools needed)."""
    inodes = set()
    for pid in pids:
        for fd in Path(f"/proc/{pid}/fd").glob("*"):
            try:
                target = os.readlink(fd)
            except OSError:
                continue
            if target.startswith("socket:["):
                inodes.add(target[8:-1])
    out = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            cols = line.split()
            if cols[3] == "0A" and cols[9] in inodes:  # LISTEN
                raw = bytes.fromhex(cols[1].split(":")[0])
                words = b"".join(raw[i : i + 4][::-1] for i in range(0, len(raw), 4))  # host-order words
                out.append(ipaddress.ip_address(words))
    return out
