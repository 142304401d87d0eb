"""
Benchmark suites: the grid of (algorithm, task, seed, variant) runs, read from ``hyperparams/benchmark_suites.yml``
(``defaults``, ``variants`` and ``suites``; its header describes the format) or named on the command line.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import yaml

from sb3_trpo_replay.hyperparams import (
    ALGO_NAME,
    DICT_KWARGS,
    ZOO_ENTRY_KEYS,
    ConfigError,
    as_int,
    data_file,
    default_hyperparams_file,
    eval_expression,
    get_env_hyperparams,
    load_hyperparams_file,
    merge_overrides,
)
from sb3_trpo_replay.retired import RETIRED_OPTIONS, RETIRED_POLICY_OPTIONS, drop_retired, retired_message

#: Baselines, built by RL-Zoo (``rl_zoo3.utils.ALGOS``) with its tuned hyper-parameters
ZOO_ALGORITHMS = ("ppo", "trpo", "a2c", "ddpg", "td3", "sac")
#: Every algorithm a suite may name
ALGORITHMS = (ALGO_NAME, *ZOO_ALGORITHMS)
#: Name of the suite file under ``hyperparams/``
SUITES_FILE_NAME = "benchmark_suites.yml"

#: Settings of a suite (and their defaults) besides its grid
DEFAULT_SETTINGS: dict[str, Any] = {
    # Deterministic evaluation on a separate env every `eval_freq` environment steps (all envs together)
    "eval_freq": 50_000,
    "n_eval_episodes": 5,
    # Evaluation after the last training step
    "n_final_eval_episodes": 10,
    # Evaluation envs are seeded with the training seed plus this offset (never a training seed)
    "eval_seed_offset": 10_000,
    # Torch device of every run (the throughput comparison assumes the same for all algorithms)
    "device": "cpu",
    # Verbosity of the algorithms (their output goes to the run's log.txt)
    "verbose": 0,
    # Save the trained agent (model.zip, plus vecnormalize.pkl for VecNormalize baselines)
    "save_model": True,
    # VecEnv class of the training envs, as `train --vec-env`: "dummy" (one process) or "subproc" (SB3's
    # SubprocVecEnv)
    "vec_env": "dummy",
    # A baseline's RL-Zoo entry for a task that the zoo has no entry for (none of its own, nor of an older version):
    # this entry of the same file (`Ant-v4`: the zoo's MuJoCo defaults, its `&mujoco-defaults` anchor) instead of
    # the untuned `default` one (None: `default`)
    "zoo_fallback_entry": None,
}
#: Values of the ``vec_env`` setting
VEC_ENVS = ("dummy", "subproc")
#: Integer settings, with their minimum
INT_SETTINGS = {"eval_freq": 1, "n_eval_episodes": 1, "n_final_eval_episodes": 1, "eval_seed_offset": 1, "verbose": 0}
#: Keys of a suite besides the settings
SUITE_KEYS = ("description", "n_timesteps", "seeds", "seeds_by_env", "envs", "algos", "reference")
#: Keys of a mapping entry of ``algos``
ALGO_ENTRY_KEYS = ("algo", "variant", "hyperparams", "envs")
#: An entry of ``algos``, parsed: the algorithm, the variant (``None``: none), its hyper-parameters and the tasks
Entry = tuple[str, str | None, dict[str, Any], list[str]]


def default_suites_file() -> Path:
    """``hyperparams/benchmark_suites.yml``: a clone's own, else the installed package's copy."""
    return data_file(SUITES_FILE_NAME)


def parse_algo_label(label: str) -> tuple[str, str | None]:
    """Split ``ALGO[-VARIANT]`` (``trpo_replay-rs1`` -> ``("trpo_replay", "rs1")``, ``ppo`` -> ``("ppo", None)``)."""
    algo, sep, variant = label.partition("-")
    if algo not in ALGORITHMS:
        raise ConfigError(f"unknown algorithm {algo!r} in {label!r}; known: {', '.join(ALGORITHMS)}")
    if sep and not variant:
        raise ConfigError(f"empty variant name in {label!r}")
    return algo, (variant or None)


@dataclass
class RunSpec:
    """
    One training run of a sweep; plain data (JSON), so that it can be sent to a worker process. The
    settings after ``hyperparams_file`` are those of :data:`DEFAULT_SETTINGS`.

    :param overrides: the variant's hyper-parameters (applied over the algorithm's entry)
    :param hyperparams: ``trpo_replay`` only: its entry of ``hyperparams/trpo_replay.yml``, resolved when the sweep
        is planned so that workers do not need the repository (baselines read theirs from ``rl_zoo3``)
    """

    suite: str
    algo: str
    variant: str | None
    env_id: str
    seed: int
    n_timesteps: int
    overrides: dict[str, Any] = field(default_factory=dict)
    hyperparams: dict[str, Any] | None = None
    hyperparams_file: str | None = None
    eval_freq: int = DEFAULT_SETTINGS["eval_freq"]
    n_eval_episodes: int = DEFAULT_SETTINGS["n_eval_episodes"]
    n_final_eval_episodes: int = DEFAULT_SETTINGS["n_final_eval_episodes"]
    eval_seed_offset: int = DEFAULT_SETTINGS["eval_seed_offset"]
    device: str = DEFAULT_SETTINGS["device"]
    verbose: int = DEFAULT_SETTINGS["verbose"]
    save_model: bool = DEFAULT_SETTINGS["save_model"]
    vec_env: str = DEFAULT_SETTINGS["vec_env"]
    zoo_fallback_entry: str | None = DEFAULT_SETTINGS["zoo_fallback_entry"]

    @property
    def label(self) -> str:
        """``ALGO`` or ``ALGO-VARIANT``: the name of the algorithm in folders, tables and plots."""
        return self.algo if self.variant is None else f"{self.algo}-{self.variant}"

    @property
    def eval_seed(self) -> int:
        return self.seed + self.eval_seed_offset

    @property
    def run_id(self) -> str:
        """``SUITE/ALGO[-VARIANT]/ENV/seed_S``, the run's folder relative to the results folder."""
        from huggingface_sb3 import EnvironmentName  # RL-Zoo's file name of a task id (imports SB3: not at the top)

        return f"{self.suite}/{self.label}/{EnvironmentName(self.env_id)}/seed_{self.seed}"

    def run_dir(self, results_dir: str | os.PathLike[str]) -> Path:
        return Path(results_dir) / self.run_id

    def to_dict(self) -> dict[str, Any]:
        return json.loads(json.dumps(asdict(self), default=str))

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RunSpec:
        """The spec of :meth:`to_dict`'s output (unknown keys are ignored)."""
        names = {f.name for f in fields(cls)}
        return cls(**{key: value for key, value in data.items() if key in names})

    def fingerprint(self) -> str:
        """A hash of the spec but ``hyperparams_file`` and ``verbose``: in the summary, it detects another configuration."""
        data = self._identity("hyperparams_file", "verbose")
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]

    def _identity(self, *without: str) -> dict[str, Any]:
        """:meth:`to_dict` without these keys, nor settings at a default that runs made before the setting existed had."""
        data = {key: value for key, value in self.to_dict().items() if key not in without}
        if data["vec_env"] == "dummy":
            del data["vec_env"]
        if data["zoo_fallback_entry"] is None or data["algo"] == ALGO_NAME:  # TRPOReplay's entry is never the zoo's
            del data["zoo_fallback_entry"]
        return data

    def training_key(self) -> str:
        """
        A hash of what determines the run's training and evaluation: the fingerprint's data without the suite and
        the variant's name, a trpo_replay variant's overrides applied to its hyper-parameters (omitted keys at the
        paper's value). Two runs of one key are the same computation (``replay``'s ``trpo_replay-rs3`` is ``core``'s
        ``trpo_replay``), so a finished run can stand for the other (not checked against newer code, like a
        finished run that a sweep skips).
        """
        data = self._identity("suite", "variant", "hyperparams_file", "verbose")
        if data["hyperparams"] is not None:
            merged = _with_paper_values(merge_overrides(data["hyperparams"], data["overrides"]))
            data["hyperparams"], data["overrides"] = json.loads(json.dumps(merged, default=str)), {}
        return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()[:16]


def without_retired(hyperparams: dict[str, Any], where: str) -> dict[str, Any]:
    """
    TRPOReplay hyper-parameters without the options retired in 0.2.0 at their neutral values (a ``policy_kwargs``
    string of the zoo that names one is evaluated first); a retired option at another value raises
    :class:`ConfigError` naming the git tag.
    """
    hyperparams = dict(hyperparams)
    policy_kwargs = hyperparams.get("policy_kwargs")
    if isinstance(policy_kwargs, str) and any(key in policy_kwargs for key in RETIRED_POLICY_OPTIONS):
        hyperparams["policy_kwargs"] = eval_expression("policy_kwargs", policy_kwargs)
    try:
        return drop_retired(hyperparams, where)
    except ValueError as error:
        raise ConfigError(str(error)) from error


def check_retired(run: RunSpec) -> dict[str, Any]:
    """
    A ``trpo_replay`` run's overrides without the options retired in 0.2.0 at their neutral values (the ``paper``
    variant spells some); a retired option at another value, in the overrides or in the task's entry, raises
    :class:`ConfigError` naming the git tag.
    """
    if run.algo != ALGO_NAME:
        return dict(run.overrides)
    where = f"{run.label} ({run.run_id})"
    without_retired(merge_overrides(run.hyperparams or {}, run.overrides), where)
    return without_retired(run.overrides, where)


def _with_paper_values(hyperparams: dict[str, Any]) -> dict[str, Any]:
    """
    TRPOReplay hyper-parameters with the paper's value (``PAPER_KWARGS``) filled in for each key they omit, so
    that a key spelled at the paper's value and an omitted one give one training key. Right as long as every run
    omitting a key ran with the paper's value: ``hyperparams/trpo_replay.yml``'s entries spell out every
    constructor default that differs from it (a test checks this; the policy's std settings only for continuous
    actions, the only ones they act on). Retired options at their neutral values count
    as omitted (they computed what omitting them computes). K-FAC's ``precondition_conv``, which the paper's recipe
    does not name, is filled with ``False``: the default until conv K-FAC became it (after 0.2.0); an image entry
    must spell it since (the MinAtar entries do, and the test checks ``CnnPolicy`` entries), or its runs would
    share a key with conv-off runs.
    """
    from sb3_trpo_replay.trpo_replay import PAPER_KWARGS  # imports torch: not at the top

    try:
        filled = drop_retired(hyperparams, "training key")
    except ValueError:  # a retired lever's run: its own key, with the option as it was spelt
        filled = dict(hyperparams)

    for key, value in PAPER_KWARGS.items():
        if key in DICT_KWARGS:
            current = filled.get(key) or {}
            if isinstance(current, str):
                current = eval_expression(key, current)
            filled[key] = {**value, **current}
        else:
            filled.setdefault(key, value)
    filled["kfac_kwargs"].setdefault("precondition_conv", False)
    return filled


@dataclass
class Suite:
    """
    A named grid of runs, in the order they are started.

    :param reference: the label that the report compares with the others (default: the first ``trpo_replay`` one)
    :param combined: several suites of the suite file run as one sweep (each run keeps its own suite's folder)
    """

    name: str
    runs: list[RunSpec]
    description: str = ""
    reference: str | None = None
    n_timesteps: int | None = None
    combined: bool = False

    @property
    def labels(self) -> list[str]:
        """The suite's algorithm labels, in order of first appearance."""
        return list(dict.fromkeys(run.label for run in self.runs))


def load_suites_file(path: str | os.PathLike[str] | None = None) -> dict[str, Any]:
    """The content of a suite file (default: :func:`default_suites_file`), missing top-level keys empty."""
    path = Path(path) if path is not None else default_suites_file()
    if not path.is_file():
        raise ConfigError(f"suite file not found: {path}")
    try:
        content = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as e:
        raise ConfigError(f"could not parse {path}: {e}") from e
    if not isinstance(content, dict):
        raise ConfigError(f"{path}: expected a mapping with `defaults`, `variants` and `suites`")
    if unknown := sorted(set(content) - {"defaults", "variants", "suites"}):
        raise ConfigError(f"{path}: unknown top-level key(s) {', '.join(unknown)} (expected defaults, variants, suites)")
    for key in ("defaults", "variants", "suites"):
        content[key] = content.get(key) or {}
        if not isinstance(content[key], dict):
            raise ConfigError(f"{path}: `{key}` must be a mapping")
    return content


def _settings(raw: dict[str, Any], where: str) -> dict[str, Any]:
    """The settings (keys of :data:`DEFAULT_SETTINGS`) found in ``raw``, checked and converted."""
    settings: dict[str, Any] = {}
    for key, value in ((key, raw[key]) for key in DEFAULT_SETTINGS if key in raw):
        if key in INT_SETTINGS:
            value = as_int(f"{where}: {key}", value, minimum=INT_SETTINGS[key])
        elif key == "save_model" and not isinstance(value, bool):
            raise ConfigError(f"{where}: save_model must be true or false, got {value!r}")
        elif key == "vec_env" and value == "shm":
            raise ConfigError(f"{where}: " + retired_message("vec_env: shm (SharedMemoryVecEnv)"))
        elif key == "vec_env" and value not in VEC_ENVS:
            raise ConfigError(f"{where}: vec_env must be one of {', '.join(VEC_ENVS)}, got {value!r}")
        elif key == "device":
            value = str(value)
        elif key == "zoo_fallback_entry" and value is not None and not (isinstance(value, str) and value):
            raise ConfigError(f"{where}: zoo_fallback_entry must be an RL-Zoo entry name such as Ant-v4, got {value!r}")
        settings[key] = value
    return settings


def _variant_overrides(
    variants: dict[str, Any], algo: str, variant: str | None, where: str, seen: tuple[str, ...] = ()
) -> dict[str, Any]:
    """
    The hyper-parameters of a variant (``None``: none) of the suite file's ``variants``; ``base: OTHER`` applies them
    over variant ``OTHER``'s (``base: paper``: a change of the paper's recipe, whatever the defaults are).
    """
    if variant is None:
        return {}
    known = variants.get(algo) or {}
    if variant not in known:
        names = ", ".join(sorted(known)) or "(none)"
        raise ConfigError(f"{where}: unknown variant {variant!r} of {algo}; defined in `variants.{algo}`: {names}")
    overrides = known[variant] or {}
    if not isinstance(overrides, dict):
        raise ConfigError(f"{where}: variant {algo}-{variant} must be a mapping of hyper-parameters")
    overrides = dict(overrides)
    base = overrides.pop("base", None)
    if base is None:
        return overrides
    if str(base) in (*seen, variant):
        chain = " -> ".join((*seen, variant, str(base)))
        raise ConfigError(f"{where}: variant {algo}-{variant}: `base` makes a cycle ({chain})")
    return merge_overrides(_variant_overrides(variants, algo, str(base), where, (*seen, variant)), overrides)


def _check_env_ids(env_ids: list[str], where: str) -> list[str]:
    if not env_ids or not all(isinstance(env_id, str) and env_id for env_id in env_ids):
        raise ConfigError(f"{where}: envs must be a non-empty list of Gymnasium ids, got {env_ids!r}")
    return list(env_ids)


def entry_keys() -> set[str]:
    """The keys an entry (or ``-params``) may hold: TRPOReplay's constructor arguments and :data:`ZOO_ENTRY_KEYS`."""
    import inspect

    from sb3_trpo_replay.trpo_replay import TRPOReplay

    arguments = set(inspect.signature(TRPOReplay.__init__).parameters) - {"self", "env", "_init_setup_model"}
    return arguments | set(ZOO_ENTRY_KEYS)


def _check_trpo_replay_keys(hyperparams: dict[str, Any], label: str) -> None:
    """A misspelt hyper-parameter fails when the suite is read, not as a ``TypeError`` inside its runs."""
    # (a retired option is known: published suites keep their variants; running one fails, see check_retired)
    if unknown := sorted(set(hyperparams) - entry_keys() - set(RETIRED_OPTIONS)):
        raise ConfigError(
            f"{label}: unknown hyper-parameter(s) {', '.join(unknown)} (neither TRPOReplay arguments nor RL-Zoo keys)"
        )


def make_runs(
    suite_name: str,
    entries: list[Entry],
    seeds: list[int],
    n_timesteps: int,
    settings: dict[str, Any],
    seeds_by_env: dict[str, list[int]] | None = None,
) -> list[RunSpec]:
    """
    Expand the grid: one run per ``(algo, variant, overrides, envs)`` entry of ``algos``, task and seed (a task's
    seeds are ``seeds_by_env[task]`` where it names the task, else ``seeds``), ordered seed by seed, then task by
    task, then in the order of ``algos``: every algorithm of a (task, seed) runs before the next one starts, so that
    a partial sweep compares like with like.
    """
    if settings["n_final_eval_episodes"] < settings["n_eval_episodes"]:
        raise ConfigError(f"suite {suite_name!r}: n_final_eval_episodes must be at least n_eval_episodes")
    if not re.fullmatch(r"[A-Za-z0-9_.-]+", suite_name):
        raise ConfigError(f"suite name {suite_name!r}: only letters, digits, `_`, `.` and `-` (it names a folder)")
    for variant_name in {variant for _, variant, _, _ in entries if variant is not None}:
        if not re.fullmatch(r"[A-Za-z0-9_.]+", variant_name):
            raise ConfigError(f"variant name {variant_name!r}: only letters, digits, `_` and `.` (it names a folder)")
    path, trpo_replay_entries = default_hyperparams_file(), None  # read at the first trpo_replay entry
    runs = []
    seen: set[str] = set()
    for algo, variant, overrides, env_ids in entries:
        for env_id in env_ids:
            hyperparams = hyperparams_file = None
            if algo == ALGO_NAME:
                trpo_replay_entries = trpo_replay_entries or load_hyperparams_file(path)
                hyperparams, hyperparams_file = get_env_hyperparams(trpo_replay_entries, env_id, path), str(path)
                _check_trpo_replay_keys(merge_overrides(hyperparams, overrides), f"{algo}-{variant}" if variant else algo)
            for seed in (seeds_by_env or {}).get(env_id, seeds):
                run = RunSpec(
                    suite_name, algo, variant, env_id, seed, n_timesteps, overrides, hyperparams, hyperparams_file, **settings
                )
                if run.run_id in seen:
                    raise ConfigError(f"suite {suite_name!r} names the run {run.run_id} twice")
                seen.add(run.run_id)
                runs.append(run)
    seed_order = {seed: i for i, seed in enumerate(dict.fromkeys([*seeds, *sorted({r.seed for r in runs})]))}
    env_order = {env_id: i for i, env_id in enumerate(dict.fromkeys(env for _, _, _, envs in entries for env in envs))}
    runs.sort(key=lambda run: (seed_order[run.seed], env_order[run.env_id]))  # stable: `algos` order within
    return runs


def _check_seeds(seeds: Any, eval_seed_offset: int, where: str) -> list[int]:
    if not isinstance(seeds, list) or not seeds:
        raise ConfigError(f"{where}: seeds must be a non-empty list of integers, got {seeds!r}")
    seeds = [as_int(f"{where}: seed", seed, minimum=0) for seed in seeds]
    if len(set(seeds)) != len(seeds):
        raise ConfigError(f"{where}: repeated seeds in {seeds}")
    if clash := sorted({seed + eval_seed_offset for seed in seeds} & set(seeds)):
        raise ConfigError(f"{where}: evaluation seeds (seed + {eval_seed_offset}) must not be training seeds: {clash}")
    return seeds


def _check_seeds_by_env(raw: Any, env_ids: list[str], eval_seed_offset: int, where: str) -> dict[str, list[int]]:
    """``seeds_by_env``: a mapping of some of the suite's tasks to their own seeds (instead of ``seeds``)."""
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise ConfigError(f"{where}: seeds_by_env must map task ids to lists of seeds, got {raw!r}")
    if unknown := sorted(set(map(str, raw)) - set(env_ids)):
        raise ConfigError(f"{where}: seeds_by_env names task(s) not in `envs`: {', '.join(unknown)}")
    return {
        str(env_id): _check_seeds(seeds, eval_seed_offset, f"{where}: seeds_by_env {env_id}") for env_id, seeds in raw.items()
    }


def _parse_algo_entry(item: Any, variants: dict[str, Any], env_ids: list[str], where: str) -> Entry:
    """The algorithm, variant, hyper-parameters and tasks of an ``algos`` entry: ``ALGO[-VARIANT]`` or a mapping."""
    if isinstance(item, str):
        algo, variant = parse_algo_label(item)
        return algo, variant, _variant_overrides(variants, algo, variant, where), env_ids
    if not isinstance(item, dict):
        raise ConfigError(f"{where}: bad algos entry {item!r}")
    bad = sorted(set(item) - set(ALGO_ENTRY_KEYS))
    if bad or "algo" not in item:
        raise ConfigError(f"{where}: an algos mapping needs `algo` and may have {', '.join(ALGO_ENTRY_KEYS[1:])}")
    algo, label_variant = parse_algo_label(str(item["algo"]))
    if label_variant is not None:
        raise ConfigError(f"{where}: write {item['algo']!r} as `algo: {algo}` plus `variant: {label_variant}`")
    variant = None if item.get("variant") is None else str(item["variant"])
    inline = item.get("hyperparams") or {}
    if not isinstance(inline, dict):
        raise ConfigError(f"{where}: hyperparams of {algo} must be a mapping")
    if inline and variant is None:
        raise ConfigError(f"{where}: {algo} with hyperparams needs a `variant` name (it names the results folder)")
    # A named variant comes from `variants` (and `hyperparams` extends it), unless `hyperparams` defines it here
    defined_here = bool(inline) and variant not in (variants.get(algo) or {})
    base = {} if defined_here else _variant_overrides(variants, algo, variant, where)
    entry_envs = _check_env_ids(item["envs"], where) if "envs" in item else env_ids
    return algo, variant, {**base, **inline}, entry_envs


def _all_settings(content: dict[str, Any], raw: dict[str, Any], where: str) -> dict[str, Any]:
    """A suite's settings: ``raw``'s over the suite file's ``defaults`` over :data:`DEFAULT_SETTINGS`."""
    return {**DEFAULT_SETTINGS, **_settings(content["defaults"], "suite file `defaults`"), **_settings(raw, where)}


def load_suite(name: str, path: str | os.PathLike[str] | None = None) -> Suite:
    """One suite of a suite file (default: :func:`default_suites_file`), with all its runs."""
    content = load_suites_file(path)
    suites = content["suites"]
    if name not in suites:
        raise ConfigError(f"unknown suite {name!r}; defined: {', '.join(sorted(suites)) or '(none)'}")
    raw = suites[name] or {}
    where = f"suite {name!r}"
    if not isinstance(raw, dict):
        raise ConfigError(f"{where} must be a mapping")
    if unknown := sorted(set(raw) - set(SUITE_KEYS) - set(DEFAULT_SETTINGS)):
        raise ConfigError(f"{where}: unknown key(s) {', '.join(unknown)}")
    if missing := [key for key in ("n_timesteps", "seeds", "envs", "algos") if key not in raw]:
        raise ConfigError(f"{where}: `{missing[0]}` is missing")
    if unknown_defaults := sorted(set(content["defaults"]) - set(DEFAULT_SETTINGS)):
        raise ConfigError(f"suite file `defaults`: unknown key(s) {', '.join(unknown_defaults)}")
    settings = _all_settings(content, raw, where)
    n_timesteps = as_int(f"{where}: n_timesteps", raw["n_timesteps"])
    seeds = _check_seeds(raw["seeds"], settings["eval_seed_offset"], where)
    env_ids = _check_env_ids(raw["envs"], where)
    seeds_by_env = _check_seeds_by_env(raw.get("seeds_by_env"), env_ids, settings["eval_seed_offset"], where)
    if not isinstance(raw["algos"], list) or not raw["algos"]:
        raise ConfigError(f"{where}: algos must be a non-empty list")
    entries = [_parse_algo_entry(item, content["variants"], env_ids, where) for item in raw["algos"]]
    runs = make_runs(name, entries, seeds, n_timesteps, settings, seeds_by_env)
    reference = raw.get("reference")
    suite = Suite(name, runs, description=str(raw.get("description", "")), reference=reference, n_timesteps=n_timesteps)
    if reference is not None and reference not in suite.labels:
        raise ConfigError(f"{where}: reference {reference!r} is not one of its algorithms ({', '.join(suite.labels)})")
    return suite


def make_custom_suite(
    name: str,
    algos: list[str],
    env_ids: list[str],
    seeds: list[int],
    n_timesteps: Any,
    settings: dict[str, Any] | None = None,
    path: str | os.PathLike[str] | None = None,
) -> Suite:
    """
    A suite named on the command line (``--algo ppo --env Hopper-v5 --seeds 0 1 2 --n-timesteps 1e6``), with
    ``settings`` over the suite file's defaults; variants (``trpo_replay-rs1``) come from the suite file if it exists.
    """
    path = Path(path) if path is not None else default_suites_file()
    content = load_suites_file(path) if path.is_file() else {"defaults": {}, "variants": {}, "suites": {}}
    where = f"suite {name!r}"
    all_settings = _all_settings(content, settings or {}, where)
    budget = as_int("--n-timesteps", n_timesteps)
    seeds = _check_seeds(list(seeds), all_settings["eval_seed_offset"], where)
    env_ids = _check_env_ids(list(env_ids), where)
    entries = [_parse_algo_entry(label, content["variants"], env_ids, where) for label in algos]
    return Suite(name=name, runs=make_runs(name, entries, seeds, budget, all_settings), n_timesteps=budget)
