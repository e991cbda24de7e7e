"""highD columns of a SUMO run: boxes in image axes, kinematics by finite differences, laneIds, neighbours,
headways, and the two meta tables (see ``docs/highd_format.md``)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from hdsumo.converters.highd_checks import speed_summaries
from hdsumo.converters.highd_format import (
    SPEED_SUMMARY_COLUMNS,
    TRACKS_COLUMNS,
    TRACKS_META_COLUMNS,
    RecordingMeta,
    lane_ids_from_y,
)
from hdsumo.data.synth.demand import Demand
from hdsumo.data.synth.plan import FRAME_RATE, STEP_LENGTH, RecordingPlan
from hdsumo.data.synth.traffic import Samples


def _runs(key: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and end (exclusive) indices of the runs of equal values in a sorted key, shape (num_runs,)."""
    new = np.concatenate([[True], key[1:] != key[:-1]])
    starts = np.flatnonzero(new)
    return starts, np.concatenate([starts[1:], [len(key)]])


def _grouped_gradient(values: np.ndarray, starts: np.ndarray, ends: np.ndarray, dt: float) -> np.ndarray:
    """d(values)/dt per track: central differences inside, one-sided at each track's ends.

    Args:
        values: concatenated tracks, shape (n,).
        starts, ends: track boundaries (end exclusive), shape (num_tracks,); tracks need two samples.
    """
    grad = np.empty_like(values)
    grad[1:-1] = (values[2:] - values[:-2]) / (2 * dt)
    first, last = starts, ends - 1
    grad[first] = (values[first + 1] - values[first]) / dt
    grad[last] = (values[last] - values[last - 1]) / dt
    return grad


def s_curve(progress: np.ndarray) -> np.ndarray:
    """Minimum-jerk transition from 0 to 1 over progress 0..1: lateral speed and acceleration are zero at
    both ends, the speed peaks at 1.875 x its mean half-way (the bell-shaped lateral speed of highD's lane
    changes)."""
    return progress**3 * (10.0 - 15.0 * progress + 6.0 * progress**2)


def human_lane_changes(y: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """Lateral positions with SUMO's constant-speed slides between lanes made S-shaped.

    A slide is a run of consecutive samples of one track whose lateral position moves in one direction;
    its first and last positions and its duration are kept, so the vehicle leaves and reaches each lane
    when SUMO had it do so and is half-way at the same moment, only the profile in between changes.
    Vectorised over all tracks.

    Args:
        y: lateral positions of concatenated tracks, each sorted by frame, shape (n,) [m].
        starts: index of each track's first sample, shape (num_tracks,).
    """
    step = np.zeros(len(y))
    step[1:] = np.diff(y)
    step[starts] = 0.0  # no motion across two tracks
    direction = np.where(np.abs(step) > 1e-9, np.sign(step), 0.0)
    new_run = np.concatenate([[True], direction[1:] != direction[:-1]])
    new_run[starts] = True
    run_start, run_end = _runs(np.cumsum(new_run))  # end exclusive
    moving = direction[run_start] != 0
    first, end = run_start[moving], run_end[moving]  # sample first-1 is where the slide starts
    length = end - first  # samples the slide moves over
    offset_in_slide = np.arange(length.sum()) - np.repeat(np.cumsum(length) - length, length)
    rows = np.repeat(first, length) + offset_in_slide
    origin = np.repeat(y[first - 1], length)
    target = np.repeat(y[end - 1], length)
    progress = (offset_in_slide + 1) / np.repeat(length, length)
    out = y.copy()
    out[rows] = origin + (target - origin) * s_curve(progress)
    return out


def _neighbour_table(
    frame: np.ndarray, lane: np.ndarray, s_centre: np.ndarray, s_front: np.ndarray, s_rear: np.ndarray
) -> dict[str, np.ndarray]:
    """Row indices of each row's neighbours (-1 = none), by frame and laneId.

    ``s`` is the position along the direction of travel (larger = further ahead). In the same lane the
    preceding/following vehicle is the next/previous one by centre. In another lane, "preceding" is the
    nearest vehicle whose rear is ahead of the ego's front, "following" the nearest whose front is behind
    the ego's rear, and "alongside" the overlapping one with the nearest centre.

    Args:
        frame, lane, s_centre, s_front, s_rear: shape (n,); s in metres.

    Returns:
        ``preceding``, ``following`` and, for lane offsets -1 and +1 (``prec-1``, ``along-1``, ``foll-1``,
        ``prec+1``, ...), row indices of shape (n,).
    """
    n = len(frame)
    group = frame.astype(np.int64) * 64 + lane.astype(np.int64)
    # One float key per sort order: group dominates, s (|s| < 5,000 m) orders within a group.
    scale, offset = 1.0e4, 5.0e3

    def sorted_key(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        order = np.lexsort((s, group))
        return order, group[order] * scale + (s[order] + offset)

    by_centre, key_centre = sorted_key(s_centre)
    by_front, key_front = sorted_key(s_front)
    by_rear, key_rear = sorted_key(s_rear)
    out: dict[str, np.ndarray] = {}
    sorted_group = group[by_centre]
    same_next = np.concatenate([sorted_group[1:] == sorted_group[:-1], [False]])
    preceding = np.full(n, -1, dtype=np.int64)
    following = np.full(n, -1, dtype=np.int64)
    preceding[by_centre[:-1][same_next[:-1]]] = by_centre[1:][same_next[:-1]]
    following[by_centre[1:][same_next[:-1]]] = by_centre[:-1][same_next[:-1]]
    out["preceding"], out["following"] = preceding, following
    for delta in (-1, 1):
        other = (group + delta) * scale
        lo = np.searchsorted(key_centre, other, side="left")  # the other lane's rows: [lo, hi)
        hi = np.searchsorted(key_centre, other + scale, side="left")
        # Ahead: first row by rear whose rear >= ego front.
        i = np.searchsorted(key_rear, other + s_front + offset, side="left")
        has = i < np.searchsorted(key_rear, other + scale, side="left")
        prec = np.where(has, by_rear[np.minimum(i, n - 1)], -1)
        # Behind: last row by front whose front <= ego rear.
        j = np.searchsorted(key_front, other + s_rear + offset, side="right") - 1
        has = j >= np.searchsorted(key_front, other, side="left")
        foll = np.where(has, by_front[np.maximum(j, 0)], -1)
        # Alongside: of the two rows nearest the ego's centre, the nearer one that overlaps.
        k = np.searchsorted(key_centre, other + s_centre + offset, side="left")
        along = np.full(n, -1, dtype=np.int64)
        best = np.full(n, np.inf)
        for cand in (k - 1, k):
            ok = (cand >= lo) & (cand < hi)
            row = by_centre[np.clip(cand, 0, n - 1)]
            overlap = ok & (s_rear[row] < s_front) & (s_front[row] > s_rear)
            dist = np.where(overlap, np.abs(s_centre[row] - s_centre), np.inf)
            better = dist < best
            along = np.where(better, row, along)
            best = np.where(better, dist, best)
        out[f"prec{delta:+d}"], out[f"along{delta:+d}"], out[f"foll{delta:+d}"] = prec, along, foll
    return out


def compute_tracks(
    plan: RecordingPlan, demand: Demand, samples: Samples
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """highD tracksMeta and tracks of the samples, cropped to the window and frames 1..num_frames.

    A vehicle is in a frame while its centre is inside the window. dhw is front bumper to the preceding
    vehicle's rear, thw = dhw / |xVelocity| (0 for a standing vehicle), ttc = dhw / closing speed along
    the direction of travel (negative while the gap opens); all 0 without a preceding vehicle.

    Returns:
        (tracks_meta, tracks): columns :data:`TRACKS_META_COLUMNS` sorted by id, and
        :data:`TRACKS_COLUMNS` sorted by (id, frame); vehicle ids 1.. in order of appearance.
    """
    order = np.lexsort((samples.frame, samples.vehicle))
    frame, vehicle = samples.frame[order], samples.vehicle[order]
    fx, fy = samples.x[order], samples.y[order]
    length, width = demand.length[vehicle], demand.width[vehicle]
    direction = demand.direction[vehicle]
    # Centre = front bumper minus half a length along the road (straight along x), not along SUMO's heading:
    # the heading tilts during a lane change and snaps back at its end, which would make the centre jump (in
    # a slow queue by decimetres, faking speed and acceleration spikes).
    cx = fx - np.where(direction == 2, 1.0, -1.0) * length / 2
    cy = -fy
    # Tracks must have consecutive frames; split defensively where they do not.
    run_key = np.cumsum(np.concatenate([[True], (vehicle[1:] != vehicle[:-1]) | (np.diff(frame) != 1)]))
    starts, ends = _runs(run_key)
    keep = np.repeat(ends - starts >= 3, ends - starts)
    frame, vehicle, cx, cy, length, width, direction, run_key = (
        a[keep] for a in (frame, vehicle, cx, cy, length, width, direction, run_key)
    )
    starts, ends = _runs(run_key)
    cy = human_lane_changes(cy, starts)
    # Drivers are not centred on their lane: a constant offset plus a slow wander (image y).
    phase = 2 * np.pi * frame * STEP_LENGTH / demand.wander_period[vehicle] + demand.wander_phase[vehicle]
    cy = cy + demand.lateral_offset[vehicle] + demand.wander[vehicle] * np.sin(phase)
    vx = _grouped_gradient(cx, starts, ends, STEP_LENGTH)
    vy = _grouped_gradient(cy, starts, ends, STEP_LENGTH)
    ax = _grouped_gradient(vx, starts, ends, STEP_LENGTH)
    ay = _grouped_gradient(vy, starts, ends, STEP_LENGTH)

    # Crop to the recorded window and frames; keep each vehicle's first contiguous stretch.
    inside = (frame >= 1) & (frame <= plan.num_frames) & (cx >= 0) & (cx <= plan.window_length)
    cols = [frame, vehicle, cx, cy, length, width, direction, vx, vy, ax, ay, run_key]
    frame, vehicle, cx, cy, length, width, direction, vx, vy, ax, ay, run_key = (a[inside] for a in cols)
    run_key = np.cumsum(np.concatenate([[True], (run_key[1:] != run_key[:-1]) | (np.diff(frame) != 1)]))
    starts, ends = _runs(run_key)
    first_run = np.concatenate([[True], vehicle[starts][1:] != vehicle[starts][:-1]])
    keep = np.repeat(first_run, ends - starts)
    cols = [frame, vehicle, cx, cy, length, width, direction, vx, vy, ax, ay]
    frame, vehicle, cx, cy, length, width, direction, vx, vy, ax, ay = (a[keep] for a in cols)

    # The written box, rounded as highD writes it; everything geometric below is computed from it so
    # that a reader recomputing gaps or laneIds from the file gets the same numbers.
    x = np.round(cx - length / 2, 2)
    y = np.round(cy - width / 2, 2)
    cx, cy = x + length / 2, y + width / 2
    upper, lower = plan.markings(1), plan.markings(2)
    lane = lane_ids_from_y(cy, upper, lower)

    # Along the direction of travel (direction 1 drives towards -x).
    sign = np.where(direction == 2, 1.0, -1.0)
    s_centre = sign * cx
    s_front, s_rear = s_centre + length / 2, s_centre - length / 2
    v_along = sign * vx
    nb = _neighbour_table(frame, lane, s_centre, s_front, s_rear)
    pre = nb["preceding"]
    has_pre = pre >= 0
    pre_c = np.maximum(pre, 0)
    dhw = np.where(has_pre, s_rear[pre_c] - s_front, 0.0)
    speed = np.abs(vx)
    thw = np.where(has_pre & (speed > 1e-3), dhw / np.maximum(speed, 1e-3), 0.0)
    closing = v_along - v_along[pre_c]
    closing = np.where(has_pre & (np.abs(closing) > 1e-6), closing, np.inf)  # inf: no ttc
    ttc = dhw / closing
    pre_vx = np.where(has_pre, vx[pre_c], 0.0)

    # New ids 1.. by first frame (then by SUMO order), as highD numbers vehicles on appearance.
    starts, ends = _runs(vehicle)
    appearance = np.lexsort((vehicle[starts], frame[starts]))
    new_id_of_track = np.empty(len(starts), dtype=np.int64)
    new_id_of_track[appearance] = np.arange(1, len(starts) + 1)
    ids = np.repeat(new_id_of_track, ends - starts)

    def id_of(rows: np.ndarray) -> np.ndarray:
        return np.where(rows >= 0, ids[np.maximum(rows, 0)], 0)

    # "Left" is towards the median: laneId + 1 for direction 1, laneId - 1 for direction 2.
    def side(kind: str, left: bool) -> np.ndarray:
        up, down = nb[f"{kind}+1"], nb[f"{kind}-1"]
        return id_of(np.where((direction == 1) == left, up, down))

    sight_front = np.where(direction == 2, plan.window_length - cx, cx)
    tracks = pd.DataFrame({
        "frame": frame, "id": ids, "x": x, "y": y, "width": length, "height": width,
        "xVelocity": vx, "yVelocity": vy, "xAcceleration": ax, "yAcceleration": ay,
        "frontSightDistance": sight_front, "backSightDistance": plan.window_length - sight_front,
        "dhw": dhw, "thw": thw, "ttc": ttc, "precedingXVelocity": pre_vx,
        "precedingId": id_of(pre), "followingId": id_of(nb["following"]),
        "leftPrecedingId": side("prec", True), "leftAlongsideId": side("along", True),
        "leftFollowingId": side("foll", True), "rightPrecedingId": side("prec", False),
        "rightAlongsideId": side("along", False), "rightFollowingId": side("foll", False),
        "laneId": lane,
    })  # fmt: skip
    tracks = tracks.iloc[np.lexsort((frame, ids))].reset_index(drop=True)
    vehicle_of_id = vehicle[starts][np.argsort(new_id_of_track)]
    return _tracks_meta(tracks, demand, vehicle_of_id), tracks[list(TRACKS_COLUMNS)]


def _tracks_meta(tracks: pd.DataFrame, demand: Demand, demand_index: np.ndarray) -> pd.DataFrame:
    """tracksMeta of tracks sorted by (id, frame); ``demand_index[k]`` is the vehicle of id k + 1."""
    ids = tracks["id"].to_numpy()
    starts, ends = _runs(ids)
    frame = tracks["frame"].to_numpy()
    x = tracks["x"].to_numpy()
    # highD documents the speed summaries "in driving direction": magnitudes, so that a direction-1
    # vehicle's min is its slowest like everyone else's (xVelocity itself stays signed).
    speed = np.abs(tracks["xVelocity"].to_numpy())

    def positive_min(column: str) -> np.ndarray:
        v = tracks[column].to_numpy()
        m = np.minimum.reduceat(np.where(v > 0, v, np.inf), starts)
        return np.where(np.isfinite(m), m, -1.0)

    # numLaneChanges is highD's own tracksMeta column, which highD counts on its laneId (the lane of the
    # box), so the synthetic files do too; the episodes' lane changes are another definition, on the road
    # frame's lane of the centre (hdsumo.env.trace.lane_changes), and do not read this column
    lane = tracks["laneId"].to_numpy()
    changes = np.concatenate([[0], (lane[1:] != lane[:-1]) & (ids[1:] == ids[:-1])])
    count = ends - starts
    return pd.DataFrame({
        "id": ids[starts], "width": tracks["width"].to_numpy()[starts],
        "height": tracks["height"].to_numpy()[starts], "initialFrame": frame[starts],
        "finalFrame": frame[ends - 1], "numFrames": count,
        "class": np.where(demand.truck[demand_index], "Truck", "Car"),
        "drivingDirection": demand.direction[demand_index],
        "traveledDistance": np.abs(x[ends - 1] - x[starts]),
        **dict(zip(SPEED_SUMMARY_COLUMNS, speed_summaries(speed, starts), strict=True)),
        "minDHW": positive_min("dhw"), "minTHW": positive_min("thw"), "minTTC": positive_min("ttc"),
        "numLaneChanges": np.add.reduceat(changes, starts),
    })[list(TRACKS_META_COLUMNS)]  # fmt: skip


def recording_meta(plan: RecordingPlan, tracks_meta: pd.DataFrame) -> RecordingMeta:
    """The recordingMeta row of a synthesized recording."""
    trucks = int((tracks_meta["class"] == "Truck").sum())
    return RecordingMeta(
        id=plan.recording_id, frame_rate=FRAME_RATE, location_id=plan.location.id,
        speed_limit=round(plan.location.speed_limit, 2) if plan.location.has_speed_limit else -1.0,
        month=plan.month, week_day=plan.week_day, start_time=plan.start_time, duration=plan.duration,
        total_driven_distance=float(tracks_meta["traveledDistance"].sum()),
        total_driven_time=float(tracks_meta["numFrames"].sum() / FRAME_RATE),
        num_vehicles=len(tracks_meta), num_cars=len(tracks_meta) - trucks, num_trucks=trucks,
        upper_lane_markings=plan.markings(1), lower_lane_markings=plan.markings(2),
    )  # fmt: skip
