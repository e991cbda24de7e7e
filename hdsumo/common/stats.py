"""Bootstrap confidence intervals for figures aggregated over test recordings and training seeds.

A driver's figure is a function of a table of *cells*, one per (training seed, test recording): sums such
as collisions, episodes or decision steps in that recording's episodes. The bootstrap resamples the seeds
and the recordings with replacement (a two-level, hierarchical bootstrap: both are samples of what the
figure should generalise over; Agarwal et al., 2021, "Deep RL at the edge of the statistical precipice")
and recomputes the figure from the resampled cells; the 95 % interval is the 2.5 and 97.5 percentiles of
those replicates. Two drivers evaluated on the same recordings are compared with the same recording
resamples (a paired bootstrap), so their difference is judged without the between-recording variance they
share.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

Cells = Mapping[str, np.ndarray]
"""Named arrays of shape (..., S, R): S seeds by R recordings (NaN where a recording has no episodes)."""

Statistic = Callable[[Cells], np.ndarray]
"""A figure from cells: arrays (B, S, R) -> (B,)."""

CONFIDENCE = 0.95
BOOTSTRAP_SAMPLES = 2000
BOOTSTRAP_SEED = 0  # fixed: a report's intervals are reproducible


def mean_over_recordings(value: str, per: str | None = None) -> Statistic:
    """Mean over recordings of each recording's ``value`` (divided by ``per`` where given, e.g. the mean
    speed as summed speed over steps), then mean over seeds."""

    def fn(c: Cells) -> np.ndarray:
        x = c[value] / c[per] if per else c[value]
        with np.errstate(invalid="ignore", divide="ignore"):
            return _nanmean(_nanmean(x, axis=-1), axis=-1)

    return fn


def ratio(numerator: str, denominator: str, scale: float = 1.0) -> Statistic:
    """``scale`` x the sum over recordings of ``numerator`` over that of ``denominator`` (pooled over every
    episode of a seed), then mean over seeds."""

    def fn(c: Cells) -> np.ndarray:
        num, den = np.nansum(c[numerator], axis=-1), np.nansum(c[denominator], axis=-1)
        with np.errstate(invalid="ignore", divide="ignore"):
            return _nanmean(np.where(den > 0, scale * num / den, np.nan), axis=-1)

    return fn


def total(value: str) -> Statistic:
    """The sum over recordings of ``value`` (e.g. lane changes of all test drivers), then mean over seeds."""

    def fn(c: Cells) -> np.ndarray:
        return _nanmean(np.nansum(c[value], axis=-1), axis=-1)

    return fn


def _nanmean(x: np.ndarray, axis: int) -> np.ndarray:
    ok = np.isfinite(x)
    n = ok.sum(axis=axis)
    s = np.where(ok, x, 0.0).sum(axis=axis)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, s / np.maximum(n, 1), np.nan)


@dataclass(frozen=True)
class Interval:
    """A figure and its bootstrap interval."""

    value: float
    low: float
    high: float

    def excludes(self, x: float) -> bool:
        return bool(x < self.low or x > self.high)


def resample_indices(
    n_seeds: int, n_recordings: int, samples: int = BOOTSTRAP_SAMPLES, seed: int = BOOTSTRAP_SEED
) -> tuple[np.ndarray, np.ndarray]:
    """Seed indices (B, S) and recording indices (B, R), drawn with replacement."""
    rng = np.random.default_rng(seed)
    return rng.integers(0, n_seeds, (samples, n_seeds)), rng.integers(
        0, n_recordings, (samples, n_recordings)
    )


def _resampled(cells: Cells, seeds: np.ndarray, recordings: np.ndarray) -> dict[str, np.ndarray]:
    return {
        k: np.asarray(v, dtype=np.float64)[seeds[:, :, None], recordings[:, None, :]]
        for k, v in cells.items()
    }


def replicates(
    statistic: Statistic, cells: Cells, recordings: np.ndarray, seed: int = BOOTSTRAP_SEED
) -> np.ndarray:
    """The statistic over bootstrap resamples (B,), with the given recording indices (B, R) and seed indices
    drawn from ``seed``."""
    n_seeds = next(iter(cells.values())).shape[0]
    rng = np.random.default_rng(seed)
    seeds = rng.integers(0, n_seeds, (len(recordings), n_seeds))
    return statistic(_resampled(cells, seeds, recordings))


def point(statistic: Statistic, cells: Cells) -> float:
    """The statistic on the cells as they are."""
    return float(statistic({k: np.asarray(v, dtype=np.float64)[None] for k, v in cells.items()})[0])


def interval(reps: np.ndarray, value: float, confidence: float = CONFIDENCE) -> Interval:
    """Percentile interval of bootstrap replicates around ``value``."""
    reps = reps[np.isfinite(reps)]
    if not np.isfinite(value) or len(reps) == 0:
        return Interval(value, float("nan"), float("nan"))
    lo, hi = np.quantile(reps, [(1 - confidence) / 2, (1 + confidence) / 2])
    return Interval(value, float(lo), float(hi))


def bootstrap(
    statistic: Statistic, cells: Cells, samples: int = BOOTSTRAP_SAMPLES, seed: int = BOOTSTRAP_SEED
) -> Interval:
    """A figure of one driver with its 95 % interval over seeds and recordings."""
    n_seeds, n_recs = next(iter(cells.values())).shape
    _, recordings = resample_indices(n_seeds, n_recs, samples, seed)
    return interval(replicates(statistic, cells, recordings, seed + 1), point(statistic, cells))


def paired_difference(
    statistic: Statistic, a: Cells, b: Cells, samples: int = BOOTSTRAP_SAMPLES, seed: int = BOOTSTRAP_SEED
) -> Interval:
    """``statistic(a) - statistic(b)`` of two drivers on the same R recordings, with its 95 % interval from
    shared recording resamples (seeds are resampled for each driver on its own)."""
    n_recs = next(iter(a.values())).shape[1]
    if next(iter(b.values())).shape[1] != n_recs:
        raise ValueError("a paired comparison needs both drivers' cells over the same recordings")
    _, recordings = resample_indices(1, n_recs, samples, seed)
    diff = replicates(statistic, a, recordings, seed + 1) - replicates(statistic, b, recordings, seed + 2)
    return interval(diff, point(statistic, a) - point(statistic, b))
