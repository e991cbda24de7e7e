"""Expert state-action pairs from recordings, computed with the environment's own observation function.

For every recorded vehicle and every decision step (:func:`hdsumo.env.control.decision_frames`: every
``frames_per_action`` frames from its first frame, while a whole interval remains), the observation is
:func:`hdsumo.env.observation.observe` of the recorded snapshot of its carriageway, and the action is the mean
acceleration over the interval, ``(v(f + k) - v(f)) / (k dt)`` along and across the road [m/s^2] — the
accelerations that take the environment's point-mass ego from one recorded velocity to the next
(:func:`hdsumo.datatypes.dynamics.inverse`). Both read the recording's road-frame log (``Scenario.road_log``).
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import hdsumo
from hdsumo.common.atomic import replacing, write_text
from hdsumo.common.paths import SCENARIO_ROOT
from hdsumo.converters.highd_format import VEHICLE_CLASSES
from hdsumo.datatypes import dynamics
from hdsumo.datatypes.scenario import Scenario, load_scenario
from hdsumo.env.control import ControlConfig, check_frames_per_action, decision_frames
from hdsumo.env.observation import ObservationConfig, feature_names, observe_frames


@dataclass(frozen=True)
class DatasetConfig:
    frames_per_action: int = ControlConfig.frames_per_action  # [frames] decision interval
    observation: ObservationConfig = field(default_factory=ObservationConfig)
    # Whose pairs: the observation carries no class or size, so a dataset of cars and trucks teaches a blend;
    # the env's egos are cars. The other classes are still everyone's neighbours.
    classes: tuple[str, ...] = ("Car",)

    def __post_init__(self) -> None:
        object.__setattr__(self, "frames_per_action", check_frames_per_action(self.frames_per_action))
        object.__setattr__(self, "classes", tuple(str(c) for c in self.classes))
        if not self.classes or not set(self.classes) <= set(VEHICLE_CLASSES):
            raise ValueError(f"classes must be a non-empty subset of {VEHICLE_CLASSES}, got {self.classes}")


@dataclass
class ExpertDataset:
    """State-action pairs; arrays share their first dimension M (one row per vehicle and decision step).

    Attributes:
        obs: (M, OBS_DIM) float32, raw units (see :mod:`hdsumo.env.observation`).
        actions: (M, 2) float32, (a_lon, a_lat) [m/s^2].
        episode_starts: (M,) bool, True at each vehicle's first decision step.
        recording: (M,) int16 recording ids; vehicle: (M,) int32 ids; frame: (M,) int32.
        obs_mean, obs_std: (OBS_DIM,) normalisation statistics (std floored at 1e-6).
    """

    obs: np.ndarray
    actions: np.ndarray
    episode_starts: np.ndarray
    recording: np.ndarray
    vehicle: np.ndarray
    frame: np.ndarray
    obs_mean: np.ndarray
    obs_std: np.ndarray
    config: DatasetConfig = field(default_factory=DatasetConfig)

    def __len__(self) -> int:
        return len(self.obs)

    def save(self, path: Path | str) -> Path:
        """Write ``path`` (.npz) and, beside it, ``<path>.json`` with config and feature names."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {
            k: getattr(self, k)
            for k in (
                "obs",
                "actions",
                "episode_starts",
                "recording",
                "vehicle",
                "frame",
                "obs_mean",
                "obs_std",
            )
        }
        meta = {
            "config": asdict(self.config),
            "features": feature_names(),
            "size": len(self),
            "recordings": sorted({int(r) for r in np.unique(self.recording)}),
            "hdsumo_version": hdsumo.__version__,
        }
        write_text(path.with_suffix(".json"), json.dumps(meta, indent=2))
        with replacing(path) as tmp:  # last: the .npz is what readers look for
            np.savez_compressed(tmp, **arrays)
        return path

    @classmethod
    def load(cls, path: Path | str) -> ExpertDataset:
        """What :meth:`save` wrote; raises ValueError naming the file that is missing, truncated (an
        interrupted save, a full disk) or not an expert dataset, with what to do."""
        path = Path(path)
        again = "delete it (and its .json) to build the expert data again"
        try:
            with np.load(path, allow_pickle=False) as z:  # arrays only: a pickled object could run code
                arrays = {k: z[k] for k in z.files}
        # numpy raises whatever damaged bytes lead its zip, zlib or header parser to (BadZipFile,
        # zlib.error, tokenize's TokenError, ...): any of them means the same to the user
        except Exception as err:
            raise ValueError(
                f"{path}: truncated or corrupt expert data ({type(err).__name__}); {again}"
            ) from None
        rows = ("obs", "actions", "episode_starts", "recording", "vehicle", "frame")
        if missing := sorted({*rows, "obs_mean", "obs_std"} - set(arrays)):
            raise ValueError(f"{path}: not expert data, no array(s) {missing}; {again}")
        if len({len(arrays[k]) for k in rows}) != 1 or arrays["obs"].ndim != 2:
            shapes = {k: arrays[k].shape for k in rows}
            raise ValueError(f"{path}: arrays of different lengths {shapes}; {again}")
        meta_file = path.with_suffix(".json")
        try:
            cfg = json.loads(meta_file.read_text())["config"]
            config = DatasetConfig(
                cfg["frames_per_action"],
                ObservationConfig(**cfg["observation"]),
                tuple(cfg.get("classes", VEHICLE_CLASSES)),  # written before the field held every class
            )
        except (OSError, ValueError, KeyError, TypeError, AttributeError) as err:
            raise ValueError(
                f"{meta_file}: missing or corrupt ({type(err).__name__}: {err}); {again}"
            ) from None
        return cls(**{k: arrays[k] for k in (*rows, "obs_mean", "obs_std")}, config=config)


def scenario_pairs(
    scenario: Scenario, config: DatasetConfig, vehicles: Iterable[int] | None = None
) -> dict[str, np.ndarray]:
    """The raw pairs of one scenario (keys as :class:`ExpertDataset`'s per-row arrays), in recorded order.

    Args:
        scenario: a loaded scenario.
        config: decision interval, observation settings and the classes whose pairs are kept.
        vehicles: only these vehicles' pairs (whatever their class; the Human baseline of a few egos
            observes only the frames where they decide). None: every vehicle of ``config.classes``.
    """
    k = config.frames_per_action
    traj = scenario.trajectories
    if vehicles is None:
        wanted = traj["class"].astype(str).isin(config.classes).to_numpy()
    else:
        wanted = np.isin(traj["id"].to_numpy(), np.fromiter(vehicles, dtype=np.int64))
    out: dict[str, list[np.ndarray]] = {
        n: [] for n in ("obs", "actions", "episode_starts", "vehicle", "frame")
    }
    for direction in (1, 2):
        on_dir = traj["direction"].to_numpy() == direction
        sub = traj[on_dir]
        if len(sub) == 0:
            continue
        road = scenario.road(direction)
        ids = sub["id"].to_numpy()
        frame = sub["frame"].to_numpy()
        snap_all = scenario.road_log.take(on_dir)
        # per-vehicle order (id, frame): the row k frames later is k places further on
        by_vehicle = np.lexsort((frame, ids))
        place = np.empty_like(by_vehicle)
        place[by_vehicle] = np.arange(len(by_vehicle))
        _, start, inverse, count = np.unique(
            ids[by_vehicle], return_index=True, return_inverse=True, return_counts=True
        )
        f_sorted = frame[by_vehicle]
        first = np.empty(len(sub), dtype=np.int64)
        last = np.empty(len(sub), dtype=np.int64)
        first[by_vehicle] = f_sorted[start][inverse]
        last[by_vehicle] = f_sorted[start + count - 1][inverse]
        decide = decision_frames(frame, first, last, k) & wanted[on_dir]
        rows = np.flatnonzero(decide)
        later = by_vehicle[place[rows] + k]
        dt = k * scenario.step_length
        v_lon, v_lat = snap_all.v_lon, snap_all.v_lat
        actions = np.stack(dynamics.inverse(v_lon[rows], v_lat[rows], v_lon[later], v_lat[later], dt), axis=1)
        # each deciding row observed among its frame's vehicles (sub is sorted by frame), every frame in one
        # batched call (a frame's own call cost more in numpy's overhead than in its arithmetic)
        bounds = np.flatnonzero(np.diff(frame)) + 1
        starts = np.concatenate([[0], bounds])
        ends = np.concatenate([bounds, [len(sub)]])
        of_frame = np.searchsorted(starts, rows, side="right") - 1
        obs = observe_frames(snap_all, rows, starts[of_frame], ends[of_frame], road, config.observation)
        out["obs"].append(obs)
        out["actions"].append(actions)
        out["episode_starts"].append(frame[rows] == first[rows])
        out["vehicle"].append(ids[rows])
        out["frame"].append(frame[rows])
    return {n: np.concatenate(v) if v else np.zeros((0,)) for n, v in out.items()}


def _recording_pairs(sc: Scenario, config: DatasetConfig) -> dict[str, np.ndarray]:
    """One scenario's pairs as the dataset holds them: by vehicle and frame, with the recording id."""
    pairs = scenario_pairs(sc, config)
    order = np.lexsort((pairs["frame"], pairs["vehicle"]))
    pairs = {n: v[order] for n, v in pairs.items()}
    pairs["recording"] = np.full(len(order), int(sc.info["recording_id"]), dtype=np.int16)
    return pairs


@dataclass(frozen=True)
class _PairsJob:
    """One scenario's pairs, computed by a worker: from its folder, or (Ray) from its shipped files."""

    index: int  # its place in the dataset
    folder: str
    config: DatasetConfig
    shipped: Any = None  # hdsumo.data.backends.Files on Ray

    def describe(self) -> str:
        """What the job stands for, in a backend's error message."""
        return f"the expert pairs of {Path(self.folder).name}"


def _job_pairs(job: _PairsJob) -> tuple[int, dict[str, np.ndarray]]:
    from hdsumo.data.backends import materialise

    folder = materialise(job.shipped) if job.shipped is not None else Path(job.folder)
    return job.index, _recording_pairs(load_scenario(folder), job.config)


def _parallel_pairs(
    scenarios: list[str | Path | Scenario],
    config: DatasetConfig,
    root: str | Path,
    backend: str,
    workers: int,
    ray_address: str | None,
) -> list[dict[str, np.ndarray]]:
    """Each scenario's pairs computed by a worker of ``backend``, returned in the order given."""
    from hdsumo.data.backends import RayMapper, Tick, backend_mapper
    from hdsumo.datatypes.scenario import resolve_scenario, scenario_files

    parts: dict[int, dict[str, np.ndarray]] = {}
    with backend_mapper(backend, workers, ray_address) as map_:
        jobs = []
        for i, item in enumerate(scenarios):
            folder = item.folder if isinstance(item, Scenario) else resolve_scenario(item, root)
            shipped = None
            if isinstance(map_, RayMapper):  # the scenario lives here only: its files travel with the job
                sc = item if isinstance(item, Scenario) else load_scenario(folder)
                shipped = map_.ship(sc.folder, scenario_files(sc))
            jobs.append(_PairsJob(i, str(folder), config, shipped))
        for result in map_(_job_pairs, jobs):
            if not isinstance(result, Tick):  # a local pool also yields progress ticks
                parts[result[0]] = result[1]
    return [parts[i] for i in range(len(scenarios))]


def build_dataset(
    scenarios: Iterable[str | Path | Scenario],
    config: DatasetConfig | None = None,
    root: str | Path = SCENARIO_ROOT,
    *,
    workers: int = 1,
    backend: str = "local",
    ray_address: str | None = None,
) -> ExpertDataset:
    """Expert pairs of every vehicle of the given scenarios, ordered by recording, vehicle and frame.

    With ``workers`` > 1 or ``backend="ray"`` each scenario's pairs are computed by a worker (a local
    process pool, or Ray at ``ray_address``, to which each scenario's files are shipped) and joined in the
    order given: the same dataset as a serial build.
    """
    config = config or DatasetConfig()
    items = list(scenarios)
    if not items:
        raise ValueError("build_dataset needs at least one scenario")
    if workers > 1 or backend != "local":
        parts = _parallel_pairs(items, config, root, backend, workers, ray_address)
    else:
        parts = [
            _recording_pairs(i if isinstance(i, Scenario) else load_scenario(i, root), config) for i in items
        ]
    cat = {n: np.concatenate([p[n] for p in parts]) for n in parts[0]}
    obs = cat["obs"].astype(np.float32)
    return ExpertDataset(
        obs=obs,
        actions=cat["actions"].astype(np.float32),
        episode_starts=cat["episode_starts"].astype(bool),
        recording=cat["recording"],
        vehicle=cat["vehicle"].astype(np.int32),
        frame=cat["frame"].astype(np.int32),
        obs_mean=obs.mean(axis=0),
        obs_std=np.maximum(obs.std(axis=0), 1e-6),
        config=config,
    )


def load_expert_data(
    recording_ids: Sequence[int],
    highd_dir: str | Path | None = None,
    root: str | Path = SCENARIO_ROOT,
    frames_per_action: int = ControlConfig.frames_per_action,
    classes: Sequence[str] = ("Car",),
    *,
    workers: int = 1,
    backend: str = "local",
    ray_address: str | None = None,
) -> ExpertDataset:
    """Expert pairs of the given recordings, converting (and, built-in, generating) missing scenarios.

    Args:
        recording_ids: highD recording ids, e.g. ``parse_recording_spec("1-15")``.
        highd_dir: highD folder; None: ``$HDSUMO_HIGHD_DIR``, else the built-in recordings.
        root: scenario root that holds (or receives) ``track_NN/``.
        frames_per_action: decision interval [frames], as the environment's.
        classes: the vehicle classes whose pairs are kept (the experts; egos are cars).
        workers, backend, ray_address: where the recordings' pairs are computed, one recording per
            worker (see :func:`build_dataset`); conversions run on this machine, on ``workers`` local
            processes with the local backend.
    """
    from hdsumo.data.builtin import ensure_scenarios  # converts what is missing, from highD or built-in files

    scenarios = ensure_scenarios(list(recording_ids), highd_dir, root, workers if backend == "local" else 1)
    config = DatasetConfig(frames_per_action=frames_per_action, classes=tuple(classes))
    return build_dataset(scenarios, config, root, workers=workers, backend=backend, ray_address=ray_address)
