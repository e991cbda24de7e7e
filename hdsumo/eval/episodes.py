"""The episode row: the one builder of the table row every evaluated episode becomes (a policy's, the Human
baseline's, a failed one's), with its declared columns (:func:`episode_columns`), and the columns of the
paper table's every-vehicle rows (:data:`ALL_VEHICLE_COLUMNS`, a subset).

A row's lane changes and distance are its trace's (:func:`hdsumo.env.trace.lane_changes`,
:func:`hdsumo.env.trace.distance`: one definition each, whoever drove); its events are
:func:`hdsumo.env.trace.episode_events`'.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
import pandas as pd

from hdsumo.env.trace import EVENT_COLUMNS, Trace
from hdsumo.eval.metrics import EPISODE_METRICS, SAMPLES
from hdsumo.eval.realism import COLUMN, FEATURES, realism_record

Columns = tuple[tuple[str, str], ...]
"""(name, dtype) of each column, in order; dtype "list" is a float list (per-step series)."""

KEY_COLUMNS: Columns = (
    ("policy", "str"),  # its label (hdsumo.eval.metrics.HUMAN: the recorded driver)
    ("algo", "str"),
    ("recording", "str"),
    ("ego_id", "int64"),
    ("seed", "int64"),  # hdsumo.eval.plan.episode_seed
    ("status", "str"),  # "ok" or "error"
    ("error", "str"),  # the exception of a failed episode, "" otherwise
)
FAILED_COLUMNS: Columns = (
    ("policy", "str"),
    ("recording", "str"),
    ("ego_id", "int64"),
    ("rollout", "int64"),
    ("seed", "int64"),
    ("status", "str"),
    ("error", "str"),
)
"""A failed episode's row, in order."""
ALL_VEHICLE_COLUMNS: Columns = (
    ("policy", "str"),
    ("recording", "str"),
    ("ego_id", "int64"),
    ("collision", "float64"),
    ("distance", "float64"),
    ("lane_changes", "float64"),
    ("samples_speed", "list"),
    ("samples_acc_lon", "list"),
)
"""A row of :func:`all_vehicle_rows` (every recorded vehicle), in order."""


def episode_columns() -> Columns:
    """A finished episode's row, in order: key and status, events, every episode metric (float), every
    sample series and realism feature (lists), wall time [s] and the rollout's index. Read from the metric
    registries, so that a metric registered later is declared as well."""
    return (
        *KEY_COLUMNS,
        *EVENT_COLUMNS,
        *((name, "float64") for name in EPISODE_METRICS),
        *((f"samples_{name}", "list") for name in SAMPLES),
        *((f"{COLUMN}{f.name}", "list") for f in FEATURES if not f.bernoulli),  # the per-step ones
        ("wall_s", "float64"),
        ("rollout", "int64"),
    )


def episode_row(
    label: str,
    algo: str,
    recording: str,
    ego: int,
    seed: int,
    rollout: int,
    trace: Trace,
    events: dict[str, Any],
    wall: float,
) -> dict[str, Any]:
    """One finished episode's row (:func:`episode_columns`): its key, its events
    (:func:`hdsumo.env.trace.episode_events`), :func:`episode_record`, the realism
    score's step features (:func:`hdsumo.eval.realism.realism_record`) and wall time [s]."""
    row: dict[str, Any] = {
        "policy": label,
        "algo": algo,
        "recording": recording,
        "ego_id": int(ego),
        "seed": int(seed),
        "status": "ok",
        "error": "",
        **events,
        **episode_record(trace),
        **realism_record(trace),
        "wall_s": wall,
        "rollout": int(rollout),
    }
    return check_row(row, episode_columns())


def all_vehicle_rows(
    label: str,
    recording: str,
    vehicles: np.ndarray,
    counts: np.ndarray,
    speeds: list[np.ndarray],
    accelerations: list[np.ndarray],
) -> pd.DataFrame:
    """The every-vehicle rows of one recording (:data:`ALL_VEHICLE_COLUMNS`), a row per vehicle: its id
    (``vehicles``, (n,)), its (distance [m], lane changes) (``counts``, (n, 2)), its speeds [km/h] and
    longitudinal accelerations [m/s^2] at its decision steps (n arrays each); no collisions."""
    rows = pd.DataFrame(
        {
            "policy": label,
            "recording": recording,
            "ego_id": np.asarray(vehicles).astype(np.int64),
            "collision": 0.0,
            "distance": counts[:, 0] if len(counts) else np.zeros(0),
            "lane_changes": counts[:, 1] if len(counts) else np.zeros(0),
            "samples_speed": [np.asarray(v).astype(np.float32) for v in speeds],
            "samples_acc_lon": [np.asarray(a).astype(np.float32) for a in accelerations],
        }
    )
    check_columns(rows.columns, ALL_VEHICLE_COLUMNS, "every-vehicle episode rows")
    return rows


def episode_record(trace: Trace) -> dict[str, object]:
    """Every episode metric (floats) and every sample series (float32 lists, key ``samples_<name>``); an
    episode row adds the realism score's step features (:func:`hdsumo.eval.realism.realism_record`)."""
    row: dict[str, object] = {name: float(m.fn(trace)) for name, m in EPISODE_METRICS.items()}
    for name, m in SAMPLES.items():
        row[f"samples_{name}"] = np.asarray(m.fn(trace), dtype=np.float32).tolist()
    return row


def failed_row(label: str, recording: str, ego: int, rollout: int, seed: int, error: str) -> dict[str, Any]:
    """A failed episode's row (:data:`FAILED_COLUMNS`)."""
    row = {
        "policy": label,
        "recording": recording,
        "ego_id": int(ego),
        "rollout": int(rollout),
        "seed": int(seed),
        "status": "error",
        "error": error,
    }
    return check_row(row, FAILED_COLUMNS)


_TYPES: dict[str, tuple[type, ...]] = {
    "str": (str,),
    "int64": (int, np.integer),
    "float64": (float, int, np.floating, np.integer),
    "bool": (bool, np.bool_),
    "list": (list, np.ndarray),
}


def check_row(row: dict[str, Any], columns: Columns) -> dict[str, Any]:
    """``row``, if its names are ``columns``' in their order and each value is of its column's dtype;
    raises ValueError naming the missing, extra, misplaced or mistyped columns."""
    check_columns(list(row), columns, "episode row")
    for name, dtype in columns:
        value = row[name]
        numeric_bool = dtype in ("int64", "float64") and isinstance(value, bool)
        if not isinstance(value, _TYPES[dtype]) or numeric_bool:
            what = f"{type(value).__name__} {value!r}"
            raise ValueError(f"episode row: column {name!r} holds {what}, not {dtype}")
    return row


def check_columns(names: Iterable[str], columns: Columns, what: str) -> None:
    """Raises ValueError unless ``names`` are ``columns``' names in their order, naming the difference."""
    names, declared = list(names), [name for name, _ in columns]
    if names == declared:
        return
    missing = [n for n in declared if n not in names]
    extra = [n for n in names if n not in declared]
    if missing or extra:
        raise ValueError(f"{what}: missing columns {missing}, unknown columns {extra}")
    raise ValueError(f"{what}: columns out of the declared order {declared}")
