"""
The benchmark suites of sb3-trpo-replay: TRPOReplay against Stable-Baselines3 / sb3-contrib baselines built by
RL-Zoo with its tuned hyper-parameters, under one evaluation protocol (``docs/benchmarks/README.md``). Its command
line is :mod:`sb3_trpo_replay.cli.benchmark`; this package imports nothing of the command line, and nothing at all
when it is imported (``benchmark --help`` imports no torch): use its modules.
"""
