"""The pre-registered evaluation's statistics (docs/benchmarks/paper8/evaluate.py) on synthetic runs."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sb3_trpo_replay.benchmark.suites import load_suite

SPEC = importlib.util.spec_from_file_location(
    "paper8_evaluate", Path(__file__).parents[1] / "docs/benchmarks/paper8/evaluate.py"
)
assert SPEC is not None and SPEC.loader is not None
ev = importlib.util.module_from_spec(SPEC)
sys.modules[SPEC.name] = ev
SPEC.loader.exec_module(ev)


def test_the_suites_standard_reports_point_to_the_plans_report():
    for name in ev.SUITES:
        description = load_suite(name).description
        assert "paper8_plan.md" in description and "paper8_evaluation.md (docs/benchmarks/paper8/evaluate.py)" in description


def _run(tmp_path: Path, label: str, env_id: str, seed: int, final: float, curve: list[float]) -> dict[str, Any]:
    folder = tmp_path / label / env_id / f"seed_{seed}"
    folder.mkdir(parents=True)
    steps = np.arange(1, len(curve) + 1) * 50_000
    np.savez(folder / "evaluations.npz", timesteps=steps, results=np.repeat(np.asarray(curve)[:, None], 5, axis=1))
    algo = "trpo_replay" if label.startswith("trpo_replay") else label
    config = {"hyperparams_entry": "Ant-v4", "hyperparams_entry_note": "its Ant-v4 entry (zoo_fallback_entry)"}
    return {
        "label": label,
        "algo": algo,
        "env_id": env_id,
        "seed": seed,
        "n_timesteps": 1_000_000,
        "num_timesteps": 1_000_000,
        "final_eval": {"mean": final},
        "config": config,
        "versions": {"git_commit": "ccbe307", "git_tags": ["eval-1"], "git_dirty": False},
        "_dir": str(folder),
    }


def test_late_return_and_steps_to_reach(tmp_path):
    curve = [float(i) for i in range(1, 21)]  # 50k ... 1M
    run = _run(tmp_path, "ppo", "Hopper-v5", 10, 20.0, curve)
    assert ev.late_return(run) == pytest.approx(np.mean(curve[12:]))  # 650k to 1M: the last 8 of 20
    steps, values = np.arange(1, 21) * 50_000, np.asarray(curve)
    assert ev.steps_to_reach([(steps, values), (steps, values + 2)], 6.0) == 250_000  # mean curve i + 1 >= 6
    assert ev.steps_to_reach([(steps, values)], 100.0) is None


def test_intervals_and_outcomes():
    low, high = ev.difference_interval([10.0, 11.0, 12.0], [1.0, 2.0, 3.0], reps=2000)
    assert 7.0 <= low <= high <= 11.0 and ev._outcome((low, high)) == "win"
    tie = ev.difference_interval([1.0, 5.0], [2.0, 4.0], reps=2000)
    assert ev._outcome(tie) == "tie" and tie == ev.difference_interval([1.0, 5.0], [2.0, 4.0], reps=2000)  # its own seed
    low, high = ev.mean_interval([1.0, 2.0, 3.0], reps=2000)
    assert 1.0 <= low < 2.0 < high <= 3.0
    profile = ev.performance_profile([np.array([0.5, 1.5]), np.array([2.5])], np.array([0.0, 1.0, 2.0, 3.0]))
    assert profile.tolist() == pytest.approx([1.0, 2 / 3, 1 / 3, 0.0])


def _suite(tmp_path: Path, seeds_by_task: dict[str, list[int]], scale: dict[str, float]) -> list[dict[str, Any]]:
    runs = []
    for env_id, seeds in seeds_by_task.items():
        for seed in seeds:
            for label, level in scale.items():
                final = level * (100 + seed)
                runs.append(_run(tmp_path, label, env_id, seed, final, list(np.linspace(0, final, 20))))
    return runs


def test_the_claims_follow_the_plans_rules(tmp_path):
    seeds = {env_id: [10, 11, 12, 13, 14] if env_id in ev.CORE_TASKS else [10, 11, 12] for env_id in ev.TASKS}
    # the defaults at 2x PPO and 1.5x TRPO on every task, 3 segments at 1.25x 1 segment
    paper8 = _suite(tmp_path / "paper8", seeds, {"trpo_replay": 2.0, "trpo_replay-seg1": 1.6, "ppo": 1.0, "trpo": 4 / 3})
    planned = {"paper8": {(r["label"], r["env_id"]): len(seeds[r["env_id"]]) for r in paper8}, "components": {}, "barrier": {}}
    result = ev.evaluate({"paper8": paper8}, dict.fromkeys(ev.TASKS, 0.0), planned, reps=500)
    assert result["complete"]
    row = result["per_task"]["Hopper-v5"]
    assert row["best_baseline"] == "trpo" and row["ratio"] == pytest.approx(1.5)
    assert {key: value["outcome"] for key, value in row["outcomes"].items()} == {
        "ppo": "win",
        "trpo": "win",
        "trpo_replay-seg1": "win",
    }
    # normalised by the best baseline's final mean: TRPO is 1 on every task, the defaults 1.5
    point, _, _ = result["aggregate"]["iqm"]["trpo_replay"]
    assert point == pytest.approx(1.5 * np.mean([110 / 112, 1.0, 112 / 112]), rel=0.05)
    verdicts = {claim["claim"]: claim["verdict"] for claim in result["claims"]}
    assert verdicts["1. beats PPO with one hyper-parameter set"] == "confirmed"
    assert verdicts["2. replay of 3 policies beats 1 on most tasks"] == "confirmed"
    assert verdicts["3. ... with a large gain on HumanoidStandup"] == "confirmed"  # ratio 1.25, interval above 0
    assert verdicts["4. a trainable std beats a fixed one"] == "not tested"
    # the defaults reach PPO's and TRPO's best final mean (4/3 of PPO's) by 2/3 of their curve
    assert result["sample_efficiency"]["Hopper-v5"]["trpo_replay"]["steps"] <= 700_000

    # a run not from the tag: no verdict
    stray = [dict(run, versions={"git_commit": "abc", "git_tags": []}) if i == 0 else run for i, run in enumerate(paper8)]
    assert not ev.evaluate({"paper8": stray}, dict.fromkeys(ev.TASKS, 0.0), planned, reps=200)["complete"]
    # one run missing: everything pending
    partial = ev.evaluate({"paper8": paper8[1:]}, dict.fromkeys(ev.TASKS, 0.0), planned, reps=200)
    assert not partial["complete"]
    assert {claim["verdict"] for claim in partial["claims"][:3]} == {"pending"}
    assert partial["aggregate"]["left_out"] == {paper8[0]["env_id"]: "not every algorithm has its runs of seeds 10-12"}
    # a run cut short, or one without its evaluations: left out of every number, everything pending, and said
    short = [dict(run, num_timesteps=900_000) if i == 0 else run for i, run in enumerate(paper8)]
    (Path(paper8[1]["_dir"]) / "evaluations.npz").rename(Path(paper8[1]["_dir"]) / "moved.npz")
    cut = ev.evaluate({"paper8": short}, dict.fromkeys(ev.TASKS, 0.0), planned, reps=200)
    (Path(paper8[1]["_dir"]) / "moved.npz").rename(Path(paper8[1]["_dir"]) / "evaluations.npz")
    assert not cut["complete"] and {claim["verdict"] for claim in cut["claims"][:3]} == {"pending"}
    assert cut["not_whole"] == [f"paper8/{r['label']}/{r['env_id']}/seed_{r['seed']}" for r in paper8[:2]]
    assert cut["per_task"][paper8[0]["env_id"]]["algorithms"][paper8[0]["label"]]["n"] == len(seeds[paper8[0]["env_id"]]) - 1
    assert "left out of every number (not trained to their budget" in "\n".join(ev._markdown(cut))
    # a best baseline not above the random score: no normaliser, the task is left out (and said why)
    random_scores = {**dict.fromkeys(ev.TASKS, 0.0), "Reacher-v5": 1e9}
    unnormalised = ev.evaluate({"paper8": paper8}, random_scores, planned, reps=200)
    assert not unnormalised["complete"] and "Reacher-v5" not in unnormalised["aggregate"]["tasks"]
    assert "Reacher-v5 (no normaliser: the best baseline's final mean is not above" in "\n".join(ev._markdown(unnormalised))


def test_components_barrier_and_goals(tmp_path):
    seeds = {env_id: [10, 11, 12, 13, 14] if env_id in ev.CORE_TASKS else [10, 11, 12] for env_id in ev.TASKS}
    paper8 = _suite(tmp_path / "paper8", seeds, {"trpo_replay": 2.0, "trpo_replay-seg1": 1.6, "ppo": 1.0, "trpo": 4 / 3})
    core = {env_id: [10, 11, 12] for env_id in ev.CORE_TASKS}
    components = _suite(tmp_path / "components", core, {"trpo_replay": 2.0, "trpo_replay-adamopt": 1.0})
    barrier = _suite(
        tmp_path / "barrier",
        {t: [101, 102] for t in ev.CORE_TASKS},
        {
            "trpo_replay": 2.0,
            "trpo_replay-kr01": 2.5,
            "trpo_replay-kr003": 2.0,
            "trpo_replay-lr5_klc1": 1.5,
            "trpo_replay-lr5_klc1_nobarrier": 1.0,
        },
    )
    planned = {
        "paper8": {(r["label"], r["env_id"]): len(seeds[r["env_id"]]) for r in paper8},
        "components": {(r["label"], r["env_id"]): 3 for r in components},
        "barrier": {(r["label"], r["env_id"]): 2 for r in barrier},
    }
    result = ev.evaluate(
        {"paper8": paper8, "components": components, "barrier": barrier}, dict.fromkeys(ev.TASKS, 0.0), planned, reps=200
    )
    assert result["components"]["trpo_replay-adamopt"]["claim"] == "earns its place"
    assert result["components"]["trpo_replay-seg1"]["claim"] == "earns its place"  # paper8's runs
    assert result["components"]["trpo_replay-seg5"]["claim"] == "pending"  # no runs
    assert result["barrier"]["lr5_klc1"]["claim"] == "pays where it binds"
    assert result["barrier"]["trpo_replay-kr01"]["claim"] == "trpo_replay-kr01 ahead"
    assert result["barrier"]["trpo_replay-kr003"]["claim"] == "undecided"  # level everywhere
    goals = {goal["goal"]: goal["status"] for goal in result["goals"]}
    assert goals["the 8-task IQM at least 1.2"] == "met" and goals["3 segments ahead of 1 on most tasks"] == "met"
    text = "\n".join(ev._markdown(result))
    assert "| 5. K-FAC (against Adam) earns its place (trpo_replay-adamopt) |" in text and "## Goals" in text
    verdicts = {claim["claim"]: claim["verdict"] for claim in result["claims"]}
    adam = "5. K-FAC (against Adam) earns its place (trpo_replay-adamopt)"
    binds = "6. the barrier where it binds (recommendation only)"
    assert verdicts[adam] == "earns its place" and verdicts[binds] == "pays where it binds"

    # claims 5 and 6 wait for their runs from the tag with a clean tree, claim 5 for paper8's too
    def verdicts_with(**suites: list[dict[str, Any]]) -> dict[str, str]:
        every = {"paper8": paper8, "components": components, "barrier": barrier, **suites}
        claims = ev.evaluate(every, dict.fromkeys(ev.TASKS, 0.0), planned, reps=50)["claims"]
        return {claim["claim"]: claim["verdict"] for claim in claims}

    dirty = [dict(run, versions={**run["versions"], "git_dirty": True}) if i == 0 else run for i, run in enumerate(components)]
    assert verdicts_with(components=dirty)[adam] == "pending" and verdicts_with(components=dirty)[binds] != "pending"
    assert verdicts_with(paper8=paper8[1:])[adam] == "pending"
    stray = [dict(run, versions={"git_commit": "abc", "git_tags": []}) if i == 0 else run for i, run in enumerate(barrier)]
    assert verdicts_with(barrier=stray)[binds] == "pending" and verdicts_with(barrier=stray)[adam] == "earns its place"


def test_provenance_names_each_runs_machine_and_the_groups_from_more_than_one(tmp_path):
    runs = [
        _run(tmp_path, "trpo_replay", "Hopper-v5", 10, 1.0, [1.0]),
        _run(tmp_path, "ppo", "Hopper-v5", 10, 1.0, [1.0]),
        _run(tmp_path, "ppo", "Walker2d-v5", 10, 1.0, [1.0]),
    ]
    intel = {"cpu family": "6", "model": "106", "model name": "Intel Xeon", "avx512f": "True", "platform": "Linux-A"}
    for run in runs:
        run["host"] = {"hostname": "vm", "cpu_count": 2}
    for run in (runs[0], runs[2]):
        (Path(run["_dir"]) / "machine.json").write_text(json.dumps(intel))
    runs[1]["versions"] = {**runs[1]["versions"], "platform": "Linux-B"}  # committed before machine.json existed
    provenance = ev._provenance({"paper8": runs})["paper8"]
    assert provenance["machines"] == {"Intel Xeon (family 6 model 106), 2 cores": 2, "CPU not recorded, Linux-B, 2 cores": 1}
    assert provenance["mixed_groups"] == ["Hopper-v5 seed 10"]
    planned = {"paper8": {(r["label"], r["env_id"]): 3 for r in runs}, "components": {}, "barrier": {}}
    markdown = "\n".join(ev._markdown(ev.evaluate({"paper8": runs}, dict.fromkeys(ev.TASKS, 0.0), planned, reps=100)))
    assert "(task, seed) groups from more than one machine (see paper8/machines.txt): Hopper-v5 seed 10" in markdown
    # one machine throughout
    provenance = ev._provenance({"paper8": [runs[0], runs[2]]})["paper8"]
    assert provenance["mixed_groups"] == [] and provenance["machines"] == {"Intel Xeon (family 6 model 106), 2 cores": 2}
