"""
Learning curves from Stable-Baselines3 ``Monitor`` logs, on one step axis: the environment steps of the whole run
when an episode ended (see :func:`monitor_episodes`), for ``train``'s ``learning_curve.png`` and the benchmark's
files and plots alike.
"""

from __future__ import annotations

import gzip
import json
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["monitor_episodes", "plot_learning_curve", "rolling_mean"]


def monitor_episodes(monitor_dir: str | os.PathLike[str], n_envs: int | None = None) -> Any:
    """
    The episodes of the ``N.monitor.csv`` files of one ``VecEnv`` (one file per env), in the order they ended.
    Besides Monitor's ``r`` (return), ``l`` (length) and ``t`` (seconds since the first env started), the frame has
    ``env`` (the env's index) and ``steps``: the environment steps of the whole run when the episode ended,
    ``n_envs * steps of that env`` (exact, since a ``VecEnv`` steps its envs together).

    SB3's ``monitor.load_results`` merges the files too, but drops which env each episode came from, which the exact
    step count needs: the files are read one by one here.

    :param monitor_dir: the folder of the Monitor files
    :param n_envs: the number of envs (default: the number of files)
    :return: a pandas DataFrame with columns ``r, l, t, steps, env`` (then any other column of the files);
        ``frame.attrs["t_start"]`` is the earliest ``t_start`` of the files
    """
    import pandas as pd

    plain = sorted(Path(monitor_dir).glob("*monitor.csv"))
    # (`benchmark compress`'s .gz files; one whose plain file is still there is a compression cut short)
    paths = plain + [path for path in sorted(Path(monitor_dir).glob("*monitor.csv.gz")) if path.with_suffix("") not in plain]
    n_envs = len(paths) if n_envs is None else n_envs
    frames: list[Any] = []
    t_starts: list[float] = []
    for path in paths:
        with gzip.open(path, "rt") if path.suffix == ".gz" else path.open() as file:  # (`benchmark compress`'s)
            first = file.readline()
            header = json.loads(first[1:]) if first.startswith("#") else {}
            frame = pd.read_csv(file, index_col=None)
        t_start = float(header.get("t_start", 0.0))
        t_starts.append(t_start)
        index = int(path.name.split(".")[0]) if path.name.split(".")[0].isdigit() else len(frames)
        frames.append(
            frame.assign(t=frame["t"].astype(float) + t_start, steps=n_envs * frame["l"].astype(np.int64).cumsum(), env=index)
        )
    columns = ["r", "l", "t", "steps", "env"]
    merged = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=columns)
    t0 = min(t_starts, default=time.time())
    if len(merged):
        merged = merged.sort_values(["t", "steps"], kind="stable").reset_index(drop=True)
        merged["t"] = merged["t"] - t0
    merged = merged[columns + [c for c in merged.columns if c not in columns]]
    merged.attrs["t_start"] = t0
    return merged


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
    and write it as a PNG. Episodes of all monitor files (one per env of a ``VecEnv``) are merged; the x-axis is
    the environment steps of the run when each episode ended (:func:`monitor_episodes`).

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

    episodes = monitor_episodes(monitor_dir)
    steps = episodes["steps"].to_numpy(dtype=np.float64)
    order = np.argsort(steps, kind="stable")
    steps, returns = steps[order], episodes["r"].to_numpy(dtype=np.float64)[order]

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
