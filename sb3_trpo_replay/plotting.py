"""Learning-curve plot from Stable-Baselines3 ``Monitor`` logs."""

from __future__ import annotations

import os

import numpy as np

__all__ = ["plot_learning_curve", "rolling_mean"]


def rolling_mean(values: np.ndarray, window: int) -> np.ndarray:
    """
    Trailing moving average, with a shorter window for the first ``window - 1`` points
    (so the output has the same length as the input).

    :param values: 1D array of values
    :param window: number of points to average over (at least 1)
    :return: the smoothed values, same shape as ``values``
    """
    values = np.asarray(values, dtype=np.float64)
    if values.size == 0:
        return values
    window = max(1, int(window))
    cumsum = np.cumsum(np.insert(values, 0, 0.0))
    counts = np.minimum(np.arange(1, values.size + 1), window)
    starts = np.arange(1, values.size + 1) - counts
    return (cumsum[1:] - cumsum[starts]) / counts


def plot_learning_curve(
    monitor_dir: str | os.PathLike[str],
    out_png: str | os.PathLike[str],
    title: str,
    window: int | None = None,
) -> str:
    """
    Plot episode return against environment steps from the ``*.monitor.csv`` files in a folder
    and write it as a PNG. Episodes of all monitor files (one per env of a ``VecEnv``) are merged in
    wall-clock order; the x-axis is the cumulative number of environment steps.

    Uses matplotlib's Agg canvas directly (no ``pyplot``), so it never needs a display and does not
    change the global matplotlib backend.

    :param monitor_dir: folder containing the ``Monitor`` CSV files
    :param out_png: path of the PNG file to write (parent folders are created)
    :param title: title of the figure
    :param window: width of the rolling mean, in episodes; by default about a tenth of the
        episodes, between 1 and 100
    :return: the path of the written PNG
    """
    # Imported here: matplotlib and pandas are only needed when a plot is made
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from stable_baselines3.common.results_plotter import X_TIMESTEPS, load_results, ts2xy

    data_frame = load_results(str(monitor_dir))
    steps, returns = ts2xy(data_frame, X_TIMESTEPS)
    steps = np.asarray(steps, dtype=np.float64)
    returns = np.asarray(returns, dtype=np.float64)

    fig = Figure(figsize=(8, 5), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    if returns.size > 0:
        if window is None:
            window = int(np.clip(returns.size // 10, 1, 100))
        ax.plot(steps, returns, color="tab:blue", alpha=0.3, linewidth=0.8, label="episode return")
        ax.plot(steps, rolling_mean(returns, window), color="tab:blue", linewidth=2.0, label=f"rolling mean ({window} ep.)")
        ax.legend(loc="best")
    else:
        ax.text(0.5, 0.5, "no completed episode", ha="center", va="center", transform=ax.transAxes)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("episode return")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()

    out_png = os.fspath(out_png)
    parent = os.path.dirname(out_png)
    if parent:
        os.makedirs(parent, exist_ok=True)
    fig.savefig(out_png, format="png")
    return out_png
