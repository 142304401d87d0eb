"""
The statistics and claim rules of the pre-registered evaluation (docs/benchmarks/paper8_plan.md, issue 28), as
the plan defines them, on the finished runs of the suites ``paper8``, ``components`` and ``barrier``: written to
``paper8_evaluation.md`` / ``.json`` beside the suites' standard reports (``benchmark report``), from main:

    .venv/bin/python docs/benchmarks/paper8/evaluate.py [--results docs/benchmarks/results] [--out docs/benchmarks]

A run counts only if the plan names it (suite, algorithm, task and seed), with its suite's settings, made from the
tag's commit after it, trained to its budget and with every evaluation (``why_not_counted``); the others are listed
and left out of every number. Until every planned run of a rule counts, its verdict reads "pending" and the numbers
are partial. (This study's own analysis, beside its other scripts; the package's benchmark layer knows nothing of it.)
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sb3_trpo_replay.atomic import json_safe
from sb3_trpo_replay.benchmark import stats
from sb3_trpo_replay.benchmark.logs import read_evaluations, read_machine, read_progress
from sb3_trpo_replay.benchmark.report import load_results
from sb3_trpo_replay.benchmark.suites import load_suite
from sb3_trpo_replay.benchmark.tables import interval_text, markdown_table, number_text

sys.path.insert(0, str(Path(__file__).resolve().parent))
from collect import EVAL_COMMIT, EVAL_COMMIT_TIME, EVAL_TAG, from_the_tag  # (the sibling script)

#: The plan's settings
PLAN = "docs/benchmarks/paper8_plan.md"
SUITES = ("paper8", "components", "barrier")
#: The settings of a run that must be its suite's (the suite file's), besides its suite, algorithm, task and seed
SETTINGS = ("n_timesteps", "eval_freq", "n_eval_episodes", "n_final_eval_episodes", "eval_seed_offset")
#: The study's files beside this script: the random scores (random_scores.py) and the barrier's check
HERE = Path(__file__).resolve().parent
RANDOM_SCORES, NOBARRIER_CHECK = HERE / "random_scores.json", HERE / "nobarrier_check.txt"
#: What random_scores.json must record (the plan's normalisation)
RANDOM_EPISODES, RANDOM_ENV_SEEDS = 100, [20000, 20099]
REPS = 10_000
CONFIDENCE = 0.95
LATE_FRACTION = 0.6
DEFAULTS, ONE_SEGMENT = "trpo_replay", "trpo_replay-seg1"
BASELINES = ("ppo", "trpo")
LABELS = (DEFAULTS, ONE_SEGMENT, *BASELINES)
CORE_TASKS = ("Hopper-v5", "Walker2d-v5", "HalfCheetah-v5")
TASKS = (*CORE_TASKS, "Ant-v5", "Humanoid-v5", "HumanoidStandup-v5", "Reacher-v5", "Pusher-v5")
AGGREGATE_SEEDS = (10, 11, 12)
#: components' ablations: (label, the component it removes)
ABLATIONS = (
    ("trpo_replay-adamopt", "K-FAC (against Adam)"),
    ("trpo_replay-seg5", "3 segments (against 5)"),
    ("trpo_replay-seg1", "3 segments (against 1)"),
    ("trpo_replay-sdstd", "the state-independent std (against the state-dependent one)"),
)
PROFILE_TAUS = np.linspace(0.0, 2.0, 41)
BARRIER_LABELS = (DEFAULTS, "trpo_replay-kr01", "trpo_replay-kr003", "trpo_replay-lr5_klc1", "trpo_replay-lr5_klc1_nobarrier")
#: The runs the plan names: suite -> (label, task, seed) -> the run's SETTINGS
Plan = Mapping[str, Mapping[tuple[str, str, int], Mapping[str, int]]]


# --- per-run metrics ---


def late_return(run: dict[str, Any]) -> float | None:
    """The mean of the evaluations after ``LATE_FRACTION`` of the budget (650k to 1M: 8 rows of 5 episodes)."""
    if (evaluations := read_evaluations(run["_dir"])) is None:
        return None
    late = evaluations[0] > LATE_FRACTION * float(run["n_timesteps"])
    return float(evaluations[1][late].mean()) if late.any() else None


def why_not_counted(run: dict[str, Any], settings: Mapping[str, int] | None) -> str | None:
    """
    Why a run does not count (``None`` if it does); ``settings``: the plan's for its (label, task, seed), ``None``
    if the plan does not name it. It counts if it has those settings, comes from the tag's commit with a clean tree
    and started after that commit, trained its whole budget, and has every evaluation: one at (or just after) each
    multiple of ``eval_freq`` below the budget, and the final one, of ``n_final_eval_episodes`` episodes.
    """
    if settings is None:
        return "not in the plan"
    spec = {**run, **run.get("spec", {})}
    if any(spec.get(key) != value for key, value in settings.items()):
        return "other settings than the plan's"
    if not from_the_tag(run):
        return "not from the tag"
    budget, period = int(settings["n_timesteps"]), int(settings["eval_freq"])
    if int(run.get("num_timesteps", 0)) < budget:
        return "not trained to its budget"
    evaluations, multiples = read_evaluations(run["_dir"]), np.arange(period, budget, period)
    if evaluations is None or len(evaluations[0]) != len(multiples) + 1:
        return "without all its evaluations"
    steps = evaluations[0]
    if not (np.all(steps[:-1] >= multiples) and np.all(steps[:-1] < multiples + period) and steps[-1] >= budget):
        return "without all its evaluations"
    if int(run.get("final_eval", {}).get("n_episodes", -1)) != int(settings["n_final_eval_episodes"]):
        return "a final evaluation of another length"
    return None


def _curve(run: dict[str, Any]) -> tuple[np.ndarray, np.ndarray] | None:
    evaluations = read_evaluations(run["_dir"])
    return None if evaluations is None else (evaluations[0], evaluations[1].mean(axis=1))


# --- statistics ---


def mean_interval(values: Sequence[float], reps: int = REPS) -> tuple[float, float]:
    """The 95% percentile bootstrap interval of the mean over seeds (its own generator, ``default_rng(0)``)."""
    return stats.percentile_interval(stats.resample(values, reps, np.random.default_rng(0)).mean(axis=1), CONFIDENCE)


def difference_interval(x: Sequence[float], y: Sequence[float], reps: int = REPS) -> tuple[float, float]:
    """The 95% bootstrap interval of ``mean(x) - mean(y)``, each algorithm's seeds resampled independently."""
    rng = np.random.default_rng(0)
    differences = stats.resample(x, reps, rng).mean(axis=1) - stats.resample(y, reps, rng).mean(axis=1)
    return stats.percentile_interval(differences, CONFIDENCE)


def _outcome(interval: tuple[float, float]) -> str:
    return "win" if interval[0] > 0 else "loss" if interval[1] < 0 else "tie"


def performance_profile(scores: Sequence[np.ndarray], taus: np.ndarray = PROFILE_TAUS) -> np.ndarray:
    """The fraction of all runs whose normalised score is above each tau."""
    pooled = np.concatenate([np.asarray(s, dtype=np.float64).ravel() for s in scores])
    return np.array([(pooled > tau).mean() for tau in taus])


def _common_curves(curves: list[tuple[np.ndarray, np.ndarray]]) -> list[np.ndarray]:
    """The evaluation curves evaluated at the first one's steps (a seed evaluated elsewhere is left out)."""
    return [curve for steps, curve in curves if np.array_equal(steps, curves[0][0])] if curves else []


def steps_to_reach(curves: list[tuple[np.ndarray, np.ndarray]], target: float) -> int | None:
    """The first evaluation step at which the mean (over seeds) evaluation curve reaches ``target``."""
    common = _common_curves(curves)
    if not common:
        return None
    steps = curves[0][0]
    mean = np.mean(common, axis=0)
    reached = np.flatnonzero(mean >= target)
    return int(steps[reached[0]]) if reached.size else None


# --- the evaluation ---


def _runs(summaries: list[dict[str, Any]], label: str, env_id: str, seeds: Sequence[int] | None = None) -> list[dict]:
    return sorted(
        (s for s in summaries if s["label"] == label and s["env_id"] == env_id and (seeds is None or s["seed"] in seeds)),
        key=lambda s: s["seed"],
    )


def _finals(runs: list[dict[str, Any]]) -> list[float]:
    return [float(run["final_eval"]["mean"]) for run in runs]


def evaluate(
    summaries: dict[str, list[dict[str, Any]]],
    random_scores: dict[str, float],
    planned: Plan,
    reps: int = REPS,
    failed: Sequence[str] = (),
) -> dict[str, Any]:
    """
    The plan's numbers and verdicts from the finished runs of each suite (``summaries[suite]``), the random scores
    of the tasks and the runs the plan names (``planned``, see :func:`planned_runs`); ``failed``: the run ids of
    the failed runs, to list.
    """
    # a run that does not count is left out of every number, and keeps the verdicts that read its suite pending
    committed, counted, left_out = summaries, {}, []
    for suite, runs in summaries.items():
        plan = planned.get(suite, {})
        reasons = {id(s): why_not_counted(s, plan.get((s["label"], s["env_id"], s["seed"]))) for s in runs}
        counted[suite] = [s for s in runs if reasons[id(s)] is None]
        left_out += [f"{suite}/{s['label']}/{s['env_id']}/seed_{s['seed']} ({reasons[id(s)]})" for s in runs if reasons[id(s)]]
    paper8 = counted.get("paper8", [])
    per_task: dict[str, Any] = {}
    for env_id in TASKS:
        row: dict[str, Any] = {"algorithms": {}}
        for label in LABELS:
            runs = _runs(paper8, label, env_id)
            finals, lates = _finals(runs), [v for v in (late_return(r) for r in runs) if v is not None]
            cell: dict[str, Any] = {
                "n": len(runs),
                "planned": len(_planned_seeds(planned, "paper8", label, env_id)),
                "seeds": [r["seed"] for r in runs],
            }
            for name, values in (("final", finals), ("late", lates)):
                if values:
                    mean, se, _ = stats.mean_and_standard_error(values)
                    interval = mean_interval(values, reps) if len(values) > 1 else None
                    cell[name] = {"mean": mean, "se": se, "interval": interval, "values": values}
            if runs and label in BASELINES:
                configs = [run.get("config", {}) for run in runs]
                cell["zoo_entry"] = sorted({str(config.get("hyperparams_entry")) for config in configs})
                cell["fallback"] = any("zoo_fallback_entry" in str(c.get("hyperparams_entry_note", "")) for c in configs)
            row["algorithms"][label] = cell
        means = {label: row["algorithms"][label].get("final", {}).get("mean") for label in LABELS}
        present = [label for label in BASELINES if means[label] is not None]
        if present and means[DEFAULTS] is not None:
            best = max(present, key=lambda label: means[label])
            row["best_baseline"] = best
            row["ratio"] = means[DEFAULTS] / means[best] if means[best] > 0 and means[DEFAULTS] > 0 else None
            zero = random_scores.get(env_id)
            if zero is not None and means[best] > zero:  # TRPOReplay's normalised score (the ratio for negative returns)
                row["normalized"] = (means[DEFAULTS] - zero) / (means[best] - zero)
        row["outcomes"] = {}
        for other in (*BASELINES, ONE_SEGMENT):
            if means[other] is None or means[DEFAULTS] is None:
                continue
            ours, theirs = row["algorithms"][DEFAULTS]["final"]["values"], row["algorithms"][other]["final"]["values"]
            interval = difference_interval(ours, theirs, reps=reps)
            row["outcomes"][other] = {"interval": interval, "outcome": _outcome(interval)}
        per_task[env_id] = row
    complete = {suite: _complete(counted.get(suite, []), planned.get(suite, {})) for suite in SUITES}
    result: dict[str, Any] = {"plan": PLAN, "per_task": per_task, "not_counted": left_out, "failed": list(failed)}
    result["provenance"] = _provenance(committed)  # of every committed run, counted or not
    result["aggregate"] = _aggregate(paper8, random_scores, reps)
    # the claims on the eight tasks need every planned paper8 run, and all eight tasks in the aggregate
    result["complete"] = complete["paper8"] and result["aggregate"]["tasks"] == list(TASKS)
    result["suites_complete"] = complete
    result["sample_efficiency"] = _sample_efficiency(paper8)
    result["components"] = _components(counted, paper8, random_scores, planned, result["complete"])
    result["barrier"] = _barrier(counted.get("barrier", []), complete["barrier"])
    result["claims"] = _claims(result)
    result["goals"] = _goals(result)
    return result


def _planned_seeds(planned: Plan, suite: str, label: str, env_id: str) -> list[int]:
    return sorted(seed for (name, task, seed) in planned.get(suite, {}) if (name, task) == (label, env_id))


def _complete(runs: list[dict[str, Any]], plan: Mapping[tuple[str, str, int], Any], labels: Sequence[str] = ()) -> bool:
    """Whether every run the plan names (of ``labels``, default: all) is among ``runs`` (the counted ones)."""
    wanted = {key for key in plan if not labels or key[0] in labels}
    return bool(wanted) and wanted <= {(s["label"], s["env_id"], s["seed"]) for s in runs}


def planned_runs(suites_file: Any = None) -> dict[str, dict[tuple[str, str, int], dict[str, int]]]:
    """The runs the suite file's ``paper8``, ``components`` and ``barrier`` name, with their :data:`SETTINGS`."""
    return {
        name: {(run.label, run.env_id, run.seed): {key: getattr(run, key) for key in SETTINGS} for run in suite.runs}
        for name, suite in ((name, load_suite(name, suites_file)) for name in SUITES)
    }


def _mean(row: dict[str, Any], label: str) -> float:
    """A task row's mean final return of ``label`` (``-inf`` without runs)."""
    return float(row["algorithms"][label].get("final", {}).get("mean", -np.inf))


def _goals(result: dict[str, Any]) -> list[dict[str, Any]]:
    """The plan's goals (aimed at, not rules): met or not, with the numbers."""
    per_task, aggregate, efficiency = result["per_task"], result["aggregate"], result["sample_efficiency"]
    level = sum(
        row.get("outcomes", {}).get(row.get("best_baseline"), {}).get("outcome") in ("win", "tie") for row in per_task.values()
    )
    iqm = aggregate.get("iqm", {}).get(DEFAULTS, (float("nan"),))[0]
    ahead = sum(_mean(row, DEFAULTS) > _mean(row, ONE_SEGMENT) > -np.inf for row in per_task.values())
    early = sum(1 for row in efficiency.values() if row[DEFAULTS]["steps"] is not None and row[DEFAULTS]["steps"] <= 500_000)
    goals = [
        ("at least the best baseline (win or tie) on 6 of 8 tasks", f"{level} of 8", level >= 6),
        ("the 8-task IQM at least 1.2", number_text(iqm, ".2f"), bool(iqm >= 1.2)),
        ("3 segments ahead of 1 on most tasks", f"{ahead} of 8", ahead >= 5),
        ("the best baseline's 1M return reached by 500k steps on most tasks", f"{early} of 8", early >= 5),
    ]
    status = (lambda met: "met" if met else "not met") if result["complete"] else (lambda met: "pending")
    out = [{"goal": goal, "value": value, "status": status(met)} for goal, value, met in goals]
    if any(cell["seeds"] < cell["runs"] for row in efficiency.values() for cell in row.values()):
        out[3]["status"] = "pending"  # a seed's evaluations at other steps: its mean curve is not over every seed
    return out


def _machine(run: dict[str, Any]) -> str:
    """The CPU that ran a run (``machine.json``, written as it is committed), or only its kernel build before that."""
    machine, cores = read_machine(run["_dir"]) or {}, run.get("host", {}).get("cpu_count")
    if "model name" in machine:
        avx512 = ", AVX-512" if str(machine.get("avx512f")) == "True" else ""
        return f"{machine['model name']} (family {machine['cpu family']} model {machine['model']}{avx512}), {cores} cores"
    return f"CPU not recorded, {run.get('versions', {}).get('platform')}, {cores} cores"


def _provenance(summaries: dict[str, list[dict[str, Any]]]) -> dict[str, Any]:
    """
    Per suite, how many runs came from each (commit, tags, dirty), all of which must be the tag's with a clean
    tree, and from each machine; and the (task, seed) groups whose runs name more than one machine
    (docs/benchmarks/paper8/machines.txt).
    """
    out: dict[str, Any] = {}
    for suite, runs in summaries.items():
        versions, machines = [run.get("versions", {}) for run in runs], [_machine(run) for run in runs]
        groups: dict[str, set[str]] = {}
        for run, machine in zip(runs, machines, strict=True):
            groups.setdefault(f"{run['env_id']} seed {run['seed']}", set()).add(machine)
        out[suite] = {
            "commits": Counter(
                f"{str(v.get('git_commit'))[:7]} tags {v.get('git_tags')} dirty {v.get('git_dirty')}" for v in versions
            ),
            "machines": Counter(machines),
            "mixed_groups": sorted(group for group, names in groups.items() if len(names) > 1),
            "runs": len(runs),
            "from_the_tag": sum(from_the_tag(run) for run in runs),
        }
    return out


def normaliser(paper8: list[dict], env_id: str, random_scores: dict[str, float]) -> tuple[str, float] | None:
    """
    The across-task normaliser of a task: its best baseline by mean final return over seeds 10-12 and that mean
    (seeds 13 and 14 enter only the per-task tables); ``None`` unless both baselines have those runs and the best
    mean is above the task's random score.
    """
    runs = {b: _finals(_runs(paper8, b, env_id, AGGREGATE_SEEDS)) for b in BASELINES}
    if not all(len(values) == len(AGGREGATE_SEEDS) for values in runs.values()) or env_id not in random_scores:
        return None
    best = max(BASELINES, key=lambda b: float(np.mean(runs[b])))
    mean = float(np.mean(runs[best]))
    return (best, mean) if mean > random_scores[env_id] else None


def _aggregate(paper8: list[dict], random_scores: dict[str, float], reps: int) -> dict[str, Any]:
    """
    Normalised final scores (random 0, :func:`normaliser`'s mean 1) of seeds 10-12, over every task that has them
    for all four algorithms and a normaliser above the random score.
    """
    left_out: dict[str, str] = {}
    normalisers: dict[str, dict[str, Any]] = {}
    for env_id in TASKS:
        if not all(len(_runs(paper8, label, env_id, AGGREGATE_SEEDS)) == len(AGGREGATE_SEEDS) for label in LABELS):
            left_out[env_id] = "not every algorithm has its runs of seeds 10-12"
        elif (found := normaliser(paper8, env_id, random_scores)) is None:
            left_out[env_id] = "no normaliser: the best baseline's final mean is not above the random score"
        else:
            normalisers[env_id] = {"baseline": found[0], "mean": found[1]}
    tasks = [env_id for env_id in TASKS if env_id not in left_out]
    if not tasks:
        return {"tasks": [], "left_out": left_out}
    scores: dict[str, list[np.ndarray]] = {label: [] for label in LABELS}
    for env_id in tasks:
        best, zero = float(normalisers[env_id]["mean"]), random_scores[env_id]
        for label in scores:
            finals = np.asarray(_finals(_runs(paper8, label, env_id, AGGREGATE_SEEDS)))
            scores[label].append((finals - zero) / (best - zero))
    out: dict[str, Any] = {"tasks": tasks, "left_out": left_out, "normalisers": normalisers}
    out.update(iqm={}, probability_of_improvement={}, profiles={})
    for label, task_scores in scores.items():
        out["iqm"][label] = stats.bootstrap_iqm(task_scores, reps=reps, confidence=CONFIDENCE, seed=0)
        out["profiles"][label] = performance_profile(task_scores).tolist()
    for other in (*BASELINES, ONE_SEGMENT):
        out["probability_of_improvement"][other] = stats.bootstrap_probability_of_improvement(
            scores[DEFAULTS], scores[other], reps=reps, confidence=CONFIDENCE, seed=0
        )
    out["taus"] = PROFILE_TAUS.tolist()
    return out


def _sample_efficiency(paper8: list[dict]) -> dict[str, dict[str, Any]]:
    """Per task and algorithm: the step at which its mean evaluation curve reaches the best final mean of the others."""
    out: dict[str, dict[str, Any]] = {}
    labels = (DEFAULTS, *BASELINES)
    for env_id in TASKS:
        finals = {label: _finals(_runs(paper8, label, env_id)) for label in labels}
        if not all(finals.values()):
            continue
        out[env_id] = {}
        for label in labels:
            target = max(float(np.mean(finals[other])) for other in labels if other != label)
            curves = [c for c in (_curve(run) for run in _runs(paper8, label, env_id)) if c is not None]
            steps, used = steps_to_reach(curves, target), len(_common_curves(curves))
            out[env_id][label] = {"target": target, "steps": steps, "seeds": used, "runs": len(curves)}
    return out


def _two_part(
    first: dict[str, list[float]], second: dict[str, list[float]], zero: dict[str, float], one: dict[str, float]
) -> dict[str, Any]:
    """
    The rule of claims 5 and 6 on the three core tasks: ``first`` is ahead if its mean final return is higher on
    at least 2 of 3 tasks **and** its mean normalised score ``(v - zero) / (one - zero)`` over all its runs is
    higher; ``second`` is ahead by the same rule; undecided otherwise.
    """
    higher = sum(np.mean(first[t]) > np.mean(second[t]) for t in CORE_TASKS)
    lower = sum(np.mean(first[t]) < np.mean(second[t]) for t in CORE_TASKS)
    means = [
        float(np.mean([(v - zero[t]) / (one[t] - zero[t]) for t in CORE_TASKS for v in side[t]])) for side in (first, second)
    ]
    if higher >= 2 and means[0] > means[1]:
        verdict = "first ahead"
    elif lower >= 2 and means[1] > means[0]:
        verdict = "second ahead"
    else:
        verdict = "undecided"
    return {"higher_on": int(higher), "lower_on": int(lower), "mean": means, "verdict": verdict}


def _pending(n: int, planned: int) -> dict[str, Any]:
    return {"higher_on": None, "lower_on": None, "mean": [None, None], "verdict": "pending", "n": n, "planned": planned}


def _components(
    counted: dict[str, list[dict]], paper8: list[dict], random_scores: dict[str, float], planned: Plan, paper8_complete: bool
) -> dict[str, Any]:
    """
    Claim 5: the defaults against each ablation, seeds 10-12 of the core tasks, normalised as the aggregate
    (:func:`normaliser`); a row waits for every planned run it reads (components' and paper8's, which gives the
    normaliser and the one-segment ablation).
    """
    components = counted.get("components", [])
    defaults = {t: _finals(_runs(components, DEFAULTS, t, AGGREGATE_SEEDS)) for t in CORE_TASKS}
    found = {t: normaliser(paper8, t, random_scores) for t in CORE_TASKS}
    out: dict[str, Any] = {}
    for label, component in ABLATIONS:
        if label == ONE_SEGMENT:  # paper8's defaults and one-segment runs
            first = {t: _finals(_runs(paper8, DEFAULTS, t, AGGREGATE_SEEDS)) for t in CORE_TASKS}
            second = {t: _finals(_runs(paper8, label, t, AGGREGATE_SEEDS)) for t in CORE_TASKS}
            ready = paper8_complete
        else:
            first, second = defaults, {t: _finals(_runs(components, label, t, AGGREGATE_SEEDS)) for t in CORE_TASKS}
            ready = paper8_complete and _complete(components, planned.get("components", {}), (DEFAULTS, label))
        n = sum(len(v) for v in (*first.values(), *second.values()))
        expected = 2 * len(CORE_TASKS) * len(AGGREGATE_SEEDS)
        if not ready or n != expected or any(value is None for value in found.values()):
            out[label] = {"component": component, **_pending(n, expected), "claim": "pending"}
            continue
        ones = {t: value[1] for t, value in found.items() if value is not None}
        rule = _two_part(first, second, random_scores, ones)
        claim = {"first ahead": "earns its place", "second ahead": "does not", "undecided": "undecided"}[rule["verdict"]]
        out[label] = {"component": component, "n": n, "planned": expected, **rule, "claim": claim}
    return out


def _barrier_active(runs: list[dict[str, Any]]) -> float | None:
    """The mean of ``train/barrier_active`` over every iteration of the runs' ``progress.csv`` (or .gz)."""
    values = []
    for run in runs:
        frame = read_progress(run["_dir"])
        if frame is not None and "train/barrier_active" in frame:
            values.extend(frame["train/barrier_active"].dropna().tolist())
    return float(np.mean(values)) if values else None


def _barrier(barrier: list[dict], complete: bool) -> dict[str, Any]:
    """
    Claim 6's screen (tuning seeds 101-102, 300k steps): returns scaled by the defaults' mean return on each task;
    it waits for every planned run of the suite (``complete``).
    """
    finals = {label: {t: _finals(_runs(barrier, label, t)) for t in CORE_TASKS} for label in BARRIER_LABELS}
    n_planned = len(BARRIER_LABELS) * len(CORE_TASKS) * 2
    out: dict[str, Any] = {"n": len(barrier), "planned": n_planned}
    out["barrier_active"] = {label: _barrier_active([r for r in barrier if r["label"] == label]) for label in BARRIER_LABELS}
    scale = {t: float(np.mean(v)) if v else float("nan") for t, v in finals[DEFAULTS].items()}
    if not complete or not all(value > 0 for value in scale.values()):
        for key in ("lr5_klc1", "trpo_replay-kr01", "trpo_replay-kr003"):
            out[key] = {**_pending(len(barrier), n_planned), "claim": "pending"}
        return out
    zero = dict.fromkeys(CORE_TASKS, 0.0)
    rule = _two_part(finals["trpo_replay-lr5_klc1"], finals["trpo_replay-lr5_klc1_nobarrier"], zero, scale)
    out["lr5_klc1"] = {**rule, "claim": "pays where it binds" if rule["verdict"] == "first ahead" else "not shown to pay"}
    for label in ("trpo_replay-kr01", "trpo_replay-kr003"):
        rule = _two_part(finals[DEFAULTS], finals[label], zero, scale)
        names = {"first ahead": "the defaults ahead", "second ahead": f"{label} ahead", "undecided": "undecided"}
        out[label] = {**rule, "claim": names[rule["verdict"]]}
    return out


def barrier_inert(path: Path = NOBARRIER_CHECK) -> tuple[str, str]:
    """
    Claim 6 at the defaults: the cell and verdict from ``nobarrier_check.txt`` (the parameters after a short run
    with the defaults and with ``barrier_coef`` 0): "inert at the defaults" only if their hashes are the same.
    """
    hashes: dict[str, set[str]] = {}
    if path.is_file():
        for line in path.read_text().splitlines():
            name, _, value = line.rpartition(":")
            if name.endswith((" defaults", " nobarrier")):
                hashes.setdefault(name.rsplit(" ", 1)[1], set()).add(value.strip())
    same = len(hashes.get("defaults", ())) == 1 and hashes.get("defaults") == hashes.get("nobarrier")
    cell = f"the parameters after a short run with barrier_coef 0 and with the defaults (paper8/{path.name}): "
    return cell + ("identical" if same else "not shown identical"), "inert at the defaults" if same else "pending"


def _claims(result: dict[str, Any]) -> list[dict[str, str]]:
    per_task, complete = result["per_task"], result["complete"]
    improvement = result["aggregate"].get("probability_of_improvement", {})
    claims = []  # (claim, deciding cell, verdict); the verdicts of claims 1 to 3 wait for every run
    for baseline in BASELINES:
        outcomes = [row.get("outcomes", {}).get(baseline, {}).get("outcome") for row in per_task.values()]
        wins, losses = outcomes.count("win"), outcomes.count("loss")
        _, low, high = improvement.get(baseline, (None, float("nan"), float("nan")))
        verdict = "confirmed" if low > 0.5 and losses < wins else "refuted" if high < 0.5 or losses > wins else "undecided"
        cell = f"P(TRPOReplay > {baseline}) interval [{low:.2f}, {high:.2f}]; wins {wins}, losses {losses}"
        claims.append((f"1. beats {baseline.upper()} with one hyper-parameter set", cell, verdict if complete else "pending"))
    higher = sum(_mean(row, DEFAULTS) > _mean(row, ONE_SEGMENT) > -np.inf for row in per_task.values())
    _, low, high = improvement.get(ONE_SEGMENT, (None, float("nan"), float("nan")))
    verdict = "confirmed" if higher >= 5 and low > 0.5 else "refuted" if higher <= 3 or high < 0.5 else "undecided"
    cell = f"3 segments ahead on {higher} of 8 tasks; P(3 > 1) interval [{low:.2f}, {high:.2f}]"
    claims.append(("2. replay of 3 policies beats 1 on most tasks", cell, verdict if complete else "pending"))
    row = per_task["HumanoidStandup-v5"]
    outcome = row.get("outcomes", {}).get(ONE_SEGMENT)
    three, one = (row["algorithms"][label].get("final", {}).get("mean") for label in (DEFAULTS, ONE_SEGMENT))
    if outcome and three is not None and one:
        ratio = three / one
        verdict = "confirmed" if outcome["interval"][0] > 0 and ratio >= 1.2 else "refuted" if ratio < 1.0 else "undecided"
        cell = f"difference interval [{outcome['interval'][0]:.0f}, {outcome['interval'][1]:.0f}], ratio {ratio:.2f}"
    else:
        verdict, cell = "pending", "no runs yet"
    claims.append(("3. ... with a large gain on HumanoidStandup", cell, verdict if complete else "pending"))
    claims.append(("4. a trainable std beats a fixed one", "no fixed-std option at the tag", "not tested"))
    # claims 5 and 6 wait for every planned run they read (_components, _barrier)
    for label, entry in result["components"].items():
        means = ", ".join(number_text(value, ".2f") for value in entry["mean"])
        cell = f"the defaults ahead on {entry['higher_on']} of 3 tasks; mean normalised (defaults, ablation) {means}"
        cell = cell if entry["higher_on"] is not None else f"{entry['n']} of the {entry['planned']} runs counted"
        claims.append((f"5. {entry['component']} earns its place ({label})", cell, entry["claim"]))
    claims.append(("6. the KL barrier at the defaults", *barrier_inert()))
    barrier = result["barrier"]
    for label in ("trpo_replay-kr01", "trpo_replay-kr003"):
        entry, active = barrier[label], number_text(barrier["barrier_active"].get(label), ".3f")
        cell = f"barrier active in {active} of the steps; the defaults ahead on {entry['higher_on']} of 3 tasks"
        cell = cell if entry["higher_on"] is not None else f"{barrier['n']} of the {barrier['planned']} runs counted"
        claims.append((f"6. the barrier at a radius the steps reach ({label})", cell, entry["claim"]))
    entry = barrier["lr5_klc1"]
    means = ", ".join(number_text(value, ".2f") for value in entry["mean"])
    cell = f"with the barrier ahead on {entry['higher_on']} of 3 tasks; mean scaled return (with, without) {means}"
    cell = cell if entry["higher_on"] is not None else f"{barrier['n']} of the {barrier['planned']} runs counted"
    claims.append(("6. the barrier where it binds (recommendation only)", cell, entry["claim"]))
    return [{"claim": claim, "cell": cell, "verdict": verdict} for claim, cell, verdict in claims]


# --- the report ---


def _number(value: float | None) -> str:
    """A return: no decimals from 100 on, two below (Reacher's and Pusher's returns are a few units)."""
    return number_text(value, ".0f" if value is not None and abs(value) >= 100 else ".2f")


def _mean_text(cell: dict[str, Any] | None) -> str:
    """A final or late cell's ``mean ± s.e. [interval]`` (``n/a`` without runs)."""
    if not cell:
        return "n/a"
    bounds = f" [{_number(cell['interval'][0])}, {_number(cell['interval'][1])}]" if cell.get("interval") else ""
    return f"{_number(cell['mean'])} ± {_number(cell['se'])}{bounds}"


def _markdown(result: dict[str, Any]) -> list[str]:
    lines = [
        "# The pre-registered evaluation (issue 28)",
        "",
        f"The statistics and rules of [{Path(PLAN).name}]({Path(PLAN).name}), computed by "
        "[paper8/evaluate.py](paper8/evaluate.py). The plan was committed at the tag "
        f"{EVAL_TAG} ({EVAL_COMMIT[:7]}, {EVAL_COMMIT_TIME} Unix time), before every run: a run counts only if it "
        "records that commit and started after it (and the plan names it, with its suite's settings, and it trained "
        "its whole budget with every evaluation).",
        "Seeds 10-14 / 10-12 were never used before; nothing was chosen on them.",
        ""
        if result["complete"]
        else "**Partial: not every run is in yet; a verdict that needs a missing run reads pending.**",
        "",
        "## Provenance",
        "",
        *(
            f"- `{suite}`: {entry['from_the_tag']} of {entry['runs']} runs from the tag {EVAL_TAG}; commits "
            + "; ".join(f"{key}: {n}" for key, n in entry["commits"].items())
            + "; machines "
            + "; ".join(f"{key}: {n}" for key, n in entry["machines"].items())
            + (
                "; (task, seed) groups from more than one machine (see paper8/machines.txt): "
                + ", ".join(entry["mixed_groups"])
                if entry["mixed_groups"]
                else "; every (task, seed) group from one machine"
            )
            for suite, entry in result["provenance"].items()
        ),
        *([f"- not counted, left out of every number: {', '.join(out)}"] if (out := result.get("not_counted")) else []),
        *([f"- failed (FAILED.json): {', '.join(failed)}"] if (failed := result.get("failed")) else []),
        "",
        "## Per task (final: 10 episodes after 1M steps; late: the evaluations after 600k steps)",
        "",
        "Late is the mean of the periodic evaluations at 650k to 950k and of the first 5 episodes of the final one "
        "(evaluations.npz's last row), so it shares those 5 episodes with final. Every seed of the task counts here "
        "(10-14 on the three core tasks), as in claims 1 and 2's counts of tasks.",
        "",
    ]
    rows = []
    for env_id, row in result["per_task"].items():
        for label, cell in row["algorithms"].items():
            outcome = row.get("outcomes", {}).get(label, {}).get("outcome", "")
            note = f" (zoo fallback entry {', '.join(cell['zoo_entry'])})" if cell.get("fallback") else ""
            finished = f"{cell['n']}/{cell['planned']}"
            rows.append([env_id, label + note, finished, _mean_text(cell.get("final")), _mean_text(cell.get("late")), outcome])
    header = ["task", "algorithm", "runs", "final mean ± s.e. [95% interval]", "late mean ± s.e.", "vs TRPOReplay"]
    lines += markdown_table(header, rows)
    lines += [
        "",
        "Normalised score of TRPOReplay's final mean (random 0, the best baseline's final mean over all the task's "
        "seeds 1): "
        + ", ".join(f"{env_id} {number_text(row.get('normalized'), '.2f')}" for env_id, row in result["per_task"].items()),
        "",
        "TRPOReplay / best baseline (final): "
        + ", ".join(
            f"{env_id} {number_text(row.get('ratio'), '.2f')} ({row.get('best_baseline', 'n/a')})"
            for env_id, row in result["per_task"].items()
        )
        + " (n/a where one of the two means is not positive, as on tasks with negative returns: the normalised score"
        " above compares them there).",
        "",
    ]
    aggregate = result["aggregate"]
    lines += ["## Across the tasks (seeds 10-12; random 0, the best baseline's final mean over seeds 10-12 1)", ""]
    if aggregate["tasks"]:
        normalisers = ", ".join(f"{t} {n['baseline']} {_number(n['mean'])}" for t, n in aggregate["normalisers"].items())
        lines += [f"Tasks: {', '.join(aggregate['tasks'])}. Normalisers (claim 5's too): {normalisers}.", ""]
        iqm = [[label, interval_text(*numbers)] for label, numbers in aggregate["iqm"].items()]
        lines += markdown_table(["algorithm", "IQM [95% stratified bootstrap]"], iqm)
        rows = [[label, interval_text(*numbers)] for label, numbers in aggregate["probability_of_improvement"].items()]
        lines += ["", *markdown_table(["P(TRPOReplay > X)", "point [95%]"], rows)]
        taus = aggregate["taus"]
        shown = [i for i, tau in enumerate(taus) if abs(round(tau * 4) - tau * 4) < 1e-9]  # 0, 0.25, ..., 2
        lines += ["", "Performance profile: the fraction of runs above a normalised score tau.", ""]
        profiles = [[label, *(f"{profile[i]:.2f}" for i in shown)] for label, profile in aggregate["profiles"].items()]
        lines += markdown_table(["algorithm", *(f"{taus[i]:.2f}" for i in shown)], profiles)
    else:
        lines.append("No task has all four algorithms on seeds 10-12 yet.")
    if aggregate.get("left_out"):
        reasons = "; ".join(f"{env_id} ({why})" for env_id, why in aggregate["left_out"].items())
        lines += ["", f"Left out of the aggregate: {reasons}."]
    lines += [
        "",
        "## Sample efficiency (first evaluation step at which the mean curve reaches the best final mean of the others)",
        "",
    ]

    def reached(cell: dict[str, Any]) -> str:
        target = number_text(cell["target"])
        seeds = f", {cell['seeds']} of {cell['runs']} seeds" if cell["seeds"] < cell.get("runs", cell["seeds"]) else ""
        return f"{number_text(cell['steps'])} (target {target}{seeds})" if cell["steps"] else f"not reached ({target}{seeds})"

    efficiency = result["sample_efficiency"].items()
    rows = [[env_id, *(reached(row[label]) for label in (DEFAULTS, *BASELINES))] for env_id, row in efficiency]
    lines += markdown_table(["task", DEFAULTS, *BASELINES], rows)
    claims = [[claim["claim"], claim["cell"], claim["verdict"]] for claim in result["claims"]]
    lines += ["", "## Claims (the plan's rules)", "", *markdown_table(["claim", "deciding cell", "verdict"], claims)]
    mixed = [f"{suite} {group}" for suite, entry in result["provenance"].items() for group in entry["mixed_groups"]]
    lines += [
        "",
        "(task, seed) groups whose runs name more than one kind of machine: "
        + (", ".join(mixed) + " (paper8/machines.txt records the check that they compute the same)" if mixed else "none")
        + "; they keep no verdict pending (the plan's amendment of 2026-12-25).",
    ]
    goals = [[goal["goal"], goal["value"], goal["status"]] for goal in result["goals"]]
    lines += ["", "## Goals (aimed at, not rules)", "", *markdown_table(["goal", "value", "status"], goals)]
    lines += ["", "Learning curves and TRPOReplay's diagnostics per task: the suites' own reports (paper8.md, components.md)."]
    return [*lines, ""]


def load_random_scores(path: Path = RANDOM_SCORES) -> dict[str, float]:
    """The random score of each task (``random_scores.py``'s file), checked against what the plan defines."""
    if not path.is_file():
        raise FileNotFoundError(f"{path}: the normalisation's random scores (docs/benchmarks/paper8/random_scores.py)")
    content = json.loads(path.read_text())
    scores = content.get("scores", {})
    if content.get("env_seeds") != RANDOM_ENV_SEEDS or sorted(scores) != sorted(TASKS):
        raise ValueError(f"{path}: not the plan's random scores (env seeds {RANDOM_ENV_SEEDS}, the eight tasks)")
    if any(entry.get("n_episodes") != RANDOM_EPISODES for entry in scores.values()):
        raise ValueError(f"{path}: each random score must be the mean of {RANDOM_EPISODES} episodes")
    return {env_id: float(entry["mean"]) for env_id, entry in scores.items()}


def write_evaluation_report(
    summaries: dict[str, list[dict[str, Any]]],
    out_dir: Path,
    suites_file: Any = None,
    random_scores: Path = RANDOM_SCORES,
    failed: Sequence[str] = (),
) -> list[Path]:
    """``paper8_evaluation.md`` and ``.json`` in ``out_dir``."""
    result = evaluate(summaries, load_random_scores(random_scores), planned_runs(suites_file), failed=failed)
    out_dir.mkdir(parents=True, exist_ok=True)  # (as `benchmark report --out` makes its folder)
    md, js = out_dir / "paper8_evaluation.md", out_dir / "paper8_evaluation.json"
    md.write_text("\n".join(_markdown(result)))
    js.write_text(json.dumps(json_safe(result), indent=1) + "\n")
    return [md, js]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--results", type=Path, default=Path("docs/benchmarks/results"), help="the committed runs")
    parser.add_argument("--out", type=Path, default=Path("docs/benchmarks"), help="where the report goes")
    parser.add_argument("--suites-file", default=None, help="the suites' file (hyperparams/benchmark_suites.yml)")
    parser.add_argument("--random-scores", type=Path, default=RANDOM_SCORES, help="paper8/random_scores.json")
    args = parser.parse_args()
    found = load_results(args.results)
    if "paper8" not in found:
        raise SystemExit(f"evaluate.py: no paper8 runs under {args.results}")
    summaries = {name: found[name].summaries for name in SUITES if name in found}
    failed = [str(record.get("run_id")) for name in SUITES if name in found for record in found[name].failures]
    for path in write_evaluation_report(summaries, args.out, args.suites_file, args.random_scores, failed):
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
