"""
Statistics of the reports, in numpy only: the interquartile mean (IQM) and the probability of improvement of
Agarwal et al. (NeurIPS 2021) with stratified-bootstrap percentile intervals, defined as ``rliable.metrics``
defines them. ``rliable`` itself is not used: its only release (1.2.0) needs ``arch<8``, which does not import
with pandas 3 (pinned in ``constraints.txt``). Nor is ``scipy.stats``: its ``trim_mean`` sums in another order
(results differ in the last bits) and its ``bootstrap`` resamples otherwise, so the published intervals would move.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

#: Scores of one algorithm: one 1D array of run scores per task (tasks in the same order for every algorithm)
TaskScores = Sequence[np.ndarray]


def mean_and_standard_error(values: Sequence[float] | np.ndarray) -> tuple[float, float | None, int]:
    """The mean, the standard error of the mean (``None`` for fewer than 2 values) and the number of values."""
    array = np.asarray(values, dtype=np.float64).ravel()
    n = int(array.size)
    if n == 0:
        return float("nan"), None, 0
    se = float(np.std(array, ddof=1) / np.sqrt(n)) if n > 1 else None
    return float(np.mean(array)), se, n


def trimmed_mean(values: np.ndarray, proportion: float = 0.25, axis: int = -1) -> np.ndarray | float:
    """The mean after cutting ``int(proportion * n)`` values from each end, as ``scipy.stats.trim_mean``."""
    array = np.sort(np.asarray(values, dtype=np.float64), axis=axis)
    n = array.shape[axis]
    cut = int(proportion * n)
    if cut >= n - cut:
        raise ValueError("proportion too large for the number of values")
    kept = np.take(array, np.arange(cut, n - cut), axis=axis)
    result = np.mean(kept, axis=axis)
    return float(result) if np.ndim(result) == 0 else result


def iqm(scores: TaskScores) -> float:
    """The interquartile mean of all (task, run) scores."""
    return float(trimmed_mean(np.concatenate([np.asarray(s, dtype=np.float64).ravel() for s in scores])))


def _p_greater(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``P(X > Y) + P(X = Y) / 2`` for the last axes of ``x`` (..., n) and ``y`` (..., m)."""
    greater = (x[..., :, None] > y[..., None, :]).mean(axis=(-2, -1))
    equal = (x[..., :, None] == y[..., None, :]).mean(axis=(-2, -1))
    return greater + 0.5 * equal


def probability_of_improvement(x: TaskScores, y: TaskScores) -> float:
    """The probability that a run of X beats a run of Y on a task drawn uniformly (Mann-Whitney U per task)."""
    if len(x) != len(y) or not len(x):
        raise ValueError("x and y need the same, non-empty, list of tasks")
    per_task = [_p_greater(np.asarray(a, np.float64), np.asarray(b, np.float64)) for a, b in zip(x, y, strict=True)]
    return float(np.mean(per_task))


def resample(scores: np.ndarray | Sequence[float], reps: int, rng: np.random.Generator) -> np.ndarray:
    """``reps`` resamples with replacement of one task's run scores: shape (reps, n)."""
    scores = np.asarray(scores, dtype=np.float64).ravel()
    return scores[rng.integers(0, scores.size, size=(reps, scores.size))]


def percentile_interval(samples: np.ndarray, confidence: float = 0.95) -> tuple[float, float]:
    """The bounds of the central ``confidence`` interval of bootstrap samples."""
    alpha = (1.0 - confidence) / 2.0
    low, high = np.quantile(samples, [alpha, 1.0 - alpha])
    return float(low), float(high)


def bootstrap_iqm(scores: TaskScores, reps: int = 2000, confidence: float = 0.95, seed: int = 0) -> tuple[float, float, float]:
    """The IQM and the bounds of its stratified-bootstrap percentile interval."""
    rng = np.random.default_rng(seed)
    samples = np.concatenate([resample(s, reps, rng) for s in scores], axis=1)
    return iqm(scores), *percentile_interval(np.asarray(trimmed_mean(samples, axis=1)), confidence)


def bootstrap_probability_of_improvement(
    x: TaskScores, y: TaskScores, reps: int = 2000, confidence: float = 0.95, seed: int = 0
) -> tuple[float, float, float]:
    """``P(X > Y)`` and its stratified-bootstrap percentile interval (X's and Y's runs resampled independently)."""
    rng = np.random.default_rng(seed)
    per_task = [_p_greater(resample(a, reps, rng), resample(b, reps, rng)) for a, b in zip(x, y, strict=True)]
    return probability_of_improvement(x, y), *percentile_interval(np.mean(per_task, axis=0), confidence)


def normalize_per_task(scores: Mapping[str, TaskScores]) -> dict[str, list[np.ndarray]]:
    """Min-max normalisation per task over all runs: 0 the worst run on the task, 1 the best (0.5 if all are equal)."""
    labels = list(scores)
    n_tasks = len(scores[labels[0]]) if labels else 0
    normalized: dict[str, list[np.ndarray]] = {label: [] for label in labels}
    for task in range(n_tasks):
        pooled = np.concatenate([np.asarray(scores[label][task], np.float64).ravel() for label in labels])
        low, high = float(np.min(pooled)), float(np.max(pooled))
        for label in labels:
            values = np.asarray(scores[label][task], np.float64)
            normalized[label].append((values - low) / (high - low) if high > low else np.full_like(values, 0.5))
    return normalized
