"""
The ``zoo`` and ``train`` subcommands: RL-Zoo (``rl_zoo3``) scripts with TRPOReplay registered.

``zoo SCRIPT [rl_zoo3 options]`` runs the zoo's own script with this package's defaults in front of the options
(so any option given overrides them: the zoo's parser keeps the last value) and ``--save-figures DIR`` for the
plot scripts; ``train`` is ``zoo train`` with ``--algo trpo_replay --seed 0 --device cpu -P`` in front, plus a
``learning_curve.png``. See ``docs/zoo.md``.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import itertools
import os
import re
import sys
import traceback
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from sb3_trpo_replay.cli.base import Subcommand, prog_name
from sb3_trpo_replay.hyperparams import (
    ALGO_NAME,
    ConfigError,
    default_hyperparams_file,
    get_env_hyperparams,
    load_hyperparams_file,
)
from sb3_trpo_replay.retired import retired_message

#: The zoo scripts this command runs, with a one line description
SCRIPTS: dict[str, str] = {
    "train": "train an agent, or tune its hyperparameters with -optimize (rl_zoo3 train)",
    "enjoy": "run a trained agent (rl_zoo3 enjoy)",
    "record_video": "record a video of a trained agent (python -m rl_zoo3.record_video)",
    "plot_train": "plot training episode returns from the monitor files (rl_zoo3 plot_train)",
    "all_plots": "plot and tabulate evaluation results of several runs (rl_zoo3 all_plots)",
    "plot_from_file": "plot results saved by all_plots -o (rl_zoo3 plot_from_file)",
}
#: Scripts that make figures (take ``--save-figures DIR``)
PLOT_SCRIPTS = ("plot_train", "all_plots", "plot_from_file")
#: The option that names the algorithm, by script (added with ``trpo_replay`` in front of the options)
ALGO_OPTIONS = {script: "--algos" if script == "all_plots" else "--algo" for script in SCRIPTS if script != "plot_from_file"}
#: Defaults that ``train`` puts in front of ``zoo train``'s options (``-P`` is added unless ``--no-progress-bar``)
TRAIN_DEFAULTS = ("--algo", ALGO_NAME, "--seed", "0", "--device", "cpu")
#: SQLite file of the default Optuna storage, under ``LOG_FOLDER``
STUDY_DB = Path(ALGO_NAME) / "optuna.db"


class _QuietParser(argparse.ArgumentParser):
    """A parser that raises instead of printing and exiting: the zoo reports bad options itself."""

    def error(self, message: str) -> Any:  # type: ignore[override]
        raise argparse.ArgumentError(None, message)


def _parse_train_options(argv: Sequence[str]) -> argparse.Namespace | None:
    """
    The options of ``rl_zoo3 train`` in ``argv`` that the defaults depend on, by the zoo's names and defaults (a subset
    of its option strings, so that abbreviations resolve as in its parser); None if they do not parse (the zoo says why).
    """
    parser = _QuietParser(add_help=False)
    parser.add_argument("-h", "--help", action="store_true")
    parser.add_argument("--algo", default="ppo")
    parser.add_argument("--env", default="CartPole-v1")
    parser.add_argument("-f", "--log-folder", default="logs")
    parser.add_argument("-conf", "--conf-file", default=None)
    parser.add_argument("-optimize", "--optimize-hyperparameters", action="store_true")
    parser.add_argument("--storage", default=None)
    parser.add_argument("--study-name", default=None)
    parser.add_argument("--trial-id", default=None)
    parser.add_argument("--gym-packages", nargs="+", default=[])
    parser.add_argument("-n", "--n-timesteps", type=int, default=None)
    parser.add_argument("-params", "--hyperparams", nargs="+", default=[])
    try:
        known, _ = parser.parse_known_args(list(argv))
    except argparse.ArgumentError:
        return None
    return known


def default_storage(log_folder: str | os.PathLike[str]) -> str:
    """The default Optuna storage, ``sqlite:///<absolute LOG_FOLDER>/trpo_replay/optuna.db``."""
    return "sqlite:///" + str((Path(log_folder) / STUDY_DB).resolve())


def default_study_name(env_id: str) -> str:
    """The default study name, ``trpo_replay-ENV``."""
    from huggingface_sb3 import EnvironmentName

    return f"{ALGO_NAME}-{EnvironmentName(env_id)}"


def zoo_argv(script: str, argv: Sequence[str]) -> list[str]:
    """The options handed to the zoo's ``script``: this package's defaults in front of ``argv`` (which overrides them)."""
    argv = list(argv)
    if script in ALGO_OPTIONS:
        argv = [ALGO_OPTIONS[script], ALGO_NAME, *argv]
    if script != "train":
        return argv
    known = _parse_train_options(argv)
    if known is None or known.help or known.algo != ALGO_NAME:
        return argv
    defaults: list[str] = []
    if known.conf_file is None:
        defaults += ["--conf-file", str(default_hyperparams_file())]
    if known.optimize_hyperparameters or known.trial_id is not None:
        if known.storage is None:
            defaults += ["--storage", default_storage(known.log_folder)]
        if known.study_name is None:
            defaults += ["--study-name", default_study_name(known.env)]
    return [*defaults, *argv]


def train_argv(argv: Sequence[str]) -> list[str]:
    """The ``zoo train`` options of ``train``: :data:`TRAIN_DEFAULTS` and ``-P`` (unless ``--no-progress-bar``) first."""
    rest = [arg for arg in argv if arg != "--no-progress-bar"]
    return [*TRAIN_DEFAULTS, *(["-P"] if len(rest) == len(argv) else []), *rest]


def check_env_id(env_id: str) -> None:
    """Check that Gymnasium knows ``env_id`` (importing ``module`` first for ``module:EnvId``), else a ConfigError."""
    import gymnasium as gym

    from sb3_trpo_replay.minatar import register_minatar_envs

    register_minatar_envs()  # (when the minatar extra is installed: `MinAtar/<Game>-v1`)
    module, _, name = env_id.rpartition(":")
    if module:
        try:
            importlib.import_module(module)
        except ImportError as e:
            raise ConfigError(f"could not import {module!r} to register {env_id!r}: {e}") from e
    try:
        gym.spec(name)
    except gym.error.Error as e:
        raise ConfigError(f"unknown Gymnasium environment {env_id!r}: {e}") from e


def _check_train(argv: Sequence[str]) -> None:
    """
    For ``--algo trpo_replay``, raise a ConfigError for the mistakes that the zoo would only report with a
    traceback: a missing hyperparameter file, no entry for the environment, an environment Gymnasium does not know.
    """
    known = _parse_train_options(argv)
    if known is None or known.help or known.algo != ALGO_NAME:
        return
    if known.n_timesteps is not None and known.n_timesteps < 1:
        raise ConfigError(f"-n/--n-timesteps must be at least 1, got {known.n_timesteps} (leave it out for the entry's)")
    for item in known.hyperparams:
        _check_hyperparameter_option(*item.partition(":")[::2])
    for module in known.gym_packages:
        try:
            importlib.import_module(module)
        except ImportError as error:
            raise ConfigError(f"could not import gym package {module!r}: {error}") from error
    if (conf_file := known.conf_file) is not None and conf_file.endswith((".yml", ".yaml")):
        entries = load_hyperparams_file(conf_file)
        if known.env not in entries and "default" not in entries and "atari" not in entries:
            get_env_hyperparams(entries, known.env, conf_file)
    import rl_zoo3.import_envs  # noqa: F401  (registers the zoo's extra environments, as its train does)

    check_env_id(known.env)
    if known.storage is not None and known.storage.startswith("sqlite:///"):
        # SQLite creates the file, not its folder
        Path(known.storage[len("sqlite:///") :]).parent.mkdir(parents=True, exist_ok=True)


def _check_hyperparameter_option(key: str, value: str) -> None:
    """One ``-params KEY:VALUE``: a TRPOReplay argument or a zoo key, with a value the zoo can evaluate."""
    import rl_zoo3.utils

    from sb3_trpo_replay.benchmark.suites import entry_keys
    from sb3_trpo_replay.retired import RETIRED_OPTIONS

    if key in RETIRED_OPTIONS:
        raise ConfigError(retired_message(f"-params {key}"))
    if key not in entry_keys():
        raise ConfigError(f"-params {key}: unknown hyper-parameter (neither a TRPOReplay argument nor an RL-Zoo key)")
    try:
        eval(value, dict(vars(rl_zoo3.utils)))  # as the zoo reads it (rl_zoo3.utils.StoreDict), to fail in one line
    except Exception as error:
        raise ConfigError(f"-params {key}:{value}: not a Python value ({type(error).__name__}: {error})") from None


def _entry_point(script: str) -> Callable[[], Any]:
    """The zoo's function that runs one of :data:`SCRIPTS` (imported here: the zoo is only needed to run it)."""
    if script == "record_video":
        import runpy

        # A script without a function: run it as `python -m rl_zoo3.record_video` would
        return lambda: runpy.run_module("rl_zoo3.record_video", run_name="__main__")
    module = "rl_zoo3.plots" if script in PLOT_SCRIPTS else f"rl_zoo3.{script}"
    return getattr(importlib.import_module(module), script)  # type: ignore[no-any-return]


def _zoo_file() -> str:
    import rl_zoo3

    return str(rl_zoo3.__file__)


def _pop_save_figures(argv: list[str]) -> tuple[list[str], Path | None]:
    """``argv`` without ``--save-figures DIR`` / ``--save-figures=DIR``, and ``DIR`` (None if absent)."""
    out: list[str] = []
    folder: Path | None = None
    items = iter(argv)
    for arg in items:
        if arg == "--save-figures":
            if (value := next(items, None)) is None:
                raise ConfigError("--save-figures needs a folder")
            folder = Path(value)
        elif arg.startswith("--save-figures="):
            folder = Path(arg.split("=", 1)[1])
        else:
            out.append(arg)
    return out, folder


def _check_vec_env(argv: list[str]) -> None:
    """``--vec-env shm`` (SharedMemoryVecEnv, retired) fails with where to find it, not with the zoo's usage line."""
    values = [b for a, b in itertools.pairwise(argv) if a == "--vec-env"]
    values += [arg.split("=", 1)[1] for arg in argv if arg.startswith("--vec-env=")]
    if "shm" in values:
        raise ConfigError("--vec-env shm: " + retired_message("SharedMemoryVecEnv"))


def _save_open_figures(folder: Path) -> list[Path]:
    """Write every open matplotlib figure to ``folder`` as ``<figure label>.png``, close it; return the files."""
    from matplotlib import pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for number in plt.get_fignums():
        figure = plt.figure(number)
        name = re.sub(r"[^A-Za-z0-9._-]+", "_", str(figure.get_label()) or f"figure_{number}").strip("_")
        path = folder / f"{name or f'figure_{number}'}.png"
        figure.savefig(path)
        written.append(path)
        plt.close(figure)
    return written


def run_zoo_script(script: str, argv: Sequence[str], prog: str | None = None) -> int:
    """
    Register TRPOReplay in rl_zoo3 and run the zoo's ``script`` with ``argv`` (after :func:`zoo_argv`) and ``prog``
    in its messages; return the exit status (the zoo's argparse one for ``--help`` or bad options).
    """
    if script not in SCRIPTS:
        raise ConfigError(f"unknown zoo script {script!r}; choose one of {', '.join(SCRIPTS)}")
    from sb3_trpo_replay.zoo import register

    try:
        register()
    except ImportError as error:
        raise ConfigError(str(error)) from error

    argv = zoo_argv(script, argv)
    figures_folder = None
    if script in PLOT_SCRIPTS:
        argv, figures_folder = _pop_save_figures(argv)
        if figures_folder is not None:
            import matplotlib

            # No window: figures are saved below
            matplotlib.use("Agg")
    if script == "train":
        _check_vec_env(argv)
        _check_train(argv)

    entry_point = _entry_point(script)
    saved_argv = sys.argv
    sys.argv = [prog or f"{prog_name()} zoo {script}", *argv]
    try:
        entry_point()
    except SystemExit as exit_:
        code = exit_.code
        return code if isinstance(code, int) else (0 if code is None else 1)
    except AssertionError as error:  # how the zoo checks its options (`The logs/trpo_replay folder was not found`)
        raise ConfigError(f"{error} (rl_zoo3 {script})") from error
    except ValueError as error:  # ... or raised by the script itself (`No model found for trpo_replay on ...`)
        if not traceback.extract_tb(error.__traceback__)[-1].filename.startswith(os.path.dirname(_zoo_file())):
            raise
        raise ConfigError(f"{error} (rl_zoo3 {script})") from error
    finally:
        sys.argv = saved_argv
    if figures_folder is not None:
        for path in _save_open_figures(figures_folder):
            print(f"Saved {path}")
    return 0


#: The help text of ``zoo`` (``prog``: ``python -m sb3_trpo_replay zoo``)
ZOO_USAGE = """\
usage: {prog} SCRIPT [rl_zoo3 options]

Run an RL-Zoo (rl_zoo3) script with TRPOReplay registered as --algo trpo_replay.

scripts:
{scripts}

`{prog} SCRIPT --help` lists the script's options (the zoo's). Defaults added in front of them:
  --algo trpo_replay; for train with trpo_replay: --conf-file hyperparams/trpo_replay.yml, and with
  -optimize: --storage sqlite:///LOG_FOLDER/trpo_replay/optuna.db --study-name trpo_replay-ENV.
  Plot scripts also take --save-figures DIR (write PNG files instead of showing the figures).
See docs/zoo.md."""


def add_zoo_arguments(parser: argparse.ArgumentParser) -> None:
    """``zoo`` takes the script's name; everything after it is passed to the zoo (which answers ``SCRIPT --help``)."""
    parser.add_argument("script", nargs="?", help=f"one of {', '.join(SCRIPTS)}")


def run_zoo(args: argparse.Namespace) -> int:
    """The ``zoo`` command (``args.extra_args``: the zoo options)."""
    extra_args: list[str] = list(getattr(args, "extra_args", []))
    prog = f"{prog_name()} zoo"
    if args.script is None or args.script in ("help", "-h", "--help"):
        wants_help = args.script is not None or any(arg in ("-h", "--help") for arg in extra_args)
        scripts = "\n".join(f"  {name:<15} {help_}" for name, help_ in SCRIPTS.items())
        print(ZOO_USAGE.format(prog=prog, scripts=scripts), file=sys.stdout if wants_help else sys.stderr)
        return 0 if wants_help else 2
    return run_zoo_script(args.script, extra_args, prog=f"{prog} {args.script}")


ZOO = Subcommand(
    name="zoo",
    help="run an RL-Zoo script (train, enjoy, record_video, plot_train, all_plots, ...) with trpo_replay registered",
    add_arguments=add_zoo_arguments,
    run=run_zoo,
    pass_unknown_args=True,
)


@contextlib.contextmanager
def _recorded_run_dirs() -> Iterator[list[Path]]:
    """
    The run folders of the zoo's ``ExperimentManager``s made in the block (``train``'s, in this process: not the
    newest folder of the log folder, which a concurrent ``train`` may have made), by shadowing the class that
    ``rl_zoo3.train`` builds.
    """
    made: list[Path] = []
    try:
        import rl_zoo3.train as zoo_train
    except ImportError:  # (run_zoo_script says what to install)
        yield made
        return
    base = zoo_train.ExperimentManager

    class Recording(base):  # type: ignore[misc, valid-type]
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            super().__init__(*args, **kwargs)
            made.append(Path(self.save_path))

    zoo_train.ExperimentManager = Recording  # type: ignore[misc]
    try:
        yield made
    finally:
        zoo_train.ExperimentManager = base  # type: ignore[misc]


#: The help text of ``train``
TRAIN_USAGE = """\
usage: {prog} train [--no-progress-bar] [rl_zoo3 train options]

Train with RL-Zoo's train script, then write learning_curve.png in the run folder:
  {prog} zoo train {defaults} -P [options]
The defaults can be overridden; --no-progress-bar drops -P.

Common options (all of rl_zoo3 train's are accepted):
  --env ENV_ID            task (an entry of hyperparams/trpo_replay.yml, e.g. Walker2d-v5)
  -n N                    training steps (default: the entry's n_timesteps)
  --seed S                seed (default 0)
  -f LOG_FOLDER           log folder (default logs)
  --hyperparams K:V ...   override entries of the hyper-parameter file
  -conf FILE              another hyper-parameter file (default hyperparams/trpo_replay.yml)
  --vec-env subproc       training envs in subprocesses (with n_envs > 1): SB3's SubprocVecEnv
  --save-freq N           checkpoints every N steps (resume them with `resume`)

`{prog} zoo train --help` lists every option (RL-Zoo's own list). See docs/zoo.md."""


def run_train(args: argparse.Namespace) -> int:
    """The ``train`` command: ``zoo train`` with :data:`TRAIN_DEFAULTS` (and ``-P``), then the learning curve."""
    argv = train_argv(getattr(args, "extra_args", []))
    if any(arg in ("-h", "--help") for arg in argv):
        # Our own help, without RL-Zoo's option list: that one needs rl_zoo3 and torch (`zoo train --help`)
        print(TRAIN_USAGE.format(prog=prog_name(), defaults=" ".join(TRAIN_DEFAULTS)))
        return 0
    with _recorded_run_dirs() as run_dirs:
        status = run_zoo_script("train", argv, prog=f"{prog_name()} train")
    if status != 0:
        return status
    run_dir = run_dirs[0] if len(run_dirs) == 1 else None  # (none: --help; -optimize makes no training run)
    if run_dir is not None and any(run_dir.glob("*monitor.csv")):
        from sb3_trpo_replay.plotting import plot_learning_curve

        known = _parse_train_options(argv)
        assert known is not None
        curve = plot_learning_curve(run_dir, run_dir / "learning_curve.png", title=f"{known.algo} on {known.env}")
        print(f"Learning curve: {curve}")
    return status


TRAIN = Subcommand(
    name="train",
    help="train TRPOReplay: `zoo train --algo trpo_replay --seed 0 --device cpu -P` plus a learning-curve PNG",
    add_arguments=lambda parser: None,  # rl_zoo3 train's options and --no-progress-bar, passed on unparsed
    run=run_train,
    pass_unknown_args=True,
)
