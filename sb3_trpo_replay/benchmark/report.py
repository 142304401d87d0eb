"""
``benchmark report``: for each suite of a results folder, ``OUT/SUITE.md`` (Markdown tables), ``OUT/SUITE.json``
(the same numbers) and ``OUT/SUITE/*.png`` (plots); nothing else under ``OUT`` is touched.
"""

from __future__ import annotations

import contextlib
import inspect
import json
import os
from collections import defaultdict
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from huggingface_sb3 import EnvironmentName

from sb3_trpo_replay.benchmark import stats
from sb3_trpo_replay.benchmark.logs import MONITOR_FILE, find_log, load_monitor, read_evaluations, read_machine, read_progress
from sb3_trpo_replay.benchmark.runner import CHECKPOINTS, FAILED_FILE, SUMMARY_FILE
from sb3_trpo_replay.benchmark.suites import load_suite
from sb3_trpo_replay.benchmark.tables import interval_text, markdown_table, number_text
from sb3_trpo_replay.hyperparams import ALGO_NAME, ConfigError
from sb3_trpo_replay.policies import TRPOReplayPolicy
from sb3_trpo_replay.trpo_replay import TRPOReplay

#: The late evaluation metric averages the periodic evaluations from this fraction of the budget on
LATE_FRACTION = 0.6

#: A section of a report: its Markdown lines and its numbers in the JSON file (``None``: no numbers, left out)
Section = tuple[list[str], dict[str, Any] | None]


@dataclass
class SuiteResults:
    """
    The finished runs (``summary.json``, with ``_dir``: its folder) and the failed runs of one suite, with the
    labels and tasks in table order.

    :param reference: the label compared with the others (``None``: no ratio, no probability of improvement)
    :param planned_runs: how many runs the suite file defines (``None``: unknown)
    """

    name: str
    summaries: list[dict[str, Any]] = field(default_factory=list)
    failures: list[dict[str, Any]] = field(default_factory=list)
    labels: list[str] = field(default_factory=list)
    env_ids: list[str] = field(default_factory=list)
    reference: str | None = None
    description: str = ""
    planned_runs: int | None = None

    def is_trpo_replay(self, label: str) -> bool:
        """Whether a label's runs are TRPOReplay's (any variant)."""
        return any(s["label"] == label and s["algo"] == ALGO_NAME for s in self.summaries)

    def runs(self, label: str, env_id: str) -> list[dict[str, Any]]:
        """The finished runs of one algorithm on one task, by seed."""
        return sorted((s for s in self.summaries if s["label"] == label and s["env_id"] == env_id), key=lambda s: s["seed"])

    @property
    def others(self) -> list[str]:
        """The labels the reference is compared with: the baselines (other algorithms), else the other variants."""
        if self.reference is None:
            return []
        baselines = [label for label in self.labels if not self.is_trpo_replay(label)]
        return baselines or [label for label in self.labels if label != self.reference]


def load_results(results_dir: str | os.PathLike[str]) -> dict[str, SuiteResults]:
    """The suites found in a results folder (``SUITE/ALGO[-VARIANT]/ENV/seed_S/``), by name."""
    results_dir = Path(results_dir)
    suites: dict[str, SuiteResults] = {}
    for path in sorted(results_dir.glob(f"*/*/*/seed_*/{SUMMARY_FILE}")):
        summary = {**json.loads(path.read_text()), "_dir": str(path.parent)}
        suites.setdefault(summary["suite"], SuiteResults(summary["suite"])).summaries.append(summary)
    for path in sorted(results_dir.glob(f"*/*/*/seed_*/{FAILED_FILE}")):
        if not (path.parent / SUMMARY_FILE).is_file():
            record = {**json.loads(path.read_text()), "_dir": str(path.parent)}
            name = record.get("spec", {}).get("suite") or path.relative_to(results_dir).parts[0]
            suites.setdefault(name, SuiteResults(name)).failures.append(record)
    for suite in suites.values():
        suite.labels = list(dict.fromkeys(s["label"] for s in suite.summaries))
        suite.env_ids = list(dict.fromkeys(s["env_id"] for s in suite.summaries))
    return suites


def _ordered(items: list[str], order: list[str]) -> list[str]:
    """``items`` in the order of ``order``, those it lacks at the end."""
    return [item for item in order if item in items] + [item for item in items if item not in order]


def _order(results: SuiteResults, suites_file: str | os.PathLike[str] | None) -> None:
    """Order labels and tasks as the suite file defines them (when it does), pick the reference."""
    definition = None
    with contextlib.suppress(ConfigError):
        definition = load_suite(results.name, suites_file)
    if definition is not None:
        results.description = definition.description
        results.planned_runs = len(definition.runs)
        results.labels = _ordered(results.labels, definition.labels)
        results.env_ids = _ordered(results.env_ids, list(dict.fromkeys(run.env_id for run in definition.runs)))
        if definition.reference in results.labels:
            results.reference = definition.reference
    else:
        results.labels.sort(key=lambda label: (not results.is_trpo_replay(label), label))
        results.env_ids.sort()
    if results.reference is None:
        candidates = [label for label in results.labels if results.is_trpo_replay(label)]
        results.reference = ALGO_NAME if ALGO_NAME in candidates else next(iter(candidates), None)


def _format(value: float | None) -> str:
    return number_text(value, ".0f" if value is not None and abs(value) >= 1000 else ".1f")


def _metric_values(runs: list[dict[str, Any]], metric: str) -> list[float]:
    if metric == "final":
        values = [run["final_eval"]["mean"] for run in runs]
    elif metric == "train_last_100k":
        values = [run.get("train_return_last_100k") for run in runs]
    elif metric == "late_eval":
        values = [_late_eval(run) for run in runs]
    else:
        values = [run.get("eval_return_at", {}).get(metric) for run in runs]
    return [float(value) for value in values if value is not None]


def _late_eval(run: dict[str, Any]) -> float | None:
    """The mean of a run's periodic evaluations (every episode) from ``LATE_FRACTION`` of its budget on, the last included."""
    if (evaluations := read_evaluations(run["_dir"])) is None:
        return None
    late = evaluations[0] >= LATE_FRACTION * float(run["n_timesteps"])
    return float(evaluations[1][late].mean()) if late.any() else None


def _cell(values: list[float]) -> dict[str, Any]:
    mean, se, n = stats.mean_and_standard_error(values)
    return {"mean": mean if n else None, "se": se, "n": n, "values": values}


def _ratio(reference: float | None, other: float | None) -> float | None:
    """Ratio of two mean returns, only when both are positive (a ratio of returns of mixed signs means nothing)."""
    return reference / other if reference is not None and other is not None and reference > 0 and other > 0 else None


def _metric_table(results: SuiteResults, metric: str) -> tuple[list[str], dict[str, Any]]:
    """One table's Markdown lines (task x algorithm, best in bold, ratio of the reference to the best other) and numbers."""
    others = results.others
    ratio_title = None
    if results.reference is not None and others:
        kind = "best baseline" if any(not results.is_trpo_replay(label) for label in others) else "best other variant"
        ratio_title = f"{results.reference} / {kind}"
    header = ["task", *results.labels] + ([ratio_title] if ratio_title else [])
    rows = []
    numbers: dict[str, Any] = {}
    for env_id in results.env_ids:
        row = {label: _cell(_metric_values(results.runs(label, env_id), metric)) for label in results.labels}
        means = {label: cell["mean"] for label, cell in row.items() if cell["mean"] is not None}
        best = max(means.values(), default=None)
        texts = [env_id]
        for cell in row.values():
            text = _format(cell["mean"]) + (f" ± {_format(cell['se'])}" if cell["se"] is not None else "") + f" ({cell['n']})"
            texts.append("n/a" if cell["mean"] is None else f"**{text}**" if cell["mean"] == best else text)
        ratio = None
        if ratio_title:
            other_means = [means[label] for label in others if label in means]
            ratio = _ratio(means.get(results.reference or ""), max(other_means, default=None))
            texts.append(f"{ratio:.2f}" if ratio is not None else "n/a")
        rows.append(texts)
        numbers[env_id] = {"cells": row, "ratio_reference_to_best_other": ratio}
    return markdown_table(header, rows), numbers


#: The throughput table's numbers from each run's ``timing``
TIMING_KEYS = ("env_steps_per_second", "collect_share", "train_share")


def _speed_text(cell: dict[str, Any]) -> str:
    ratio = f" ({cell['ratio_to_ppo']:.2f}x PPO)" if "ratio_to_ppo" in cell else ""
    return f"{cell['env_steps_per_second']:.0f}{ratio}"


def _share_text(cell: dict[str, Any]) -> str:
    return f"{100 * cell['collect_share']:.0f}% / {100 * cell['train_share']:.0f}% / {cell['peak_memory_mb']:.0f} MB"


def _throughput_section(results: SuiteResults) -> Section:
    """Environment steps per second (and the ratio to PPO), time shares and peak memory."""
    speed_rows, share_rows = [], []
    numbers: dict[str, Any] = {}
    for env_id in results.env_ids:
        row: dict[str, Any] = {}
        for label in results.labels:
            if runs := results.runs(label, env_id):
                timing = {key: float(np.mean([run["timing"][key] for run in runs])) for key in TIMING_KEYS}
                memory = float(np.mean([run["peak_memory_mb"] for run in runs]))
                row[label] = {**timing, "peak_memory_mb": memory, "n": len(runs)}
        if "ppo" in row:
            for cell in row.values():
                cell["ratio_to_ppo"] = cell["env_steps_per_second"] / row["ppo"]["env_steps_per_second"]
        cells = [row.get(label) for label in results.labels]
        speed_rows.append([env_id, *("n/a" if cell is None else _speed_text(cell) for cell in cells)])
        share_rows.append([env_id, *("n/a" if cell is None else _share_text(cell) for cell in cells)])
        numbers[env_id] = row
    speed_lines = markdown_table(["task", *results.labels], speed_rows)
    share_lines = markdown_table(["task", *results.labels], share_rows)
    intro = "Environment steps per second of training (evaluations excluded)" + (
        ", and its ratio to PPO's on the same task, in the same sweep" if "ppo" in results.labels else ""
    )
    note = "Share of the training time spent collecting / training, and peak memory:"
    return ["## Throughput", "", intro + ":", "", *speed_lines, "", note, "", *share_lines, ""], numbers


@contextlib.contextmanager
def _figure(width: float, height: float, out_png: Path) -> Iterator[Any]:
    """A figure to draw on in the ``with`` block, laid out and saved to ``out_png`` after it."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(width, height), dpi=100)
    FigureCanvasAgg(figure)
    yield figure
    figure.tight_layout()
    out_png.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out_png)


def _smoothed_curve(steps: np.ndarray, returns: np.ndarray, grid: np.ndarray, window: float) -> np.ndarray:
    """
    For each ``x`` of the grid, the mean return of the episodes that ended in ``(x - window, x]``, or of the last
    five episodes that ended by ``x`` when the window holds fewer (NaN before the first episode).
    """
    cumulative = np.concatenate([[0.0], np.cumsum(returns)])
    high = np.searchsorted(steps, grid, side="right")
    low = np.minimum(np.searchsorted(steps, grid - window, side="right"), np.maximum(high - 5, 0))
    count = high - low
    sums = cumulative[high] - cumulative[low]
    return np.where(count > 0, sums / np.maximum(count, 1), np.nan)


def plot_learning_curves(results: SuiteResults, env_id: str, out_png: Path) -> dict[str, Any]:
    """
    Plot the training-episode return against environment steps, mean ± standard error over seeds per algorithm,
    each seed's curve a trailing mean over 5% of the budget (at least five episodes); return the window and budget.
    """
    budget = max(int(s["n_timesteps"]) for s in results.summaries if s["env_id"] == env_id)
    monitors = {label: [Path(run["_dir"]) / MONITOR_FILE for run in results.runs(label, env_id)] for label in results.labels}
    curves = {label: [load_monitor(path) for path in paths if find_log(path)] for label, paths in monitors.items()}
    window = budget / 20.0
    grid = np.linspace(budget / 100.0, budget, 100)
    with _figure(8, 5, out_png) as figure:
        axes = figure.add_subplot(1, 1, 1)
        for label in results.labels:
            if not curves[label]:
                continue
            per_seed = np.array([_smoothed_curve(steps, returns, grid, window) for steps, returns in curves[label]])
            valid = np.sum(np.isfinite(per_seed), axis=0)
            with np.errstate(invalid="ignore", divide="ignore"):
                mean = np.where(valid > 0, np.nansum(per_seed, axis=0) / np.maximum(valid, 1), np.nan)
                squared = np.nansum((per_seed - mean) ** 2, axis=0)
                se = np.where(valid > 1, np.sqrt(squared / np.maximum(valid - 1, 1)) / np.sqrt(np.maximum(valid, 1)), np.nan)
            n_seeds = len(curves[label])
            (line,) = axes.plot(grid, mean, linewidth=2.0, label=f"{label} ({n_seeds} seed{'s' if n_seeds > 1 else ''})")
            axes.fill_between(grid, mean - se, mean + se, color=line.get_color(), alpha=0.2, linewidth=0)
        axes.set_xlabel("environment steps")
        axes.set_ylabel(f"training episode return (trailing {window:,.0f} steps)")
        axes.set_title(f"{env_id}: suite {results.name} (mean ± standard error across seeds)")
        axes.grid(True, alpha=0.3)
        if any(curves.values()):
            axes.legend(loc="best")
    return {"window": window, "budget": budget}


#: TRPOReplay's logger keys in the diagnostics plots: (key, panel title)
DIAGNOSTIC_KEYS = (
    ("train/kl", "KL(old || new) after the update"),
    ("train/barrier_active", "share of policy steps with the barrier active"),
    ("train/std_mean", "mean policy std (dashed: min)"),
    ("train/explained_variance", "explained variance (critic before its fit)"),
    ("replay/kl_age*", "KL(behaviour || pi) of the oldest segment, before the update"),
    ("replay/ess_age*", "effective sample size of the oldest segment's ratios"),
)

#: the diagnostics table counts the KL, barrier and explained variance from this many steps on (the first
#: iterations, with a critic still untrained and the std far from its bound, would dominate otherwise)
DIAGNOSTICS_FROM_STEPS = 50_000
#: "near the floor": a std at most this fraction above ``min_std``
NEAR_FLOOR = 0.05


def oldest_age_key(frame: Any, key: str) -> str | None:
    """
    The column of a ``progress.csv`` for a logger key, ``*`` standing for the oldest segment's age
    (``replay/kl_age*`` -> ``replay/kl_age2`` with 3 segments); ``None`` if the log has none.
    """
    if not key.endswith("*"):
        return key if key in frame else None
    prefix = key[:-1]
    ages = [int(name[len(prefix) :]) for name in frame.columns if name.startswith(prefix) and name[len(prefix) :].isdigit()]
    return f"{prefix}{max(ages)}" if ages else None


def diagnostics_summary(
    frame: Any, kl_radius: float | None, min_std: float | None, from_steps: int = DIAGNOSTICS_FROM_STEPS
) -> dict[str, Any]:
    """
    Summarise one TRPOReplay run's ``progress.csv`` (a DataFrame): the KL, barrier, explained variance and replay
    figures count the iterations from ``from_steps`` on, the std ones the whole run; ``None`` for a missing key.
    """
    steps = frame["time/total_timesteps"].to_numpy(dtype=float)
    late = steps >= from_steps

    def column(key: str) -> np.ndarray:
        if key not in frame:
            return np.empty(0)
        values = frame[key].to_numpy(dtype=float)[late]
        return values[np.isfinite(values)]

    def first_near_floor(key: str) -> int | None:
        if min_std is None or key not in frame:
            return None
        values = frame[key].to_numpy(dtype=float)
        hits = np.flatnonzero(np.isfinite(values) & (values <= min_std * (1 + NEAR_FLOOR)))
        return int(steps[hits[0]]) if hits.size else None

    kl = column("train/kl")
    barrier = column("train/barrier_active")
    explained = column("train/explained_variance")
    replay_kl = column(oldest_age_key(frame, "replay/kl_age*") or "")
    replay_ess = column(oldest_age_key(frame, "replay/ess_age*") or "")
    return {
        "from_steps": from_steps,
        "iterations": int(kl.size),
        "kl_above_radius": float(np.mean(kl > kl_radius)) if kl.size and kl_radius is not None else None,
        "kl_max": float(kl.max()) if kl.size else None,
        "barrier_active": float(barrier.mean()) if barrier.size else None,
        "explained_variance_median": float(np.median(explained)) if explained.size else None,
        "std_min_near_floor": first_near_floor("train/std_min"),
        "std_mean_near_floor": first_near_floor("train/std_mean"),
        "replay_kl_oldest": float(np.median(replay_kl)) if replay_kl.size else None,
        "replay_ess_oldest": float(np.median(replay_ess)) if replay_ess.size else None,
    }


def _default(cls: type, name: str) -> Any:
    """The default of a keyword argument of ``cls`` (what a run whose configuration omits it used)."""
    return inspect.signature(cls).parameters[name].default


def plot_diagnostics(results: SuiteResults, env_id: str, out_png: Path) -> dict[str, Any] | None:
    """
    Plot TRPOReplay's training diagnostics (:data:`DIAGNOSTIC_KEYS`) from the ``progress.csv`` of its runs on a
    task, a line per seed; return how many runs had one and their :func:`diagnostics_summary`, ``None`` if none had.
    """
    logs: dict[str, list[Any]] = defaultdict(list)
    kl_radius = set()
    n_runs = 0
    summaries = []
    for label in filter(results.is_trpo_replay, results.labels):
        for run in results.runs(label, env_id):
            n_runs += 1
            frame = read_progress(run["_dir"])
            if frame is not None:
                logs[label].append(frame)
                algo_kwargs = run.get("config", {}).get("algo_kwargs", {})
                radius = algo_kwargs.get("kl_radius", _default(TRPOReplay, "kl_radius"))
                kl_radius.add(radius)
                min_std = (algo_kwargs.get("policy_kwargs") or {}).get("min_std", _default(TRPOReplayPolicy, "min_std"))
                summaries.append({"label": label, "seed": run["seed"], **diagnostics_summary(frame, radius, min_std)})
    if not summaries:
        return None
    with _figure(15, 7, out_png) as figure:
        colours = {label: f"C{index % 10}" for index, label in enumerate(results.labels)}
        for panel, (panel_key, title) in enumerate(DIAGNOSTIC_KEYS, start=1):
            axes = figure.add_subplot(2, 3, panel)
            for label, frames in logs.items():
                for index, frame in enumerate(frames):
                    if (key := oldest_age_key(frame, panel_key)) is None or "time/total_timesteps" not in frame:
                        continue
                    steps = frame["time/total_timesteps"].to_numpy()
                    values = frame[key].rolling(20, min_periods=1).mean().to_numpy()
                    name = f"{label} ({len(frames)} seed{'s' if len(frames) > 1 else ''})" if index == 0 else None
                    axes.plot(steps, values, color=colours[label], linewidth=1.0, alpha=0.8, label=name)
                    if panel_key == "train/std_mean" and "train/std_min" in frame:
                        low = frame["train/std_min"].rolling(20, min_periods=1).mean().to_numpy()
                        axes.plot(steps, low, color=colours[label], linewidth=0.8, alpha=0.6, linestyle="--")
            if panel_key == "train/kl":
                for radius in sorted(r for r in kl_radius if isinstance(r, (int, float))):
                    axes.axhline(radius, color="black", linewidth=0.8, linestyle=":", label=f"kl_radius {radius:g}")
            axes.set_title(title, fontsize=10)
            axes.set_xlabel("environment steps")
            axes.grid(True, alpha=0.3)
            if panel == 1:
                axes.legend(loc="best", fontsize=8)
        figure.suptitle(f"{env_id}: TRPOReplay diagnostics, suite {results.name} (trailing mean of 20 iterations)")
    return {"runs_with_progress": len(summaries), "runs": n_runs, "per_run": summaries}


def aggregate(results: SuiteResults, reps: int = 2000) -> dict[str, Any] | None:
    """
    The IQM of each algorithm's per-task normalised final returns and the reference's probability of improvement
    over each other, with 95% stratified-bootstrap intervals, over every task that has runs. An algorithm without
    runs on one of them is left out (``left_out``), unless that leaves the reference out or fewer than two
    algorithms: then the aggregate covers only the tasks where every algorithm has a run.

    When algorithms are left out, ``every_label`` holds the same numbers for all the algorithms over the tasks
    where each has runs (``None`` if there is no such task).
    """
    covered = [env for env in results.env_ids if any(results.runs(label, env) for label in results.labels)]
    labels = [label for label in results.labels if all(results.runs(label, env) for env in covered)]
    tasks = covered
    common = [env for env in results.env_ids if all(results.runs(label, env) for label in results.labels)]
    if len(labels) < 2 or (results.reference is not None and results.reference not in labels):
        labels, tasks = list(results.labels), common
    if not tasks:
        return None
    numbers = _aggregate_over(results, labels, tasks, reps)
    numbers["left_out"] = [label for label in results.labels if label not in labels]
    if numbers["left_out"]:
        numbers["every_label"] = _aggregate_over(results, list(results.labels), common, reps) if common else None
    return numbers


def _aggregate_over(results: SuiteResults, labels: list[str], tasks: list[str], reps: int) -> dict[str, Any]:
    """:func:`aggregate`'s numbers for these algorithms over these tasks (each has runs on every one)."""
    raw = {label: [np.asarray(_metric_values(results.runs(label, env), "final")) for env in tasks] for label in labels}
    normalized = stats.normalize_per_task(raw)
    iqms = {label: stats.bootstrap_iqm(normalized[label], reps=reps) for label in labels}
    improvements = {  # no others without a reference
        other: stats.bootstrap_probability_of_improvement(normalized[results.reference or ""], normalized[other], reps=reps)
        for other in results.others
        if other in labels
    }
    return dict(tasks=tasks, labels=labels, iqm=iqms, probability_of_improvement=improvements, reference=results.reference)


def _intervals_panel(axes: Any, intervals: dict[str, tuple[float, float, float]], ticks: list[str], xlabel: str) -> None:
    """One point with its interval per row."""
    for row, (point, low, high) in enumerate(intervals.values()):
        axes.errorbar([point], [row], xerr=[[point - low], [high - point]], fmt="o", capsize=4)
    axes.set_yticks(range(len(ticks)), ticks)
    axes.invert_yaxis()
    axes.set_xlabel(xlabel)
    axes.grid(True, axis="x", alpha=0.3)


def plot_aggregate(results: SuiteResults, numbers: dict[str, Any], out_png: Path) -> None:
    """Plot :func:`aggregate`'s intervals."""
    improvements = numbers["probability_of_improvement"]
    labels = numbers["labels"]
    with _figure(11 if improvements else 6, 0.6 * max(len(labels), 2) + 1.8, out_png) as figure:
        axes = figure.add_subplot(1, 2 if improvements else 1, 1)
        _intervals_panel(axes, numbers["iqm"], labels, "IQM of normalised final evaluation return")  # by label
        axes.set_title(f"suite {results.name}: {len(numbers['tasks'])} task(s), 95% CIs")
        if improvements:
            axes = figure.add_subplot(1, 2, 2)
            ticks = [f"P({numbers['reference']} > {other})" for other in improvements]
            _intervals_panel(axes, improvements, ticks, "probability of improvement")
            axes.axvline(0.5, color="gray", linestyle="--", linewidth=1)
            axes.set_xlim(-0.02, 1.02)


def _budget_text(steps: int) -> str:
    if steps % 1_000_000 == 0:
        return f"{steps // 1_000_000}M"
    if steps % 1000 == 0:
        return f"{steps // 1000}k"
    return str(steps)


def _machines(summaries: list[dict[str, Any]]) -> list[str]:
    """The machines of the runs: host names, with their CPUs where any run recorded one."""
    cpus = [read_machine(s["_dir"]) if s.get("_dir") else None for s in summaries]
    names = set()
    for summary, cpu in zip(summaries, cpus, strict=True):
        host = summary.get("host", {}).get("hostname", "?")
        if cpu is not None:
            host += f": {cpu.get('model name', '?')}, family {cpu.get('cpu family', '?')} model {cpu.get('model', '?')}"
        elif any(cpus):
            host += ": CPU not recorded"
        names.add(host)
    return sorted(names)


def _notes(results: SuiteResults) -> list[str]:
    """Hyper-parameter entries borrowed from another task version, machines, versions, failed runs."""
    borrowed = {}
    for summary in results.summaries:
        if note := summary.get("config", {}).get("hyperparams_entry_note"):
            source = Path(summary["config"].get("hyperparams_file", "")).name
            version = summary.get("versions", {}).get("rl_zoo3")
            borrowed[(summary["label"], summary["env_id"])] = f"{note} (`{source}` of rl_zoo3 {version})"
    notes = [f"- {label} on {env_id}: {note}." for (label, env_id), note in sorted(borrowed.items())]
    hosts = _machines(results.summaries)
    jobs = sorted({str(s.get("sweep", {}).get("jobs")) for s in results.summaries})
    notes.append(
        f"- Runs measured on {len(hosts)} machine(s) ({', '.join(hosts)}), with {', '.join(jobs)} concurrent run(s) "
        "per sweep; one torch thread per run."
        + (" Throughput ratios compare runs of different machines." if len(hosts) > 1 else "")
    )
    keys = ("sb3-trpo-replay", "stable-baselines3", "sb3-contrib", "rl_zoo3", "torch", "gymnasium", "mujoco")
    for key in keys:
        values = sorted({str(s.get("versions", {}).get(key)) for s in results.summaries})
        if len(values) > 1:
            notes.append(f"- Several versions of {key} in these results: {', '.join(values)}.")
    versions = results.summaries[0].get("versions", {}) if results.summaries else {}
    notes.append("- Versions: " + ", ".join(f"{key} {versions.get(key)}" for key in keys) + ".")
    commits = sorted({str(s.get("versions", {}).get("git_commit"))[:10] for s in results.summaries})
    notes.append(f"- sb3-trpo-replay commit(s): {', '.join(commits)}.")
    reused = sorted(
        (s["run_id"], s["reused_from"]["run_id"]) for s in results.summaries if isinstance(s.get("reused_from"), dict)
    )
    if reused:
        notes.append(
            f"- {len(reused)} run(s) are copies of a finished run of the same computation (same algorithm, task, "
            "seed, budget, evaluation settings and effective hyper-parameters; `reused_from` in their summary.json; "
            "the copy keeps the source's code version): "
            + ", ".join(f"{run_id} = {source}" for run_id, source in reused)
            + "."
        )
    for failure in results.failures:
        notes.append(f"- FAILED: {failure.get('run_id')}: {failure.get('error')} (`{failure['_dir']}/{FAILED_FILE}`).")
    return notes


def _header(results: SuiteResults, budgets: list[int], seeds: list[int]) -> list[str]:
    """The title, the budget, the seeds, the evaluation protocol and a warning for partial results."""
    first = results.summaries[0]["config"]["evaluation"]
    offset = int(results.summaries[0]["eval_seed"]) - int(results.summaries[0]["seed"])
    lines = [f"# Benchmark suite `{results.name}`", ""]
    if results.description:
        lines += [results.description, ""]
    lines += [
        f"**Budget: {', '.join(_budget_text(b) for b in budgets)} environment steps per run.** "
        f"Seeds: {', '.join(map(str, seeds))}. "
        f"Evaluation: deterministic policy on a separate env (seed = training seed + {offset}), "
        f"{first.get('n_eval_episodes')} episodes every {first.get('eval_freq'):,} steps and "
        f"{first.get('n_final_eval_episodes')} episodes after training. Cells: mean ± standard error across seeds "
        "(number of seeds); the best mean of each task in bold. Baselines use RL-Zoo's tuned hyper-parameters.",
        "",
    ]
    if results.planned_runs is not None and len(results.summaries) < results.planned_runs:
        lines += [
            f"**Partial results: {len(results.summaries)} of the suite's {results.planned_runs} runs have finished**; "
            "a task or algorithm missing below has no finished run yet.",
            "",
        ]
    return lines


def _tables_section(results: SuiteResults) -> Section:
    """One table per metric: the final evaluation, the evaluations at the checkpoints, the training return."""
    budget = max(int(s["n_timesteps"]) for s in results.summaries)
    sections = [("final", "Final evaluation return")]
    sections += [(str(c), f"Evaluation return at {_budget_text(c)} steps") for c in CHECKPOINTS if c <= budget]
    sections.append(("train_last_100k", "Mean training episode return over the last 100k steps"))
    if any(_late_eval(run) is not None for run in results.summaries):
        late = f"{round(100 * (1 - LATE_FRACTION))}%"
        sections.append(("late_eval", f"Mean periodic evaluation return over the last {late} of the budget"))
    lines: list[str] = []
    numbers = {}
    for metric, title in sections:
        table, numbers[metric] = _metric_table(results, metric)
        lines += [f"## {title}", "", *table, ""]
    if "late_eval" in numbers:
        lines += [
            f"The mean periodic evaluation averages every deterministic evaluation from {LATE_FRACTION:.0%} of the "
            "budget to the end (each run's `evaluations.npz`): less noisy than the final evaluation alone, where a "
            "single fall of a walker costs a large part of the return.",
            "",
        ]
    if results.reference is not None and results.others:
        lines += [
            f"The last column is the ratio of {results.reference}'s mean to the best mean of the others "
            "(n/a when one of them is not positive).",
            "",
        ]
    return lines, numbers


def _curves_section(results: SuiteResults, image_dir: Path, written: list[Path]) -> Section:
    """The learning curves of each task (their files are appended to ``written``)."""
    lines = ["## Learning curves", ""]
    numbers = {}
    for env_id in results.env_ids:
        png = image_dir / f"curves_{EnvironmentName(env_id)}.png"
        numbers[env_id] = plot_learning_curves(results, env_id, png)
        written.append(png)
        lines += [f"![{env_id}]({results.name}/{png.name})", ""]
    return lines, numbers


def _cell_text(value: float | None, spec: str) -> str:
    """A diagnostics cell: ``value`` in format ``spec``, or "step": a number of steps ("never" for None)."""
    if spec == "step":
        return "never" if value is None else _budget_text(int(value))
    return number_text(value, spec)


def _diagnostics_section(results: SuiteResults, image_dir: Path, written: list[Path]) -> Section:
    """TRPOReplay's diagnostics plots and per-run table, for the tasks where its runs have a ``progress.csv``."""
    diagnostics = {}
    for env_id in results.env_ids:
        png = image_dir / f"diagnostics_{EnvironmentName(env_id)}.png"
        if (counts := plot_diagnostics(results, env_id, png)) is not None:
            diagnostics[env_id] = counts
            written.append(png)
    if not diagnostics:
        return [], None
    lines = [
        "## TRPOReplay diagnostics",
        "",
        "From SB3's `progress.csv` of each run (runs made before the runner wrote it have none): the KL of "
        "each policy update against `kl_radius`, how often the barrier was active, the policy's std (bounded "
        "below by `min_std`) and the critic's explained variance, per seed.",
        "",
    ]
    for env_id, counts in diagnostics.items():
        lines += [
            f"![{env_id} diagnostics]({results.name}/diagnostics_{EnvironmentName(env_id)}.png)",
            "",
            f"{env_id}: {counts['runs_with_progress']} of {counts['runs']} TRPOReplay run(s) have a `progress.csv`.",
            "",
        ]
    lines += [
        f"Per run: the KL, barrier and explained-variance columns count the iterations from "
        f"{_budget_text(DIAGNOSTICS_FROM_STEPS)} steps on; the std columns give the first step at which the "
        f"minimum and the mean of the std over the action dimensions are within {NEAR_FLOOR:.0%} of `min_std`.",
        "",
        "The last two columns are the medians of KL(behaviour || pi) and of the ratios' effective sample size of "
        "the oldest segment in the buffer, measured before each update (runs made before these were logged: n/a).",
        "",
    ]
    header = ["task", "algorithm", "seed", "iterations", "KL > kl_radius", "max KL", "barrier active"]
    header += ["median explained variance", "std min near floor", "std mean near floor", "oldest segment KL"]
    header += ["oldest segment ESS"]
    columns: tuple[tuple[str, str], ...] = (("kl_above_radius", ".1%"), ("kl_max", ".3g"), ("barrier_active", ".1%"))
    columns += (("explained_variance_median", ".3g"),)
    columns += (("std_min_near_floor", "step"), ("std_mean_near_floor", "step"))
    columns += (("replay_kl_oldest", ".3g"), ("replay_ess_oldest", ".3g"))
    rows = [
        [env_id, run["label"], run["seed"], run["iterations"], *(_cell_text(run.get(key), spec) for key, spec in columns)]
        for env_id, counts in diagnostics.items()
        for run in counts["per_run"]
    ]
    return [*lines, *markdown_table(header, rows), ""], diagnostics


def _aggregate_table(results: SuiteResults, numbers: dict[str, Any]) -> list[str]:
    """One aggregate's table: the IQM, and the reference's probability of improvement (blank for the reference's own row)."""
    header = ["algorithm", "IQM [95% CI]"] + ([f"P({results.reference} > algorithm) [95% CI]"] if results.reference else [])
    improvements = numbers["probability_of_improvement"]
    rows = [
        [label, interval_text(*numbers["iqm"][label])]
        + ([interval_text(*improvements[label])] if label in improvements else [])
        for label in numbers["labels"]
    ]
    return markdown_table(header, rows)


def _aggregate_section(results: SuiteResults, image_dir: Path, written: list[Path], reps: int) -> Section:
    """The IQM and probability of improvement over the tasks, with their plot."""
    numbers = aggregate(results, reps=reps)
    if numbers is None:
        return [], None
    png = image_dir / "aggregate.png"
    plot_aggregate(results, numbers, png)
    written.append(png)
    lines = [
        "## Aggregate over tasks",
        "",
        "Final evaluation returns normalised per task (0: the worst run of any algorithm on the task, 1: the "
        f"best), over {len(numbers['tasks'])} task(s) ({', '.join(numbers['tasks'])}); 95% stratified-bootstrap "
        f"intervals ({reps} samples), as rliable computes them.",
        "",
        *_aggregate_table(results, numbers),
    ]
    if numbers["left_out"]:
        lines += ["", "Left out (no finished run on some of these tasks): " + ", ".join(numbers["left_out"]) + "."]
        every = numbers.get("every_label")
        if every is not None:
            lines += [
                "",
                f"Every algorithm over the {len(every['tasks'])} task(s) where each has runs "
                f"({', '.join(every['tasks'])}), normalised over these algorithms:",
                "",
                *_aggregate_table(results, every),
            ]
    return [*lines, "", f"![aggregate]({results.name}/{png.name})", ""], numbers


def write_suite_report(
    results: SuiteResults, out_dir: str | os.PathLike[str], reps: int = 2000, suites_file: str | os.PathLike[str] | None = None
) -> list[Path]:
    """Write ``OUT/SUITE.md``, ``OUT/SUITE.json`` and ``OUT/SUITE/*.png``; return the written files."""
    _order(results, suites_file)
    out_dir = Path(out_dir)
    image_dir = out_dir / results.name
    written: list[Path] = []
    numbers: dict[str, Any] = {
        "suite": results.name,
        "budgets": sorted({int(s["n_timesteps"]) for s in results.summaries}),
        "seeds": sorted({int(s["seed"]) for s in results.summaries}),
        "reference": results.reference,
        "finished_runs": len(results.summaries),
        "planned_runs": results.planned_runs,
    }
    lines = _header(results, numbers["budgets"], numbers["seeds"])
    sections = {
        "tables": _tables_section(results),
        "curves": _curves_section(results, image_dir, written),
        "diagnostics": _diagnostics_section(results, image_dir, written),
        "aggregate": _aggregate_section(results, image_dir, written, reps),
        "throughput": _throughput_section(results),
    }
    for key, (section, section_numbers) in sections.items():
        lines += section
        if section_numbers is not None:  # a section without numbers (no diagnostics, no aggregate) is left out
            numbers[key] = section_numbers
    lines += ["## Notes", "", *_notes(results), ""]

    out_dir.mkdir(parents=True, exist_ok=True)
    markdown = out_dir / f"{results.name}.md"
    markdown.write_text("\n".join(lines))
    as_json = out_dir / f"{results.name}.json"
    as_json.write_text(json.dumps(numbers, indent=2, default=float) + "\n")
    return [markdown, as_json, *written]


def write_reports(
    results_dir: str | os.PathLike[str],
    out_dir: str | os.PathLike[str],
    suites: list[str] | None = None,
    suites_file: str | os.PathLike[str] | None = None,
    bootstrap_reps: int = 2000,
) -> list[Path]:
    """Write the report of each suite (or of ``suites``) of the results folder; return the written files."""
    found = load_results(results_dir)
    if suites:
        if missing := sorted(set(suites) - set(found)):
            raise ConfigError(f"no results of suite(s) {', '.join(missing)} under {results_dir}")
        found = {name: found[name] for name in suites}
    written = []
    for results in found.values():
        if results.summaries:
            written += write_suite_report(results, out_dir, reps=bootstrap_reps, suites_file=suites_file)
    return written
