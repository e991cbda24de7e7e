"""Closed-loop evaluation metrics: small pure functions over one episode's :class:`Trace`, and aggregates
over a table of episodes.

Three registries, each refusing duplicate names (as Waymax's metric registry):

- :data:`SAMPLES`: per-decision-step series of a trace (speed, acceleration, jerk, time headway), kept with
  every episode record so that distributions can be compared afterwards;
- :data:`EPISODE_METRICS`: one number per episode. NaN means "undefined for this episode" (Waymax's
  validity mask folded into the value), e.g. the minimum time-to-collision when the ego never closed in;
- :data:`AGGREGATES`: one number per group of episodes (a policy, a recording), the seed paper's table
  (collisions, mean velocity, mean acceleration, lane changes) plus what the field now reports: collisions
  per 1,000 km, nuPlan-style comfort, and Kuefler et al. (2017, ngsim_env)-style KL divergences of the
  emergent speed / acceleration / jerk / headway distributions from the human ones.

A policy's and a recorded driver's traces are built the same way (the observation the action was chosen on,
and the action, at every decision step), so every metric treats both alike.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd

from hdsumo.common.deprecation import moved_attributes
from hdsumo.env.trace import FEATURE_INDEX, V_LAT, V_LON, Trace

# nuPlan's ego_is_comfortable bounds (nuplan-devkit, planning/metrics config), on longitudinal acceleration,
# lateral acceleration and longitudinal jerk.
COMFORT_MIN_ACC_LON = -4.05  # [m/s^2]
COMFORT_MAX_ACC_LON = 2.40  # [m/s^2]
COMFORT_MAX_ABS_ACC_LAT = 4.89  # [m/s^2]
COMFORT_MAX_ABS_JERK_LON = 4.13  # [m/s^3]
HUMAN = "Human"
"""Label of the recorded drivers in episode tables."""
TTC_CRITICAL = 1.5  # [s] an episode whose minimum TTC falls below this counts as a near miss
MIN_HEADWAY_SPEED = 1.0  # [m/s] below this the time headway is undefined (a standstill is not "close")


@dataclass(frozen=True)
class Metric:
    """A registered metric: its function, unit and a one-line description."""

    name: str
    fn: Callable
    unit: str
    description: str


SAMPLES: dict[str, Metric] = {}
EPISODE_METRICS: dict[str, Metric] = {}
AGGREGATES: dict[str, Metric] = {}


def _register(registry: dict[str, Metric], name: str, unit: str, description: str):
    def wrap(fn: Callable) -> Callable:
        if name in registry:
            raise ValueError(f"metric {name!r} is registered twice")
        registry[name] = Metric(name, fn, unit, description)
        return fn

    return wrap


def sample(name: str, unit: str, description: str):
    """Register ``fn(trace) -> (n,) array`` under ``name`` in :data:`SAMPLES`."""
    return _register(SAMPLES, name, unit, description)


def episode_metric(name: str, unit: str, description: str):
    """Register ``fn(trace) -> float`` under ``name`` in :data:`EPISODE_METRICS`."""
    return _register(EPISODE_METRICS, name, unit, description)


def aggregate(name: str, unit: str, description: str):
    """Register ``fn(episodes, human) -> float`` under ``name`` in :data:`AGGREGATES`; ``episodes`` is a
    DataFrame of episode rows (:func:`hdsumo.eval.episodes.episode_row`), ``human`` the recorded drivers'
    rows of the same group (or None)."""
    return _register(AGGREGATES, name, unit, description)


# ---------------------------------------------------------------------------------------------- samples


@sample("speed", "km/h", "speed at each decision step")
def speed_kmh(trace: Trace) -> np.ndarray:
    return 3.6 * np.hypot(trace.obs[:, V_LON], trace.obs[:, V_LAT])


@sample("acc_lon", "m/s^2", "longitudinal acceleration held over each step")
def acc_lon(trace: Trace) -> np.ndarray:
    return trace.actions[:, 0].astype(np.float64)


@sample("jerk_lon", "m/s^3", "change of longitudinal acceleration between consecutive steps")
def jerk_lon(trace: Trace) -> np.ndarray:
    return np.diff(trace.actions[:, 0].astype(np.float64)) / trace.dt


def _neighbour(trace: Trace, slot: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(present, bumper-to-bumper gap [m], its relative v_lon [m/s]) of a same-lane neighbour, (T,) each."""
    f = FEATURE_INDEX
    present = trace.obs[:, f[f"{slot}.present"]] > 0.5
    return present, trace.obs[:, f[f"{slot}.gap"]], trace.obs[:, f[f"{slot}.rel_v_lon"]]


@sample("thw", "s", "time headway to the preceding vehicle, where there is one and the ego moves")
def time_headway(trace: Trace) -> np.ndarray:
    present, gap, _ = _neighbour(trace, "preceding")
    v = trace.obs[:, V_LON]
    ok = present & (v > MIN_HEADWAY_SPEED)
    return np.maximum(gap[ok], 0.0) / v[ok]


@sample("ttc", "s", "time to collision in the ego's lane, ahead or behind, wherever the gap closes")
def time_to_collision(trace: Trace) -> np.ndarray:
    # Behind counts too: a policy that brakes hard is hit by its (non-reacting, replayed) follower.
    out = []
    for slot, sign in (("preceding", -1.0), ("following", 1.0)):
        present, gap, rel_v = _neighbour(trace, slot)
        closing = sign * rel_v  # ahead: the ego is faster; behind: the follower is
        ok = present & (closing > 1e-3)
        out.append(np.maximum(gap[ok], 0.0) / closing[ok])
    return np.concatenate(out)


# ---------------------------------------------------------------------------------------------- episodes


def _nan_if_empty(x: np.ndarray, fn: Callable[[np.ndarray], float]) -> float:
    return float(fn(x)) if len(x) else float("nan")


@episode_metric("duration", "s", "episode length")
def duration(trace: Trace) -> float:
    return len(trace.obs) * trace.dt


@episode_metric("distance", "m", "distance driven along the road")
def distance(trace: Trace) -> float:
    # the trace's figure, measured by the one definition (hdsumo.env.trace.distance)
    return float(trace.distance)


@episode_metric("collision", "0/1", "the episode ended in a collision")
def collision(trace: Trace) -> float:
    return float(trace.collision_with != 0)


@episode_metric("off_road", "0/1", "the episode ended with the ego off the carriageway")
def off_road(trace: Trace) -> float:
    return float(trace.off_road)


@episode_metric("speed_mean", "km/h", "mean speed")
def speed_mean(trace: Trace) -> float:
    return _nan_if_empty(speed_kmh(trace), np.mean)


@episode_metric("speed_std", "km/h", "standard deviation of the speed")
def speed_std(trace: Trace) -> float:
    return _nan_if_empty(speed_kmh(trace), np.std)


@episode_metric("acc_lon_mean", "m/s^2", "mean signed longitudinal acceleration")
def acc_lon_mean(trace: Trace) -> float:
    return _nan_if_empty(acc_lon(trace), np.mean)


@episode_metric("acc_lon_abs_mean", "m/s^2", "mean absolute longitudinal acceleration")
def acc_lon_abs_mean(trace: Trace) -> float:
    return _nan_if_empty(np.abs(acc_lon(trace)), np.mean)


@episode_metric("acc_lat_abs_mean", "m/s^2", "mean absolute lateral acceleration")
def acc_lat_abs_mean(trace: Trace) -> float:
    return _nan_if_empty(np.abs(trace.actions[:, 1]), np.mean)


@episode_metric("jerk_lon_abs_mean", "m/s^3", "mean absolute longitudinal jerk")
def jerk_lon_abs_mean(trace: Trace) -> float:
    return _nan_if_empty(np.abs(jerk_lon(trace)), np.mean)


@episode_metric("lane_changes", "count", "lane changes")
def lane_changes(trace: Trace) -> float:
    # the trace's count, by the one definition (hdsumo.env.trace.lane_changes)
    return float(trace.lane_changes)


@episode_metric("ttc_min", "s", "minimum time to collision in the ego's lane (NaN: no gap ever closed)")
def ttc_min(trace: Trace) -> float:
    return _nan_if_empty(time_to_collision(trace), np.min)


@episode_metric("thw_min", "s", "minimum time headway (NaN: never followed anyone)")
def thw_min(trace: Trace) -> float:
    return _nan_if_empty(time_headway(trace), np.min)


@episode_metric("log_div_mean", "m", "mean distance from the recorded trajectory")
def log_div_mean(trace: Trace) -> float:
    err = trace.log_error[np.isfinite(trace.log_error)]
    return _nan_if_empty(err, np.mean)


@episode_metric("log_div_final", "m", "distance from the recorded trajectory at the last step with a log")
def log_div_final(trace: Trace) -> float:
    err = trace.log_error[np.isfinite(trace.log_error)]
    return float(err[-1]) if len(err) else float("nan")


@episode_metric("comfortable", "0/1", "accelerations and jerk stayed within nuPlan's comfort bounds")
def comfortable(trace: Trace) -> float:
    a = acc_lon(trace)
    ok = (
        np.all((a >= COMFORT_MIN_ACC_LON) & (a <= COMFORT_MAX_ACC_LON))
        and np.all(np.abs(trace.actions[:, 1]) <= COMFORT_MAX_ABS_ACC_LAT)
        and np.all(np.abs(jerk_lon(trace)) <= COMFORT_MAX_ABS_JERK_LON)
    )
    return float(ok)


# ---------------------------------------------------------------------------------------------- aggregates

# Fixed histogram bins, so that divergences are comparable between runs and policies.
HISTOGRAM_BINS: dict[str, np.ndarray] = {
    "speed": np.arange(0.0, 200.0 + 1e-9, 2.0),  # [km/h]
    "acc_lon": np.arange(-5.0, 5.0 + 1e-9, 0.1),  # [m/s^2]
    "jerk_lon": np.arange(-10.0, 10.0 + 1e-9, 0.1),  # [m/s^3] drivers' jerk is mostly within +-1
    "thw": np.arange(0.0, 10.0 + 1e-9, 0.25),  # [s]
}
KL_FLOOR = 1e-4
"""Probability floor of a histogram bin, so that a bin the policy never visits costs a finite amount."""


def histogram(samples: np.ndarray, bins: np.ndarray) -> np.ndarray:
    """Normalised histogram over ``bins`` (edges, shape (K + 1,)), outliers in the end bins, floored at
    :data:`KL_FLOOR`; shape (K,)."""
    x = np.clip(np.asarray(samples, dtype=np.float64), bins[0], bins[-1])
    counts = np.histogram(x, bins=bins)[0].astype(np.float64)
    p = counts / max(counts.sum(), 1.0)
    p = np.maximum(p, KL_FLOOR)
    return p / p.sum()


def kl_divergence(reference: np.ndarray, samples: np.ndarray, bins: np.ndarray) -> float:
    """KL(reference || samples) [nats] of the two sample sets' histograms; NaN if either is empty."""
    if len(reference) == 0 or len(samples) == 0:
        return float("nan")
    p, q = histogram(reference, bins), histogram(samples, bins)
    return float(np.sum(p * np.log(p / q)))


def pooled(episodes: pd.DataFrame, name: str) -> np.ndarray:
    """All episodes' samples of one :data:`SAMPLES` series, concatenated; shape (n,)."""
    col = episodes.get(f"samples_{name}")
    if col is None or len(col) == 0:
        return np.zeros(0)
    return np.concatenate([np.asarray(v, dtype=np.float64) for v in col])


def _mean(episodes: pd.DataFrame, column: str) -> float:
    values = episodes[column].to_numpy(dtype=np.float64) if len(episodes) else np.zeros(0)
    values = values[np.isfinite(values)]
    return float(values.mean()) if len(values) else float("nan")


@aggregate("episodes", "count", "episodes evaluated")
def agg_episodes(episodes: pd.DataFrame, human: pd.DataFrame | None) -> float:
    return float(len(episodes))


@aggregate("km", "km", "distance driven")
def agg_km(episodes: pd.DataFrame, human: pd.DataFrame | None) -> float:
    return float(episodes["distance"].sum() / 1000.0)


@aggregate("collisions", "count", "episodes ending in a collision")
def agg_collisions(episodes: pd.DataFrame, human: pd.DataFrame | None) -> float:
    return float(episodes["collision"].sum())


@aggregate("collision_rate", "per episode", "share of episodes ending in a collision")
def agg_collision_rate(episodes: pd.DataFrame, human: pd.DataFrame | None) -> float:
    return _mean(episodes, "collision")


def _fault_column(episodes: pd.DataFrame) -> np.ndarray:
    """1 where the ego caused its collision, 0 where another vehicle drove into it, NaN without one."""
    if "collision_at_fault" not in episodes or not len(episodes):
        return np.full(len(episodes), np.nan)
    return episodes["collision_at_fault"].to_numpy(dtype=np.float64)


@aggregate(
    "collisions_at_fault", "count", "collisions the ego caused (rear-ending, side-swiping, cutting in)"
)
def agg_collisions_at_fault(episodes: pd.DataFrame, human: pd.DataFrame | None) -> float:
    return float(np.sum(_fault_column(episodes) == 1.0))


@aggregate("collisions_not_at_fault", "count", "collisions where a (log-replayed) vehicle drove into the ego")
def agg_collisions_not_at_fault(episodes: pd.DataFrame, human: pd.DataFrame | None) -> float:
    return float(np.sum(_fault_column(episodes) == 0.0))


@aggregate("handed_over_per_episode", "vehicles", "vehicles handed over to SUMO's IDM (reactive traffic)")
def agg_handed_over(episodes: pd.DataFrame, human: pd.DataFrame | None) -> float:
    return _mean(episodes, "handed_over") if "handed_over" in episodes else 0.0


@aggregate("collisions_per_1000km", "per 1000 km", "collisions per 1,000 km driven")
def agg_collisions_per_km(episodes: pd.DataFrame, human: pd.DataFrame | None) -> float:
    km = agg_km(episodes, human)
    return agg_collisions(episodes, human) / km * 1000.0 if km > 0 else float("nan")


@aggregate("off_road_rate", "per episode", "share of episodes ending off the road")
def agg_off_road_rate(episodes: pd.DataFrame, human: pd.DataFrame | None) -> float:
    return _mean(episodes, "off_road")


@aggregate("speed_mean", "km/h", "mean velocity over all decision steps")
def agg_speed_mean(episodes: pd.DataFrame, human: pd.DataFrame | None) -> float:
    return _nan_if_empty(pooled(episodes, "speed"), np.mean)


@aggregate("acc_lon_mean", "m/s^2", "mean signed longitudinal acceleration over all steps")
def agg_acc_mean(episodes: pd.DataFrame, human: pd.DataFrame | None) -> float:
    return _nan_if_empty(pooled(episodes, "acc_lon"), np.mean)


@aggregate("acc_lon_abs_mean", "m/s^2", "mean absolute longitudinal acceleration over all steps")
def agg_acc_abs_mean(episodes: pd.DataFrame, human: pd.DataFrame | None) -> float:
    return _nan_if_empty(np.abs(pooled(episodes, "acc_lon")), np.mean)


@aggregate("jerk_lon_abs_mean", "m/s^3", "mean absolute longitudinal jerk over all steps")
def agg_jerk_abs_mean(episodes: pd.DataFrame, human: pd.DataFrame | None) -> float:
    return _nan_if_empty(np.abs(pooled(episodes, "jerk_lon")), np.mean)


@aggregate("lane_changes_per_episode", "count", "mean lane changes per episode")
def agg_lane_changes(episodes: pd.DataFrame, human: pd.DataFrame | None) -> float:
    return _mean(episodes, "lane_changes")


@aggregate("near_miss_rate", "per episode", f"share of episodes with a minimum TTC below {TTC_CRITICAL} s")
def agg_near_miss(episodes: pd.DataFrame, human: pd.DataFrame | None) -> float:
    if not len(episodes):
        return float("nan")
    return float((episodes["ttc_min"].to_numpy(dtype=np.float64) < TTC_CRITICAL).mean())


@aggregate("thw_min_median", "s", "median over episodes of the minimum time headway")
def agg_thw_min(episodes: pd.DataFrame, human: pd.DataFrame | None) -> float:
    v = episodes["thw_min"].to_numpy(dtype=np.float64) if len(episodes) else np.zeros(0)
    return _nan_if_empty(v[np.isfinite(v)], np.median)


@aggregate("log_div_mean", "m", "mean distance from the recorded trajectory")
def agg_log_div_mean(episodes: pd.DataFrame, human: pd.DataFrame | None) -> float:
    return _mean(episodes, "log_div_mean")


@aggregate("log_div_final", "m", "mean final distance from the recorded trajectory")
def agg_log_div_final(episodes: pd.DataFrame, human: pd.DataFrame | None) -> float:
    return _mean(episodes, "log_div_final")


@aggregate("comfortable_rate", "per episode", "share of episodes within nuPlan's comfort bounds")
def agg_comfortable(episodes: pd.DataFrame, human: pd.DataFrame | None) -> float:
    return _mean(episodes, "comfortable")


def _kl_aggregate(name: str) -> Callable:
    def fn(episodes: pd.DataFrame, human: pd.DataFrame | None) -> float:
        if human is None:
            return float("nan")
        return kl_divergence(pooled(human, name), pooled(episodes, name), HISTOGRAM_BINS[name])

    return fn


for _name in HISTOGRAM_BINS:
    aggregate(f"kl_{_name}", "nats", f"KL divergence of the {_name} distribution from the human one")(
        _kl_aggregate(_name)
    )


TABLE_ROWS: tuple[str, ...] = (
    "episodes",
    "collisions",
    "collision_rate",
    "collisions_at_fault",
    "collisions_not_at_fault",
    "speed_mean",
    "acc_lon_mean",
    "lane_changes_per_episode",
    "collisions_per_1000km",
    "off_road_rate",
    "km",
    "acc_lon_abs_mean",
    "jerk_lon_abs_mean",
    "near_miss_rate",
    "thw_min_median",
    "log_div_mean",
    "log_div_final",
    "comfortable_rate",
    "kl_speed",
    "kl_acc_lon",
    "kl_jerk_lon",
    "kl_thw",
    "handed_over_per_episode",
)
"""The :data:`AGGREGATES` every comparison table shows (``hdsumo report``), in order: the seed paper's rows
first, then what the field reports now."""
HEADLINE: tuple[str, ...] = (
    "episodes",
    "collisions",
    "collision_rate",
    "speed_mean",
    "acc_lon_mean",
    "lane_changes_per_episode",
)
"""The few of :data:`TABLE_ROWS` that ``hdsumo evaluate`` prints when it ends."""


def summarise(episodes: pd.DataFrame, human: pd.DataFrame | None) -> dict[str, float]:
    """Every :data:`AGGREGATES` value of one group of episodes."""
    return {name: float(m.fn(episodes, human)) for name, m in AGGREGATES.items()}


def summary_table(episodes: pd.DataFrame, by_recording: bool = False) -> pd.DataFrame:
    """:func:`summarise` per policy (column ``policy``; :data:`HUMAN` rows are the recorded drivers) and,
    with ``by_recording``, per recording too. Divergences compare with the Human rows of the same group.

    Returns:
        One row per group: ``policy`` (``recording``) and one column per :data:`AGGREGATES` name.
    """
    keys = ["policy", "recording"] if by_recording else ["policy"]
    rows = []
    for key, group in episodes.groupby(keys, sort=True):
        key = key if isinstance(key, tuple) else (key,)
        human = episodes[episodes["policy"] == HUMAN]
        if by_recording:
            human = human[human["recording"] == key[1]]
        rows.append({**dict(zip(keys, key, strict=True)), **summarise(group, human if len(human) else None)})
    return pd.DataFrame(rows, columns=[*keys, *AGGREGATES])


__getattr__ = moved_attributes(__name__, {"episode_record": "hdsumo.eval.episodes"})
