"""
``python -m sb3_trpo_replay benchmark run|report|list|speed``: the command line of the benchmark suites
(:mod:`sb3_trpo_replay.benchmark`, ``docs/benchmarks/README.md``).
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path
from typing import Any

from sb3_trpo_replay.cli.base import Subcommand
from sb3_trpo_replay.hyperparams import ConfigError, as_int
from sb3_trpo_replay.retired import RETIRED_TAG

#: Default results folder (ignored by git, as all of ``logs/``)
DEFAULT_RESULTS_DIR = Path("logs") / "benchmark"
#: Default output folder of ``report`` and ``speed``
DEFAULT_REPORT_DIR = Path("docs") / "benchmarks"
#: Tasks of ``speed``
DEFAULT_SPEED_ENVS = ("Hopper-v5", "Walker2d-v5", "HalfCheetah-v5")


def _budget(text: str) -> int:
    """``1e6`` or ``1000000`` as an int (for ``--n-timesteps``)."""
    try:
        return as_int("the value", text)
    except ConfigError as e:
        raise argparse.ArgumentTypeError(str(e)) from e


def _output_folder(path: Path, option: str) -> Path:
    """``path`` as a folder to write into (made if missing), else a ConfigError naming ``option``."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ConfigError(f"{option} {path}: cannot be a folder to write into ({error.strerror or error})") from None
    return path


def _add_common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--results", type=Path, default=DEFAULT_RESULTS_DIR, help=f"results folder ({DEFAULT_RESULTS_DIR})")
    parser.add_argument("--suites-file", type=Path, help="suite file (default: hyperparams/benchmark_suites.yml)")


def add_benchmark_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``benchmark``: its own sub-commands and theirs."""
    actions = parser.add_subparsers(dest="benchmark_command", metavar="ACTION")

    run = actions.add_parser(
        "run",
        help="run a suite (or runs named on the command line); finished runs are skipped",
        description="Run a benchmark suite. Runs found finished in the results folder (summary.json) are skipped; "
        "other run folders are emptied and their runs start again.",
    )
    _add_common(run)
    run.add_argument("--suite", nargs="+", metavar="S", help="suites of the suite file (`benchmark list`); several: one sweep")
    run.add_argument("-j", "--jobs", type=int, help="concurrent runs (default: 1)")
    run.add_argument("--backend", help=argparse.SUPPRESS)  # retired (Ray): a clear error instead of argparse's
    run.add_argument("--shard", metavar="K/N", help="only runs K, K+N, K+2N, ... of the suite (0-based)")
    run.add_argument("--algo", nargs="+", metavar="ALGO", help="ALGO or ALGO-VARIANT labels")
    run.add_argument("--env", nargs="+", metavar="ENV", help="Gymnasium task ids")
    run.add_argument("--seeds", nargs="+", type=int, metavar="SEED", help="training seeds")
    run.add_argument("-n", "--n-timesteps", type=_budget, help="budget of runs named on the command line (1e6 accepted)")
    run.add_argument("--name", default="custom", help="results sub-folder of runs named on the command line (custom)")
    run.add_argument("--eval-freq", type=_budget, help="evaluation period (runs named on the command line)")
    run.add_argument("--n-eval-episodes", type=int, help="episodes per periodic evaluation (idem)")
    run.add_argument("--n-final-eval-episodes", type=int, help="episodes of the final evaluation (idem)")
    reuse = "train a run that is the same computation as a finished run too (default: copy it, with reused_from)"
    run.add_argument("--no-reuse", action="store_true", help=reuse)
    run.add_argument("--dry-run", action="store_true", help="only show the runs and their status")
    run.add_argument("--progress-interval", type=float, default=60.0, help="seconds between status lines (60)")
    run.set_defaults(_benchmark=_run)

    report = actions.add_parser("report", help="write the tables and plots of the results (Markdown, JSON, PNG)")
    _add_common(report)
    report.add_argument("--out", type=Path, default=DEFAULT_REPORT_DIR, help=f"output folder ({DEFAULT_REPORT_DIR})")
    report.add_argument("--suite", nargs="+", help="only these suites (default: all in the results)")
    report.add_argument("--bootstrap-reps", type=int, default=2000, help="bootstrap samples of the aggregate CIs (2000)")
    report.set_defaults(_benchmark=_report)

    listing = actions.add_parser("list", help="list the suites and their progress in the results folder")
    _add_common(listing)
    listing.set_defaults(_benchmark=_list)

    compress = actions.add_parser(
        "compress",
        help="store the logs of finished runs as .gz (progress.csv, monitor.csv, the Monitor files)",
        description="Compress the logs of every finished run (with summary.json) under a folder; the reports read "
        "the .gz files as they read the plain ones. Runs still going, failed or half-written are left alone.",
    )
    compress.add_argument("--results", type=Path, required=True, help="a results folder, or one suite's or run's folder")
    compress.set_defaults(_benchmark=_compress)

    speed = actions.add_parser(
        "speed",
        help="training steps/s of trpo_replay, trpo and ppo, measured side by side on one core",
        description="Train every case for a short budget in a fresh process pinned to one core (two for "
        "-subproc), interleaved, and write OUT/speed.md and OUT/speed.json: medians and same-repetition ratios.",
    )
    speed.add_argument("--env", nargs="+", default=list(DEFAULT_SPEED_ENVS), metavar="ENV", help="tasks (the core three)")
    speed.add_argument("--cases", nargs="+", metavar="CASE", help="cases to measure (default: all; see the report)")
    speed.add_argument("-n", "--n-timesteps", type=_budget, default=50_000, help="steps per measurement (50000)")
    speed.add_argument("--repeats", type=int, default=3, help="repetitions of every case (3)")
    speed.add_argument("--seed", type=int, default=0, help="seed of the first repetition (then +1 each)")
    speed.add_argument("--out", type=Path, default=DEFAULT_REPORT_DIR, help=f"output folder ({DEFAULT_REPORT_DIR})")
    speed.set_defaults(_benchmark=_speed)


def _load_suite(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    from sb3_trpo_replay.benchmark.suites import Suite, default_suites_file, load_suite, load_suites_file, make_custom_suite

    evaluation = ("eval_freq", "n_eval_episodes", "n_final_eval_episodes")
    custom_settings = {key: getattr(args, key) for key in evaluation if getattr(args, key) is not None}
    if args.suite is None:
        if not args.algo or not args.env or args.n_timesteps is None:
            raise ConfigError("give --suite NAME, or --algo, --env and --n-timesteps (and --seeds, default 0)")
        suites_file = args.suites_file or default_suites_file()
        if Path(suites_file).is_file() and args.name in load_suites_file(suites_file)["suites"]:
            raise ConfigError(f"--name {args.name}: a suite of the suite file has that name (its folder); choose another")
        with contextlib.suppress(ImportError):  # (the tasks the zoo registers, as the runner builds them)
            import rl_zoo3.import_envs  # noqa: F401

        from sb3_trpo_replay.cli.zoo import check_env_id

        for env_id in args.env:
            check_env_id(env_id)
        return make_custom_suite(
            args.name, args.algo, args.env, args.seeds or [0], args.n_timesteps, custom_settings, path=args.suites_file
        )
    if args.n_timesteps is not None or custom_settings:
        raise ConfigError("--n-timesteps and the evaluation options are set by the suite; use them without --suite")
    names = list(dict.fromkeys(args.suite))
    suites = [load_suite(name, args.suites_file) for name in names]
    wanted = {"label": args.algo, "env_id": args.env, "seed": args.seeds}  # None: any
    runs = [run for suite in suites for run in suite.runs if all(v is None or getattr(run, k) in v for k, v in wanted.items())]
    if not runs:
        every = [run for suite in suites for run in suite.runs]
        has = {key: ", ".join(map(str, dict.fromkeys(getattr(run, key) for run in every))) for key in wanted}
        raise ConfigError(
            f"no run of suite(s) {', '.join(names)} matches --algo/--env/--seeds (algorithms: {has['label']}; "
            f"tasks: {has['env_id']}; seeds: {has['seed']})"
        )
    if len(suites) == 1:
        suites[0].runs = runs
        return suites[0]
    # One sweep over several suites: seed by seed (all of seed 0 first), so that a partial sweep covers them all
    runs.sort(key=lambda run: run.seed)
    return Suite(name="+".join(names), runs=runs, description=", ".join(suite.description for suite in suites), combined=True)


def _run(args: argparse.Namespace) -> int:
    from sb3_trpo_replay.benchmark.sweep import plan_runs, run_sweep

    if args.backend is not None:
        raise ConfigError("--backend: the Ray backend was retired after 0.2.0 (git checkout ray-1); use --shard K/N")
    if not args.progress_interval > 0:
        raise ConfigError(f"--progress-interval must be a positive number of seconds, got {args.progress_interval}")
    suite = _load_suite(args)
    if args.results.exists() and not args.results.is_dir():
        raise ConfigError(f"--results {args.results}: not a folder")
    where = args.results if suite.combined else args.results / suite.name
    statuses = plan_runs(suite, args.results, not args.no_reuse, args.shard)
    if args.dry_run:
        for status in statuses:  # only runs not done are reusable or twins
            flag = " (stale: other configuration)" if status.stale else ""
            if status.reusable is not None:
                flag = f" (reusable: the same computation as {status.reusable})"
            elif status.twin_of is not None:
                flag = f" (the same computation as {status.twin_of}: copied after it)"
            if status.state != "done" and _retired_errors([status.spec]):
                flag += f" (uses a retired option: needs `git checkout {RETIRED_TAG}`)"
            print(f"{status.state:10s} {status.spec.run_id} ({status.spec.n_timesteps} steps){flag}")
        todo = sum(status.state != "done" for status in statuses)
        copies = sum(status.reusable is not None or status.twin_of is not None for status in statuses)
        print(f"{len(statuses)} runs, {len(statuses) - todo} done, {copies} to copy, {todo - copies} to run, in {where}")
        return 0
    if errors := _retired_errors([status.spec for status in statuses if status.state != "done"]):
        raise ConfigError(f"{len(errors)} algorithm(s) of the runs to make use retired options:\n  " + "\n  ".join(errors))
    _output_folder(args.results, "--results")
    progress = run_sweep(
        suite,
        args.results,
        jobs=args.jobs,
        shard=args.shard,
        progress_interval=args.progress_interval,
        reuse=not args.no_reuse,
    )
    reused = f", {progress.reused} reused" if progress.reused else ""
    busy = f", {progress.busy} left to another sweep" if progress.busy else ""
    print(
        f"{suite.name}: {progress.done} run(s) done{reused}, {progress.failed} failed, {progress.skipped} done before"
        f"{busy}; results in {where}"
    )
    if progress.failures:
        print("Failed runs (FAILED.json has the traceback, log.txt the output):", file=sys.stderr)
        print("\n".join(f"  {args.results / run_id}" for run_id in progress.failures), file=sys.stderr)
    return 1 if progress.failures else 0


def _retired_errors(runs: list[Any]) -> list[str]:
    """The error of each algorithm of ``runs`` that uses an option retired in 0.2.0 (not at its neutral value)."""
    from sb3_trpo_replay.benchmark.suites import check_retired

    errors: dict[str, str] = {}
    for run in runs:
        try:
            check_retired(run)
        except ConfigError as error:
            errors.setdefault(run.label, str(error))
    return list(errors.values())


def _report(args: argparse.Namespace) -> int:
    from sb3_trpo_replay.benchmark.report import write_reports

    if args.bootstrap_reps < 1:
        raise ConfigError(f"--bootstrap-reps must be at least 1, got {args.bootstrap_reps}")
    _output_folder(args.out, "--out")
    written = write_reports(
        args.results, args.out, suites=args.suite, suites_file=args.suites_file, bootstrap_reps=args.bootstrap_reps
    )
    if not written:
        raise ConfigError(f"no finished run under {args.results}")
    print("\n".join(f"wrote {path}" for path in written))
    return 0


def _list(args: argparse.Namespace) -> int:
    from sb3_trpo_replay.benchmark.suites import load_suite, load_suites_file
    from sb3_trpo_replay.benchmark.sweep import plan_sweep

    for name in load_suites_file(args.suites_file)["suites"]:
        suite = load_suite(name, args.suites_file)
        states = [status.state for status in plan_sweep(suite, args.results)]
        counts = ", ".join(
            f"{states.count(state)} {state}" for state in ("done", "running", "failed", "incomplete") if state in states
        )
        print(f"{name}: {len(states)} runs of {suite.n_timesteps} steps ({counts or 'none started'}) - {suite.description}")
        print(f"    algorithms: {', '.join(suite.labels)}; tasks: {', '.join(dict.fromkeys(r.env_id for r in suite.runs))}")
    return 0


def _compress(args: argparse.Namespace) -> int:
    from sb3_trpo_replay.benchmark.logs import compress_run
    from sb3_trpo_replay.benchmark.runner import SUMMARY_FILE
    from sb3_trpo_replay.benchmark.sweep import running_elsewhere

    if not args.results.is_dir():
        raise ConfigError(f"results folder not found: {args.results}" + (" (a file)" if args.results.exists() else ""))
    summaries = sorted(args.results.rglob(SUMMARY_FILE))
    n_files = 0
    for summary in summaries:
        if running_elsewhere(summary.parent) is not None:  # (a marker whose process is gone is no run)
            continue
        n_files += len(compress_run(summary.parent))
    print(f"compressed {n_files} log file(s) of {len(summaries)} finished run(s) under {args.results}")
    return 0


def _speed(args: argparse.Namespace) -> int:
    from sb3_trpo_replay.benchmark.speed import DEFAULT_CASES, run_speed_benchmark

    names = args.cases or list(DEFAULT_CASES)
    if unknown := [name for name in names if name not in DEFAULT_CASES]:
        raise ConfigError(f"unknown speed case(s) {', '.join(unknown)}; known: {', '.join(DEFAULT_CASES)}")
    if args.repeats < 1:
        raise ConfigError(f"--repeats must be at least 1, got {args.repeats}")
    from sb3_trpo_replay.cli.zoo import check_env_id

    for env_id in args.env:
        check_env_id(env_id)
    _output_folder(args.out, "--out")
    command = " ".join(["python -m sb3_trpo_replay", *sys.argv[1:]]) if sys.argv[1:2] == ["benchmark"] else None
    cases = [DEFAULT_CASES[name] for name in dict.fromkeys(names)]
    run_speed_benchmark(args.env, cases, args.n_timesteps, args.repeats, args.out, seed=args.seed, command=command)
    print(f"wrote {args.out / 'speed.md'} and {args.out / 'speed.json'}")
    return 0


def run_benchmark(args: argparse.Namespace) -> int:
    """Run ``benchmark ACTION``; returns the exit status."""
    action = getattr(args, "_benchmark", None)
    if action is None:
        raise ConfigError("choose an action: run, report, list, compress or speed (see --help)")
    return int(action(args))


BENCHMARK = Subcommand(
    name="benchmark",
    help="run benchmark suites (TRPOReplay against RL-Zoo-tuned baselines) and write their reports",
    add_arguments=add_benchmark_arguments,
    run=run_benchmark,
)
