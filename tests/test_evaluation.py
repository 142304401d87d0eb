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
    budget = 50_000 * len(curve)
    settings = dict(SETTINGS, n_timesteps=budget)
    return {
        "label": label,
        "algo": algo,
        "env_id": env_id,
        "seed": seed,
        "n_timesteps": budget,
        "num_timesteps": budget,
        "final_eval": {"mean": final, "n_episodes": 10},
        "config": config,
        "versions": {"git_commit": ev.EVAL_COMMIT, "git_tags": ["eval-1", "levers-1"], "git_dirty": False},
        "started_at": ev.EVAL_COMMIT_TIME + 60.0,
        "spec": {"suite": "?", "seed": seed, **settings},
        "_dir": str(folder),
    }


#: The plan's settings of a 1M-step run
SETTINGS = {"n_timesteps": 1_000_000, "eval_freq": 50_000, "n_eval_episodes": 5, "n_final_eval_episodes": 10}
SETTINGS["eval_seed_offset"] = 10_000


def _plan(**suites: list[dict[str, Any]]) -> dict[str, dict[tuple[str, str, int], dict[str, int]]]:
    """The plan that names exactly these runs (with their own budget), suite by suite; the others empty."""
    plan: dict[str, dict[tuple[str, str, int], dict[str, int]]] = {suite: {} for suite in ev.SUITES}
    for suite, runs in suites.items():
        plan[suite] = {(r["label"], r["env_id"], r["seed"]): {**SETTINGS, "n_timesteps": r["n_timesteps"]} for r in runs}
    return plan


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
    planned = _plan(paper8=paper8)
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
    reasons = ("not trained to its budget", "without all its evaluations")
    assert cut["not_counted"] == [
        f"paper8/{r['label']}/{r['env_id']}/seed_{r['seed']} ({why})" for r, why in zip(paper8[:2], reasons, strict=True)
    ]
    assert cut["per_task"][paper8[0]["env_id"]]["algorithms"][paper8[0]["label"]]["n"] == len(seeds[paper8[0]["env_id"]]) - 1
    assert "not counted, left out of every number: paper8/" in "\n".join(ev._markdown(cut))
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
    planned = _plan(paper8=paper8, components=components, barrier=barrier)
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
    assert provenance["machines"] == {
        "Intel Xeon (family 6 model 106, AVX-512), 2 cores": 2,
        "CPU not recorded, Linux-B, 2 cores": 1,
    }
    assert provenance["mixed_groups"] == ["Hopper-v5 seed 10"]
    planned = _plan(paper8=runs)
    markdown = "\n".join(ev._markdown(ev.evaluate({"paper8": runs}, dict.fromkeys(ev.TASKS, 0.0), planned, reps=100)))
    assert "(task, seed) groups from more than one machine (see paper8/machines.txt): Hopper-v5 seed 10" in markdown
    assert "more than one kind of machine: paper8 Hopper-v5 seed 10 (paper8/machines.txt records the check" in markdown
    # one machine throughout
    provenance = ev._provenance({"paper8": [runs[0], runs[2]]})["paper8"]
    assert provenance["mixed_groups"] == [] and provenance["machines"] == {
        "Intel Xeon (family 6 model 106, AVX-512), 2 cores": 2
    }


def test_a_run_counts_only_as_the_plan_names_it_from_the_tags_commit_whole(tmp_path):
    settings = dict(SETTINGS)
    run = _run(tmp_path, "ppo", "Hopper-v5", 10, 1.0, [1.0] * 20)
    assert ev.why_not_counted(run, settings) is None
    assert ev.why_not_counted(run, None) == "not in the plan"
    assert ev.why_not_counted(run, {**settings, "n_final_eval_episodes": 20}) == "other settings than the plan's"
    assert ev.why_not_counted(run, {**settings, "n_timesteps": 300_000}) == "other settings than the plan's"
    for versions in ({"git_commit": "deadbee"}, {"git_dirty": True}, {"git_tags": ["levers-1"]}):
        stray = dict(run, versions={**run["versions"], **versions})
        assert ev.why_not_counted(stray, settings) == "not from the tag", versions
    before = dict(run, started_at=ev.EVAL_COMMIT_TIME - 1.0)  # started before the plan was committed
    assert ev.why_not_counted(before, settings) == "not from the tag"
    assert ev.why_not_counted(dict(run, num_timesteps=999_000), settings) == "not trained to its budget"
    assert ev.why_not_counted(dict(run, final_eval={"mean": 1.0, "n_episodes": 5}), settings) == (
        "a final evaluation of another length"
    )
    # the evaluations: one at (or just after) each 50k below the budget, and the final one
    for steps in (np.arange(1, 20) * 50_000, np.r_[np.arange(1, 19) * 50_000, 1_000_000, 1_000_000]):
        np.savez(Path(run["_dir"]) / "evaluations.npz", timesteps=steps, results=np.ones((len(steps), 5)))
        assert ev.why_not_counted(run, settings) == "without all its evaluations", steps
    steps = np.r_[np.arange(1, 20) * 50_000 + 4, 1_000_004]  # 2 envs of an odd step count: just after each multiple
    np.savez(Path(run["_dir"]) / "evaluations.npz", timesteps=steps, results=np.ones((20, 5)))
    assert ev.why_not_counted(dict(run, num_timesteps=1_000_004), settings) is None


def test_a_seed_the_plan_does_not_name_never_enters_a_number(tmp_path):
    seeds = {env_id: [10, 11, 12, 13, 14] if env_id in ev.CORE_TASKS else [10, 11, 12] for env_id in ev.TASKS}
    paper8 = _suite(tmp_path / "paper8", seeds, {"trpo_replay": 2.0, "trpo_replay-seg1": 1.6, "ppo": 1.0, "trpo": 4 / 3})
    planned = _plan(paper8=paper8)
    # seed 14 of Hopper's PPO replaced by a seed 15 (or seed 0, an earlier evaluation's): not counted, and pending
    for seed in (15, 0):
        swapped = [
            dict(r, seed=seed) if (r["label"], r["env_id"], r["seed"]) == ("ppo", "Hopper-v5", 14) else r for r in paper8
        ]
        result = ev.evaluate({"paper8": swapped}, dict.fromkeys(ev.TASKS, 0.0), planned, reps=50)
        assert not result["complete"] and result["not_counted"] == [f"paper8/ppo/Hopper-v5/seed_{seed} (not in the plan)"]
        assert result["per_task"]["Hopper-v5"]["algorithms"]["ppo"]["seeds"] == [10, 11, 12, 13]


def test_the_normaliser_of_the_aggregate_and_of_claim_5_comes_from_seeds_10_to_12(tmp_path):
    seeds = {env_id: [10, 11, 12, 13, 14] if env_id in ev.CORE_TASKS else [10, 11, 12] for env_id in ev.TASKS}
    paper8 = _suite(tmp_path / "paper8", seeds, {"trpo_replay": 2.0, "trpo_replay-seg1": 1.6, "ppo": 1.0, "trpo": 4 / 3})
    # PPO's seeds 13 and 14 of Hopper far ahead: PPO is the best baseline of the per-task table, TRPO of the aggregate
    for run in paper8:
        if (run["label"], run["env_id"]) == ("ppo", "Hopper-v5") and run["seed"] >= 13:
            run["final_eval"] = {"mean": 10_000.0, "n_episodes": 10}
    result = ev.evaluate({"paper8": paper8}, dict.fromkeys(ev.TASKS, 0.0), _plan(paper8=paper8), reps=50)
    assert result["per_task"]["Hopper-v5"]["best_baseline"] == "ppo"
    assert result["aggregate"]["normalisers"]["Hopper-v5"] == {"baseline": "trpo", "mean": pytest.approx(4 / 3 * 111)}
    assert ev.normaliser(paper8, "Hopper-v5", {"Hopper-v5": 10.0}) == ("trpo", pytest.approx(4 / 3 * 111))
    assert ev.normaliser(paper8, "Hopper-v5", {"Hopper-v5": 1000.0}) is None  # not above the random score
    assert ev.normaliser(paper8, "Hopper-v5", {}) is None


def test_each_suite_keeps_only_the_verdicts_that_read_it_pending(tmp_path):
    seeds = {env_id: [10, 11, 12, 13, 14] if env_id in ev.CORE_TASKS else [10, 11, 12] for env_id in ev.TASKS}
    paper8 = _suite(tmp_path / "paper8", seeds, {"trpo_replay": 2.0, "trpo_replay-seg1": 1.6, "ppo": 1.0, "trpo": 4 / 3})
    core = {env_id: [10, 11, 12] for env_id in ev.CORE_TASKS}
    components = _suite(tmp_path / "components", core, {"trpo_replay": 2.0, "trpo_replay-adamopt": 1.0})
    barrier = _suite(tmp_path / "barrier", {t: [101, 102] for t in ev.CORE_TASKS}, dict.fromkeys(ev.BARRIER_LABELS, 1.0))
    planned = _plan(paper8=paper8, components=components, barrier=barrier)
    adam, seg1 = "5. K-FAC (against Adam) earns its place (trpo_replay-adamopt)", "5. 3 segments (against 1) earns its place"
    seg1 += " (trpo_replay-seg1)"
    binds, beats = "6. the barrier where it binds (recommendation only)", "1. beats PPO with one hyper-parameter set"

    def verdicts(**suites: list[dict[str, Any]]) -> dict[str, str]:
        every = {"paper8": paper8, "components": components, "barrier": barrier, **suites}
        claims = ev.evaluate(every, dict.fromkeys(ev.TASKS, 0.0), planned, reps=50)["claims"]
        return {claim["claim"]: claim["verdict"] for claim in claims}

    every = verdicts()
    assert every[beats] == "confirmed" and every[adam] == every[seg1] == "earns its place" and every[binds] != "pending"
    cut = [dict(run, num_timesteps=100) if i == 0 else run for i, run in enumerate(barrier)]
    assert verdicts(barrier=cut)[binds] == "pending" and verdicts(barrier=cut)[beats] == "confirmed"
    cut = [dict(run, num_timesteps=100) if i == 0 else run for i, run in enumerate(components)]
    with_cut = verdicts(components=cut)
    assert with_cut[adam] == "pending" and with_cut[seg1] == "earns its place" and with_cut[beats] == "confirmed"
    with_cut = verdicts(paper8=paper8[1:])
    assert with_cut[adam] == with_cut[seg1] == with_cut[beats] == "pending" and with_cut[binds] != "pending"


def test_the_claims_refuted(tmp_path):
    seeds = {env_id: [10, 11, 12, 13, 14] if env_id in ev.CORE_TASKS else [10, 11, 12] for env_id in ev.TASKS}
    paper8 = _suite(tmp_path / "paper8", seeds, {"trpo_replay": 1.0, "trpo_replay-seg1": 1.6, "ppo": 2.0, "trpo": 1.5})
    result = ev.evaluate(
        {"paper8": paper8}, {**dict.fromkeys(ev.TASKS, 0.0), "Hopper-v5": 10.0}, _plan(paper8=paper8), reps=200
    )
    verdicts = {claim["claim"]: claim["verdict"] for claim in result["claims"]}
    assert verdicts["1. beats PPO with one hyper-parameter set"] == verdicts["1. beats TRPO with one hyper-parameter set"]
    assert verdicts["1. beats PPO with one hyper-parameter set"] == "refuted"
    assert verdicts["2. replay of 3 policies beats 1 on most tasks"] == "refuted"
    assert verdicts["3. ... with a large gain on HumanoidStandup"] == "refuted"  # ratio 1 / 1.6
    assert {row["outcomes"]["ppo"]["outcome"] for row in result["per_task"].values()} == {"loss"}
    # the random score is subtracted: Hopper's normaliser (PPO's 2 * 111) maps 10 to 0
    scores_of = result["aggregate"]["iqm"]
    assert scores_of["ppo"][0] == pytest.approx(1.0, abs=0.02)
    goals = {goal["goal"]: goal["status"] for goal in result["goals"]}
    assert goals["at least the best baseline (win or tie) on 6 of 8 tasks"] == "not met"


def test_the_barrier_check_and_the_random_scores_are_read_and_checked(tmp_path):
    cell, verdict = ev.barrier_inert()  # the committed check
    assert verdict == "inert at the defaults" and cell.endswith("identical")
    check = tmp_path / "check.txt"
    check.write_text("Hopper-v5 20000 steps seed 101 defaults: aaa\nHopper-v5 20000 steps seed 101 nobarrier: bbb\n")
    assert ev.barrier_inert(check)[1] == "pending"
    assert ev.barrier_inert(tmp_path / "none.txt")[1] == "pending"
    scores = ev.load_random_scores()
    assert sorted(scores) == sorted(ev.TASKS)
    content = json.loads(ev.RANDOM_SCORES.read_text())
    content["scores"]["Hopper-v5"]["n_episodes"] = 10
    (tmp_path / "scores.json").write_text(json.dumps(content))
    with pytest.raises(ValueError, match="100 episodes"):
        ev.load_random_scores(tmp_path / "scores.json")


def test_the_report_uses_the_plans_resamples_and_the_suite_files_runs(tmp_path, monkeypatch):
    import inspect

    assert inspect.signature(ev.evaluate).parameters["reps"].default == ev.REPS == 10_000
    seen = {}
    evaluate = ev.evaluate

    def fake_evaluate(summaries, random_scores, planned, **kwargs):
        seen.update(kwargs, planned=planned)
        return evaluate(summaries, random_scores, {}, reps=20)

    monkeypatch.setattr(ev, "evaluate", fake_evaluate)
    run = _run(tmp_path, "ppo", "Hopper-v5", 10, 1.0, [1.0] * 20)
    written = ev.write_evaluation_report({"paper8": [run]}, tmp_path / "new", failed=["paper8/trpo/Hopper-v5/seed_10"])
    assert all(path.is_file() for path in written)  # (into a folder it makes; before, FileNotFoundError)
    assert "reps" not in seen and seen["failed"] == ["paper8/trpo/Hopper-v5/seed_10"]
    plan = seen["planned"]
    assert len(plan["paper8"]) == 120 and len(plan["components"]) == 36 and len(plan["barrier"]) == 30
    assert plan["barrier"][("trpo_replay-kr01", "Walker2d-v5", 102)]["n_timesteps"] == 300_000
    assert {key[2] for key in plan["paper8"] if key[1] == "Hopper-v5"} == {10, 11, 12, 13, 14}
    json.loads((tmp_path / "new" / "paper8_evaluation.json").read_text())  # valid JSON (no NaN)
