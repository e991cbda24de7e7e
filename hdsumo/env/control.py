"""How the ego is controlled: the action variants, their ranges and grid, and the decision interval.

One frozen :class:`ControlConfig` owns them: the environment maps actions through it
(:meth:`ControlConfig.to_acceleration`), a policy saves it beside its weights, and the expert dataset and
the Human baseline decide at its interval (:func:`decision_frames`).

A continuous action is a pair in [-1, 1], the accelerations (a_lon, a_lat) as fractions of
(``max_acc_lon``, ``max_acc_lat``); a discrete one is an index into the lon-major grid
``discrete_acc_lon x discrete_acc_lat``. The defaults (see :mod:`hdsumo.env` for why these ranges) are
stated here only; the environment, the training run and the dataset take theirs from this class.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from gymnasium import spaces

from hdsumo.common.checks import is_whole

ACTION_TYPES = ("continuous", "discrete")


MAX_FRAMES_PER_ACTION = 250  # [frames] 10 s at 25 Hz: a driver deciding less often is no driver (default 5)
MAX_ACCELERATION = 20.0  # [m/s^2] an action range's bound: 2 g, beyond any car's braking or grip
MAX_GRID_LEVELS = 64  # accelerations per axis of the discrete grid (default 6 x 3): 4096 actions at most


def check_frames_per_action(value: Any) -> int:
    """``value`` as an int; raises ValueError unless it is a whole number (not a bool) from 1 to
    :data:`MAX_FRAMES_PER_ACTION`."""
    if not is_whole(value) or value < 1:
        raise ValueError(f"frames_per_action must be a whole number >= 1, got {value!r}")
    if value > MAX_FRAMES_PER_ACTION:
        raise ValueError(f"frames_per_action must be at most {MAX_FRAMES_PER_ACTION} frames, got {value!r}")
    return int(value)


HIGHD_FRAME_RATE = 25  # [Hz] highD's video rate: recordings, scenarios and the env step at its frames
FRAME_S = 1.0 / HIGHD_FRAME_RATE  # [s] one frame


def interval_remains(frame: Any, last: Any, k: int) -> Any:
    """Whether a vehicle recorded until frame ``last`` has a whole interval of ``k`` frames left at
    ``frame``: it decides there (an ego whose log runs out sooner is truncated). Arrays or numbers."""
    return frame + k <= last


def decision_frames(frame: np.ndarray, first: np.ndarray, last: np.ndarray, k: int) -> np.ndarray:
    """Where a vehicle recorded over frames [first, last] decides: every ``k`` frames from its first, while
    a whole interval of ``k`` frames remains. All arrays share one shape; returns bools of that shape."""
    frame = np.asarray(frame)
    return ((frame - first) % k == 0) & interval_remains(frame, last, k)


@dataclass(frozen=True)
class ControlConfig:
    """The action variant, its ranges [m/s^2] and grid [m/s^2], and the decision interval [frames]."""

    action_type: str = "continuous"  # "continuous" | "discrete"
    max_acc_lon: float = 4.0  # [m/s^2] continuous action +-1 along the road
    max_acc_lat: float = 1.5  # [m/s^2] continuous action +-1 across the road (positive left)
    discrete_acc_lon: tuple[float, ...] = (-4.0, -2.0, -1.0, 0.0, 1.0, 2.0)  # [m/s^2]
    discrete_acc_lat: tuple[float, ...] = (-1.0, 0.0, 1.0)  # [m/s^2]
    frames_per_action: int = 5  # [frames] an action is held this long (0.2 s at 25 Hz)

    def __post_init__(self) -> None:
        if self.action_type not in ACTION_TYPES:
            raise ValueError(f"action_type must be 'continuous' or 'discrete', got {self.action_type!r}")
        if not 0 < self.max_acc_lon <= MAX_ACCELERATION or not 0 < self.max_acc_lat <= MAX_ACCELERATION:
            raise ValueError(
                f"max_acc_lon and max_acc_lat must be positive and at most {MAX_ACCELERATION:g} m/s², "
                f"got {self.max_acc_lon!r} and {self.max_acc_lat!r}"
            )
        for name in ("discrete_acc_lon", "discrete_acc_lat"):
            grid = tuple(float(v) for v in getattr(self, name))
            if not 1 <= len(grid) <= MAX_GRID_LEVELS:
                raise ValueError(f"{name} must hold 1 to {MAX_GRID_LEVELS} accelerations, got {len(grid)}")
            object.__setattr__(self, name, grid)
        object.__setattr__(self, "frames_per_action", check_frames_per_action(self.frames_per_action))

    @property
    def env_kwargs(self) -> dict[str, Any]:
        """The :class:`hdsumo.env.EnvConfig` keywords that set this control."""
        return asdict(self)

    @property
    def scale(self) -> np.ndarray:
        """(max_acc_lon, max_acc_lat) [m/s^2], shape (2,): accelerations / scale are continuous actions."""
        return np.array([self.max_acc_lon, self.max_acc_lat], dtype=np.float32)

    @property
    def n_discrete(self) -> int:
        return len(self.discrete_acc_lon) * len(self.discrete_acc_lat)

    def action_space(self) -> spaces.Space:
        """``Box(-1, 1, (2,))`` for continuous actions, ``Discrete(n_discrete)`` for grid indices."""
        if self.action_type == "continuous":
            return spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        return spaces.Discrete(self.n_discrete)

    def to_acceleration(self, action: Any) -> tuple[float, float]:
        """One environment action -> (a_lon, a_lat) [m/s^2]; raises ValueError for a malformed one."""
        if self.action_type == "discrete":
            a = np.asarray(action)
            if a.size != 1 or not np.issubdtype(a.dtype, np.integer) or not 0 <= int(a) < self.n_discrete:
                raise ValueError(f"action must be an integer in [0, {self.n_discrete}), got {action!r}")
            i, j = divmod(int(a), len(self.discrete_acc_lat))
            return self.discrete_acc_lon[i], self.discrete_acc_lat[j]
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (2,):
            raise ValueError(f"action must have shape (2,), got {a.shape}")
        # plain floats: the values np.clip and numpy's products give, without numpy's per-call cost (about
        # 10 % of the Python time of an environment step went to these few small-array calls)
        lon, lat = a.tolist()
        if not (math.isfinite(lon) and math.isfinite(lat)):
            raise ValueError(f"action must be finite, got {[lon, lat]}")
        return min(max(lon, -1.0), 1.0) * self.max_acc_lon, min(max(lat, -1.0), 1.0) * self.max_acc_lat

    def from_env(self, actions: np.ndarray) -> np.ndarray:
        """Environment actions (continuous (B, 2) or grid indices (B,)) -> accelerations (B, 2) [m/s^2]."""
        if self.action_type == "continuous":
            return np.clip(np.asarray(actions, dtype=np.float32).reshape(-1, 2), -1.0, 1.0) * self.scale
        return self.grid()[np.asarray(actions, dtype=np.int64).reshape(-1)].astype(np.float32)

    def to_env(self, acc: np.ndarray) -> np.ndarray:
        """Accelerations (B, 2) [m/s^2] -> continuous actions (B, 2) in [-1, 1] or grid indices (B,)."""
        acc = np.asarray(acc, dtype=np.float64).reshape(-1, 2)
        if self.action_type == "continuous":
            scale = np.array([self.max_acc_lon, self.max_acc_lat])
            return np.clip(acc / scale, -1.0, 1.0).astype(np.float32)
        i = np.abs(acc[:, :1] - np.array(self.discrete_acc_lon)[None]).argmin(axis=1)
        j = np.abs(acc[:, 1:] - np.array(self.discrete_acc_lat)[None]).argmin(axis=1)
        return (i * len(self.discrete_acc_lat) + j).astype(np.int64)

    def grid(self) -> np.ndarray:
        """Accelerations of the discrete actions, shape (n, 2), in index order."""
        lon, lat = np.meshgrid(self.discrete_acc_lon, self.discrete_acc_lat, indexing="ij")
        return np.stack([lon.ravel(), lat.ravel()], axis=1)

    @classmethod
    def fitted(
        cls, acc: np.ndarray, n_lon: int = 7, lat_quantiles: tuple[float, ...] = (0.9, 0.99), **fields: Any
    ) -> ControlConfig:
        """A discrete control whose grid fits expert accelerations ``acc`` (M, 2) [m/s^2].

        The fixed grid's 1 m/s^2 spacing snaps almost every highway label to (0, 0), so a discrete learner
        would learn to do nothing. Each axis instead gets the levels of a Lloyd-Max quantiser of the labels
        (1-D k-means from their quantiles: the levels that minimise the squared snapping error). Along the
        road the labels' own asymmetry is kept (drivers brake harder than they speed up), plus hard braking
        at ``-max_acc_lon``, which the labels rarely show but a closed-loop driver must have. Across the road
        the levels are 0 and the ``lat_quantiles`` of the labels' magnitudes, mirrored: the small corrections
        of lane keeping (90th percentile) and the peaks of lane changes (99th). A quantiser there would
        spend its levels on the pile of near-zero labels and leave lane changes out of reach (one fitted as
        the labels are gave -0.55 and +0.09 m/s^2: steering one way only).
        """
        spec = cls("discrete", **fields)
        acc = np.asarray(acc, dtype=np.float64).reshape(-1, 2)
        lon = _lloyd_max(np.clip(acc[:, 0], -spec.max_acc_lon, spec.max_acc_lon), n_lon)
        reach = np.quantile(np.abs(np.clip(acc[:, 1], -spec.max_acc_lat, spec.max_acc_lat)), lat_quantiles)
        folded = {round(float(v), 3) for v in reach} - {0.0}
        lat = sorted({0.0, *folded, *(-v for v in folded)})
        lon = sorted({-spec.max_acc_lon, *lon})
        return cls("discrete", **(fields | {"discrete_acc_lon": tuple(lon), "discrete_acc_lat": tuple(lat)}))


def _lloyd_max(x: np.ndarray, n: int, iterations: int = 100) -> list[float]:
    """``n`` ascending levels of the 1-D Lloyd-Max quantiser of ``x`` (rounded to 1 mm/s^2, duplicates
    merged), started from the quantiles at (i + 0.5) / n."""
    if n < 1 or len(x) == 0:
        raise ValueError(f"a fitted grid needs n >= 1 levels and some labels (n={n}, {len(x)} labels)")
    levels = np.unique(np.quantile(x, (np.arange(n) + 0.5) / n))
    if len(levels) < n:  # labels piled on a few values (highD rounds speeds): spread the rest evenly
        levels = np.unique(np.concatenate([levels, np.linspace(x.min(), x.max(), n - len(levels) + 2)[1:-1]]))
    n = len(levels)
    for _ in range(iterations):
        cell = np.searchsorted((levels[1:] + levels[:-1]) / 2, x)
        sums = np.bincount(cell, weights=x, minlength=n)
        counts = np.bincount(cell, minlength=n)
        new = np.where(counts > 0, sums / np.maximum(counts, 1), levels)
        if np.allclose(new, levels, atol=1e-6):
            break
        levels = np.sort(new)
    return sorted({round(float(v), 3) for v in levels})
