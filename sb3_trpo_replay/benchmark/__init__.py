"""
The benchmark suites of sb3-trpo-replay: TRPOReplay against Stable-Baselines3 / sb3-contrib baselines built by
RL-Zoo with its tuned hyper-parameters, under one evaluation protocol (``docs/benchmarks/README.md``). Its command
line is :mod:`sb3_trpo_replay.cli.benchmark`; this package imports nothing of the command line.
"""

import importlib
from typing import TYPE_CHECKING, Any

#: public name -> module that defines it (loaded on first use, PEP 562: ``benchmark --help`` imports no torch)
_EXPORTS = {
    "load_results": "sb3_trpo_replay.benchmark.report",
    "write_reports": "sb3_trpo_replay.benchmark.report",
    "execute_run": "sb3_trpo_replay.benchmark.runner",
    "RunSpec": "sb3_trpo_replay.benchmark.suites",
    "Suite": "sb3_trpo_replay.benchmark.suites",
    "load_suite": "sb3_trpo_replay.benchmark.suites",
    "make_custom_suite": "sb3_trpo_replay.benchmark.suites",
    "plan_sweep": "sb3_trpo_replay.benchmark.sweep",
    "run_sweep": "sb3_trpo_replay.benchmark.sweep",
}

if TYPE_CHECKING:
    from sb3_trpo_replay.benchmark.report import load_results, write_reports
    from sb3_trpo_replay.benchmark.runner import execute_run
    from sb3_trpo_replay.benchmark.suites import RunSpec, Suite, load_suite, make_custom_suite
    from sb3_trpo_replay.benchmark.sweep import plan_sweep, run_sweep


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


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
