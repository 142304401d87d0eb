"""
Statistics of the reports, in numpy only.

The aggregate metrics follow Agarwal et al., "Deep Reinforcement Learning at the Edge of the Statistical
Precipice" (NeurIPS 2021) and its library ``rliable``: the interquartile mean (IQM) of all (task, run) scores
and the probability of improvement, each with a 95% percentile confidence interval from a stratified bootstrap
(runs resampled with replacement within each task). ``rliable`` itself is not used: its only release (1.2.0)
needs ``arch<8``, and ``arch`` 7.x does not import with pandas 3 (pinned in ``constraints.txt``). The
definitions below are ``rliable.metrics.aggregate_iqm`` (``scipy.stats.trim_mean(scores, 0.25)``) and
``rliable.metrics.probability_of_improvement`` (Mann-Whitney U statistic per task, averaged over tasks).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

__all__ = [
    "bootstrap_iqm",
    "bootstrap_probability_of_improvement",
    "iqm",
    "mean_and_standard_error",
    "normalize_per_task",
    "probability_of_improvement",
    "trimmed_mean",
]

#: Scores of one algorithm: one 1D array of run scores per task (tasks in the same order for every algorithm)
TaskScores = Sequence[np.ndarray]


def mean_and_standard_error(values: Sequence[float] | np.ndarray) -> tuple[float, float | None, int]:
    """
    :param values: one value per seed
    :return: the mean, the standard error of the mean (``std(ddof=1) / sqrt(n)``, ``None`` for fewer than 2
        values) and the number of values
    """
    array = np.asarray(values, dtype=np.float64).ravel()
    n = int(array.size)
    if n == 0:
        return float("nan"), None, 0
    se = float(np.std(array, ddof=1) / np.sqrt(n)) if n > 1 else None
    return float(np.mean(array)), se, n


def trimmed_mean(values: np.ndarray, proportion: float = 0.25, axis: int = -1) -> np.ndarray | float:
    """
    Mean after cutting ``int(proportion * n)`` values from each end (``scipy.stats.trim_mean``).

    :param values: the values
    :param proportion: share cut from each end
    :param axis: axis of the values
    :return: the trimmed mean(s)
    """
    array = np.sort(np.asarray(values, dtype=np.float64), axis=axis)
    n = array.shape[axis]
    cut = int(proportion * n)
    if cut >= n - cut:
        raise ValueError("proportion too large for the number of values")
    kept = np.take(array, np.arange(cut, n - cut), axis=axis)
    result = np.mean(kept, axis=axis)
    return float(result) if np.ndim(result) == 0 else result


def iqm(scores: TaskScores) -> float:
    """
    :param scores: run scores per task
    :return: the interquartile mean of all (task, run) scores
    """
    return float(trimmed_mean(np.concatenate([np.asarray(s, dtype=np.float64).ravel() for s in scores])))


def _p_greater(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``P(X > Y) + P(X = Y) / 2`` for the last axes of ``x`` (..., n) and ``y`` (..., m)."""
    greater = (x[..., :, None] > y[..., None, :]).mean(axis=(-2, -1))
    equal = (x[..., :, None] == y[..., None, :]).mean(axis=(-2, -1))
    return greater + 0.5 * equal


def probability_of_improvement(x: TaskScores, y: TaskScores) -> float:
    """
    :param x: run scores per task of algorithm X
    :param y: the same of algorithm Y (same tasks, in the same order)
    :return: the probability that a run of X beats a run of Y on a task drawn uniformly
    """
    if len(x) != len(y) or not len(x):
        raise ValueError("x and y need the same, non-empty, list of tasks")
    per_task = [_p_greater(np.asarray(a, np.float64), np.asarray(b, np.float64)) for a, b in zip(x, y, strict=True)]
    return float(np.mean(per_task))


def _resample(scores: np.ndarray, reps: int, rng: np.random.Generator) -> np.ndarray:
    """``reps`` resamples with replacement of one task's run scores: shape (reps, n)."""
    scores = np.asarray(scores, dtype=np.float64).ravel()
    return scores[rng.integers(0, scores.size, size=(reps, scores.size))]


def _interval(point: float, samples: np.ndarray, confidence: float) -> tuple[float, float, float]:
    alpha = (1.0 - confidence) / 2.0
    low, high = np.quantile(samples, [alpha, 1.0 - alpha])
    return point, float(low), float(high)


def bootstrap_iqm(scores: TaskScores, reps: int = 2000, confidence: float = 0.95, seed: int = 0) -> tuple[float, float, float]:
    """
    :param scores: run scores per task
    :param reps: bootstrap samples
    :param confidence: level of the interval
    :param seed: of the bootstrap
    :return: the IQM and the bounds of its stratified-bootstrap percentile interval
    """
    rng = np.random.default_rng(seed)
    samples = np.concatenate([_resample(s, reps, rng) for s in scores], axis=1)
    return _interval(iqm(scores), np.asarray(trimmed_mean(samples, axis=1)), confidence)


def bootstrap_probability_of_improvement(
    x: TaskScores, y: TaskScores, reps: int = 2000, confidence: float = 0.95, seed: int = 0
) -> tuple[float, float, float]:
    """
    :param x: run scores per task of algorithm X
    :param y: the same of algorithm Y
    :param reps: bootstrap samples
    :param confidence: level of the interval
    :param seed: of the bootstrap
    :return: ``P(X > Y)`` and the bounds of its stratified-bootstrap percentile interval (the runs of X and of
        Y are resampled independently within each task)
    """
    rng = np.random.default_rng(seed)
    per_task = [_p_greater(_resample(a, reps, rng), _resample(b, reps, rng)) for a, b in zip(x, y, strict=True)]
    return _interval(probability_of_improvement(x, y), np.mean(per_task, axis=0), confidence)


def normalize_per_task(scores: Mapping[str, TaskScores]) -> dict[str, list[np.ndarray]]:
    """
    Min-max normalisation per task over every run of every algorithm: 0 is the worst run on the task, 1 the
    best (a task where all runs score the same gets 0.5).

    :param scores: run scores per task, per algorithm (same tasks for all)
    :return: the normalised scores, same shape
    """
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
