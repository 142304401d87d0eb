"""
The benchmark suite of sb3-trpo-replay: TRPOReplay against Stable-Baselines3 / sb3-contrib baselines built by
RL-Zoo with its tuned hyper-parameters, under one evaluation protocol.

- :mod:`~sb3_trpo_replay.benchmark.suites`: the suites of ``hyperparams/benchmark_suites.yml`` and their runs
- :mod:`~sb3_trpo_replay.benchmark.runner`: one run (build, train, time, evaluate, write its results)
- :mod:`~sb3_trpo_replay.benchmark.sweep`: a suite's runs on local processes or on Ray, skipping finished ones
- :mod:`~sb3_trpo_replay.benchmark.report`: Markdown tables and plots; :mod:`~sb3_trpo_replay.benchmark.stats`
- :mod:`~sb3_trpo_replay.benchmark.cli`: ``python -m sb3_trpo_replay benchmark run|report|list``

See ``docs/benchmarks/README.md``.
"""

from sb3_trpo_replay.benchmark.report import load_results, write_reports
from sb3_trpo_replay.benchmark.runner import execute_run
from sb3_trpo_replay.benchmark.suites import RunSpec, Suite, load_suite, make_custom_suite
from sb3_trpo_replay.benchmark.sweep import plan_sweep, run_sweep

__all__ = [
    "RunSpec",
    "Suite",
    "execute_run",
    "load_results",
    "load_suite",
    "make_custom_suite",
    "plan_sweep",
    "run_sweep",
    "write_reports",
]
