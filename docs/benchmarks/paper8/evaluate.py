"""
The statistics and claim rules of the pre-registered evaluation (docs/benchmarks/paper8_plan.md, issue 28), as
the plan defines them, on the finished runs of the suites ``paper8``, ``components`` and ``barrier``: written to
``paper8_evaluation.md`` / ``.json`` beside the suites' standard reports (``benchmark report``), from main:

    .venv/bin/python docs/benchmarks/paper8/evaluate.py [--results docs/benchmarks/results] [--out docs/benchmarks]

Until every run of a rule is in, its verdict reads "pending" and the numbers are partial. (This study's own
analysis, beside its other scripts; the package's benchmark layer knows nothing of it.)
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sb3_trpo_replay.benchmark import stats
from sb3_trpo_replay.benchmark.logs import read_evaluations, read_machine, read_progress
from sb3_trpo_replay.benchmark.report import load_results
from sb3_trpo_replay.benchmark.suites import load_suite
from sb3_trpo_replay.benchmark.tables import interval_text, markdown_table, number_text

#: The plan's settings
PLAN = "docs/benchmarks/paper8_plan.md"
SUITES = ("paper8", "components", "barrier")
EVAL_TAG = "eval-1"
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


# --- per-run metrics ---


def late_return(run: dict[str, Any]) -> float | None:
    """The mean of the evaluations after ``LATE_FRACTION`` of the budget (650k to 1M: 8 rows of 5 episodes)."""
    if (evaluations := read_evaluations(run["_dir"])) is None:
        return None
    late = evaluations[0] > LATE_FRACTION * float(run["n_timesteps"])
    return float(evaluations[1][late].mean()) if late.any() else None


def _whole(run: dict[str, Any]) -> bool:
    """A run counts only if it trained its whole budget and its evaluations cover the late part of it."""
    return int(run.get("num_timesteps", 0)) >= int(run["n_timesteps"]) and late_return(run) is not None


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
    planned: Mapping[str, Mapping[tuple[str, str], int]],
    reps: int = REPS,
) -> dict[str, Any]:
    """
    The plan's numbers and verdicts from the finished runs of each suite (``summaries[suite]``), the random scores
    of the tasks and how many runs the suite file plans per (label, task) (``planned[suite]``).
    """
    # a run cut short or without its evaluations is left out of every number, and keeps every verdict pending
    committed, not_whole = summaries, {suite: [s for s in runs if not _whole(s)] for suite, runs in summaries.items()}
    summaries = {suite: [s for s in runs if _whole(s)] for suite, runs in summaries.items()}
    paper8 = summaries.get("paper8", [])
    per_task: dict[str, Any] = {}
    complete = True
    for env_id in TASKS:
        row: dict[str, Any] = {"algorithms": {}}
        for label in LABELS:
            runs = _runs(paper8, label, env_id)
            finals, lates = _finals(runs), [v for v in (late_return(r) for r in runs) if v is not None]
            cell: dict[str, Any] = {
                "n": len(runs),
                "planned": int(planned.get("paper8", {}).get((label, env_id), 0)),
                "seeds": [r["seed"] for r in runs],
            }
            complete &= cell["n"] == cell["planned"] and cell["n"] > 0
            for name, values in (("final", finals), ("late", lates)):
                if values:
                    mean, se, _ = stats.mean_and_standard_error(values)
                    interval = mean_interval(values, reps) if len(values) > 1 else None
                    cell[name] = {"mean": mean, "se": se, "interval": interval, "values": values}
            if runs and label in BASELINES:
                config = runs[0].get("config", {})
                cell["zoo_entry"], cell["entry_note"] = config.get("hyperparams_entry"), config.get("hyperparams_entry_note")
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
    left_out = [f"{suite}/{s['label']}/{s['env_id']}/seed_{s['seed']}" for suite, runs in not_whole.items() for s in runs]
    result: dict[str, Any] = {"plan": PLAN, "complete": complete and not left_out, "per_task": per_task, "not_whole": left_out}
    result["provenance"] = _provenance(committed)  # of every committed run, whole or not
    # a run not made from the tag does not count for a verdict (claims 5 and 6 check their own suites: _claims)
    paper8_provenance = result["provenance"].get("paper8", {"from_the_tag": 0, "runs": 1})
    result["complete"] = result["complete"] and paper8_provenance["from_the_tag"] == paper8_provenance["runs"]
    result["aggregate"] = _aggregate(paper8, random_scores, per_task, reps)
    # the claims on the eight tasks need all of them in the aggregate (every run, a valid normaliser)
    result["complete"] = result["complete"] and result["aggregate"]["tasks"] == list(TASKS)
    result["sample_efficiency"] = _sample_efficiency(paper8)
    result["components"] = _components(summaries, paper8, random_scores)
    result["barrier"] = _barrier(summaries.get("barrier", []), planned)
    result["claims"] = _claims(result)
    result["goals"] = _goals(result)
    return result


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
    return [{"goal": goal, "value": value, "status": status(met)} for goal, value, met in goals]


def _machine(run: dict[str, Any]) -> str:
    """The CPU that ran a run (``machine.json``, written as it is committed), or only its kernel build before that."""
    machine, cores = read_machine(run["_dir"]) or {}, run.get("host", {}).get("cpu_count")
    if "model name" in machine:
        return f"{machine['model name']} (family {machine['cpu family']} model {machine['model']}), {cores} cores"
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
            "from_the_tag": sum(EVAL_TAG in (v.get("git_tags") or []) and v.get("git_dirty") is False for v in versions),
        }
    return out


def _aggregate(paper8: list[dict], random_scores: dict[str, float], per_task: dict[str, Any], reps: int) -> dict[str, Any]:
    """
    Normalised final scores (random 0, the best baseline's final mean over all its seeds 1), seeds 10-12 of every
    task that has them for all four algorithms and a normaliser above the random score.
    """
    left_out = {}
    for env_id in TASKS:
        if not all(len(_runs(paper8, label, env_id, AGGREGATE_SEEDS)) == len(AGGREGATE_SEEDS) for label in LABELS):
            left_out[env_id] = "not every algorithm has its runs of seeds 10-12"
        elif "normalized" not in per_task[env_id]:
            left_out[env_id] = "no normaliser: the best baseline's final mean is not above the random score"
    tasks = [env_id for env_id in TASKS if env_id not in left_out]
    if not tasks:
        return {"tasks": [], "left_out": left_out}
    scores: dict[str, list[np.ndarray]] = {label: [] for label in LABELS}
    for env_id in tasks:
        best = per_task[env_id]["algorithms"][per_task[env_id]["best_baseline"]]["final"]["mean"]
        zero = random_scores[env_id]
        for label in scores:
            finals = np.asarray(_finals(_runs(paper8, label, env_id, AGGREGATE_SEEDS)))
            scores[label].append((finals - zero) / (best - zero))
    out: dict[str, Any] = {"tasks": tasks, "left_out": left_out, "iqm": {}, "probability_of_improvement": {}, "profiles": {}}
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


def _components(summaries: dict[str, list[dict]], paper8: list[dict], random_scores: dict[str, float]) -> dict[str, Any]:
    """Claim 5: the defaults against each ablation, seeds 10-12 of the core tasks, normalised as the aggregate."""
    components = summaries.get("components", [])
    defaults = {
        t: _finals(_runs(components, DEFAULTS, t, AGGREGATE_SEEDS)) or _finals(_runs(paper8, DEFAULTS, t, AGGREGATE_SEEDS))
        for t in CORE_TASKS
    }
    best = {
        t: max((float(np.mean(_finals(_runs(paper8, b, t)))) for b in BASELINES if _runs(paper8, b, t)), default=None)
        for t in CORE_TASKS
    }
    normaliser_ok = all(best[t] is not None and t in random_scores and best[t] > random_scores[t] for t in CORE_TASKS)  # type: ignore[operator]
    out: dict[str, Any] = {}
    for label, component in ABLATIONS:
        source = paper8 if label == ONE_SEGMENT else components
        ablation = {t: _finals(_runs(source, label, t, AGGREGATE_SEEDS)) for t in CORE_TASKS}
        n = sum(len(v) for v in ablation.values()) + sum(len(v) for v in defaults.values())
        expected = 2 * len(CORE_TASKS) * len(AGGREGATE_SEEDS)
        if n < expected or not normaliser_ok:
            out[label] = {"component": component, **_pending(n, expected), "claim": "pending"}
            continue
        rule = _two_part(defaults, ablation, random_scores, best)  # type: ignore[arg-type]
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


def _barrier(barrier: list[dict], planned: Mapping[str, Mapping[tuple[str, str], int]]) -> dict[str, Any]:
    """Claim 6's screen (tuning seeds): returns scaled by the defaults' mean return on each task."""
    labels = ("trpo_replay", "trpo_replay-kr01", "trpo_replay-kr003", "trpo_replay-lr5_klc1", "trpo_replay-lr5_klc1_nobarrier")
    finals = {label: {t: _finals(_runs(barrier, label, t)) for t in CORE_TASKS} for label in labels}
    n_planned = sum(planned.get("barrier", {}).values())
    out: dict[str, Any] = {"n": len(barrier), "planned": n_planned}
    out["barrier_active"] = {label: _barrier_active([r for r in barrier if r["label"] == label]) for label in labels}
    scale = {t: float(np.mean(v)) if v else float("nan") for t, v in finals[DEFAULTS].items()}
    if len(barrier) < n_planned or not n_planned or not all(value > 0 for value in scale.values()):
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
    # claims 5 and 6 wait for their suite's runs, all from the tag; claim 5 also for paper8 (its normaliser, 1 segment)
    from_the_tag = {suite: entry["from_the_tag"] == entry["runs"] for suite, entry in result["provenance"].items()}
    ready = complete and from_the_tag.get("components", True)
    for label, entry in result["components"].items():
        means = ", ".join(number_text(value, ".2f") for value in entry["mean"])
        cell = f"the defaults ahead on {entry['higher_on']} of 3 tasks; mean normalised (defaults, ablation) {means}"
        claims.append((f"5. {entry['component']} earns its place ({label})", cell, entry["claim"] if ready else "pending"))
    cell = "the same parameters with barrier_coef 0 (paper8/nobarrier_check.txt)"
    claims.append(("6. the KL barrier at the defaults", cell, "inert at the defaults"))
    barrier_ready = from_the_tag.get("barrier", True)
    for label in ("trpo_replay-kr01", "trpo_replay-kr003"):
        entry, active = result["barrier"][label], number_text(result["barrier"]["barrier_active"].get(label), ".3f")
        cell = f"barrier active in {active} of the steps; the defaults ahead on {entry['higher_on']} of 3 tasks"
        verdict = entry["claim"] if barrier_ready else "pending"
        claims.append((f"6. the barrier at a radius the steps reach ({label})", cell, verdict))
    barrier = result["barrier"]["lr5_klc1"]
    means = ", ".join(number_text(value, ".2f") for value in barrier["mean"])
    cell = f"with the barrier ahead on {barrier['higher_on']} of 3 tasks; mean scaled return (with, without) {means}"
    verdict = barrier["claim"] if barrier_ready else "pending"
    claims.append(("6. the barrier where it binds (recommendation only)", cell, verdict))
    return [{"claim": claim, "cell": cell, "verdict": verdict} for claim, cell, verdict in claims]


# --- the report ---


def _mean_text(cell: dict[str, Any] | None) -> str:
    """A final or late cell's ``mean ± s.e. [interval]`` (``n/a`` without runs)."""
    if not cell:
        return "n/a"
    bounds = f" [{number_text(cell['interval'][0])}, {number_text(cell['interval'][1])}]" if cell.get("interval") else ""
    return f"{number_text(cell['mean'])} ± {number_text(cell['se'])}{bounds}"


def _markdown(result: dict[str, Any]) -> list[str]:
    lines = [
        "# The pre-registered evaluation (issue 28)",
        "",
        f"The statistics and rules of [{Path(PLAN).name}]({Path(PLAN).name}), computed by `benchmark report`.",
        "Seeds 10-14 / 10-12 were never used before; nothing was chosen on them.",
        "" if result["complete"] else "**Partial: not every run is in yet; every verdict reads pending until it is.**",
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
        *(
            [f"- left out of every number (not trained to their budget, or without their evaluations): {', '.join(nw)}"]
            if (nw := result.get("not_whole"))
            else []
        ),
        "",
        "## Per task (final: 10 episodes after 1M steps; late: the evaluations after 600k steps)",
        "",
    ]
    rows = []
    for env_id, row in result["per_task"].items():
        for label, cell in row["algorithms"].items():
            outcome = row.get("outcomes", {}).get(label, {}).get("outcome", "")
            note = " (zoo fallback entry)" if "zoo_fallback_entry" in str(cell.get("entry_note", "")) else ""
            finished = f"{cell['n']}/{cell['planned']}"
            rows.append([env_id, label + note, finished, _mean_text(cell.get("final")), _mean_text(cell.get("late")), outcome])
    header = ["task", "algorithm", "runs", "final mean ± s.e. [95% interval]", "late mean ± s.e.", "vs TRPOReplay"]
    lines += markdown_table(header, rows)
    lines += [
        "",
        "Normalised score of TRPOReplay's final mean (random 0, the best baseline's final mean over its seeds 1): "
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
    lines += ["## Across the tasks (seeds 10-12; random 0, best baseline's final mean 1)", ""]
    if aggregate["tasks"]:
        lines += [f"Tasks: {', '.join(aggregate['tasks'])}.", ""]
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
    goals = [[goal["goal"], goal["value"], goal["status"]] for goal in result["goals"]]
    lines += ["", "## Goals (aimed at, not rules)", "", *markdown_table(["goal", "value", "status"], goals)]
    lines += ["", "Learning curves and TRPOReplay's diagnostics per task: the suites' own reports (paper8.md, components.md)."]
    return [*lines, ""]


def write_evaluation_report(summaries: dict[str, list[dict[str, Any]]], out_dir: Path, suites_file: Any = None) -> list[Path]:
    """``paper8_evaluation.md`` and ``.json`` in ``out_dir`` (random scores: ``out_dir/paper8/random_scores.json``)."""
    scores_path = out_dir / "paper8" / "random_scores.json"
    if not scores_path.is_file():
        raise FileNotFoundError(f"{scores_path}: the normalisation's random scores (docs/benchmarks/paper8/random_scores.py)")
    random_scores = {k: v["mean"] for k, v in json.loads(scores_path.read_text())["scores"].items()}
    planned = {name: Counter((run.label, run.env_id) for run in load_suite(name, suites_file).runs) for name in SUITES}
    result = evaluate(summaries, random_scores, planned)
    md, js = out_dir / "paper8_evaluation.md", out_dir / "paper8_evaluation.json"
    md.write_text("\n".join(_markdown(result)))
    js.write_text(json.dumps(result, indent=1, default=float) + "\n")
    return [md, js]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--results", type=Path, default=Path("docs/benchmarks/results"), help="the committed runs")
    parser.add_argument("--out", type=Path, default=Path("docs/benchmarks"), help="where the report goes")
    parser.add_argument("--suites-file", default=None, help="the suites' file (hyperparams/benchmark_suites.yml)")
    args = parser.parse_args()
    found = load_results(args.results)
    if "paper8" not in found:
        raise SystemExit(f"evaluate.py: no paper8 runs under {args.results}")
    summaries = {name: found[name].summaries for name in SUITES if name in found}
    for path in write_evaluation_report(summaries, args.out, args.suites_file):
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
