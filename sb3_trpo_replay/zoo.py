"""
RL-Zoo (``rl_zoo3``) integration of TRPOReplay.

:func:`register` adds ``trpo_replay`` to the zoo's registries, in place, so that the zoo's own entry
points (``rl_zoo3.train.train``, ``rl_zoo3.enjoy.enjoy``, ``rl_zoo3/record_video.py``, the plots, and
``ExperimentManager``) accept ``--algo trpo_replay``:

- ``rl_zoo3.utils.ALGOS["trpo_replay"]``: :class:`ZooTRPOReplay` (``TRPOReplay`` with small adaptations
  to the way the zoo calls algorithms, see there),
- ``rl_zoo3.hyperparams_opt.HYPERPARAMS_SAMPLER["trpo_replay"]``: :func:`sample_trpo_replay_params`,
  the Optuna search space of ``-optimize``,
- ``rl_zoo3.hyperparams_opt.HYPERPARAMS_CONVERTER["trpo_replay"]``: :func:`convert_trpo_replay_params`,
  which turns a stored trial's parameters back into hyperparameters (``--trial-id``);

and registers the MinAtar tasks in Gymnasium when the ``minatar`` package is installed
(:func:`sb3_trpo_replay.minatar.register_minatar_envs`).

Nothing else of the zoo is changed: its other algorithms keep their classes, samplers and converters.
The command line around it (``python -m sb3_trpo_replay zoo ...``) is :mod:`sb3_trpo_replay.cli.zoo`.
"""

from __future__ import annotations

import pathlib
from typing import TYPE_CHECKING, Any

from stable_baselines3.common.callbacks import BaseCallback
from torch import nn

from sb3_trpo_replay.hyperparams import ALGO_NAME, ConfigError
from sb3_trpo_replay.trpo_replay import TRPOReplay

if TYPE_CHECKING:
    import optuna

__all__ = [
    "ALGO_NAME",
    "TrainingDivergedError",
    "ZooTRPOReplay",
    "convert_trpo_replay_params",
    "is_registered",
    "register",
    "sample_trpo_replay_params",
]

#: ``net_arch`` choices of the search space (separate actor and critic, as TRPOReplay's policy)
NET_ARCHS: dict[str, dict[str, list[int]]] = {
    "tiny": {"pi": [64], "vf": [64]},
    "small": {"pi": [64, 64], "vf": [64, 64]},
    "medium": {"pi": [256, 256], "vf": [256, 256]},
}
#: ``activation_fn`` choices of the search space
ACTIVATIONS: dict[str, type[nn.Module]] = {"tanh": nn.Tanh, "relu": nn.ReLU}


class TrainingDivergedError(ValueError, RuntimeError):
    """
    TRPOReplay stopped on a non-finite loss. A ``ValueError`` so that the zoo's ``-optimize`` prunes the
    trial (it prunes ``ValueError`` / ``AssertionError``, as for NaNs raised inside SB3) instead of ending
    the whole study; still a ``RuntimeError``, the type ``TRPOReplay`` raises.
    """


def _zoo_schedule(key: str, value: str) -> Any:
    """
    RL-Zoo's ``lin_<initial value>`` string as the zoo's linear schedule, a number written as a string (YAML
    reads ``1e-3`` without a dot as one) as that number; a clear error for any other string.
    """
    from rl_zoo3.utils import linear_schedule

    kind, _, initial = value.partition("_")
    try:
        return linear_schedule(float(initial)) if kind == "lin" else float(value)
    except ValueError:
        raise ValueError(f"{key}: {value!r} is not a number or a zoo schedule string 'lin_<initial value>'") from None


class ZooTRPOReplay(TRPOReplay):
    """
    ``TRPOReplay`` as registered in the zoo's ``ALGOS``: the same algorithm, saving the same files (a zip
    holds no algorithm class, ``TRPOReplay.load`` reads them), with adaptations to how the zoo calls it.

    - ``learn``: a non-finite loss (``RuntimeError`` of TRPOReplay) is raised as
      :class:`TrainingDivergedError`, which ``-optimize`` prunes.
    - ``load_replay_buffer`` accepts (and ignores) the zoo's ``truncate_last_traj``, so that ``train -i``
      resumes with the buffer saved by ``--save-replay-buffer``.
    - the constructor's ``ValueError`` for a bad hyper-parameter value is a ``ConfigError`` (a ``ValueError``),
      which the command line reports in one line.
    - ``vf_learning_rate`` and ``kl_radius`` take the zoo's ``lin_<initial value>`` strings, as
      ``learning_rate`` does (the zoo parses them only for the keys it knows), and numbers that YAML read as
      strings (``1e-3``).
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        for key in ("vf_learning_rate", "kl_radius"):
            if isinstance(kwargs.get(key), str):
                kwargs[key] = _zoo_schedule(key, kwargs[key])
        try:
            super().__init__(*args, **kwargs)
        except ConfigError:
            raise
        except ValueError as error:  # a bad value of the entry or of -params: one line on the command line
            raise ConfigError(str(error)) from error

    def load_replay_buffer(self, path: str | pathlib.Path, truncate_last_traj: bool = True) -> None:
        """
        :meth:`TRPOReplay.load_replay_buffer`, taking the ``truncate_last_traj`` argument that the zoo passes
        (``train -i``) for HER buffers: a multi-policy buffer holds complete segments, there is nothing to cut.

        :param path: the ``replay_buffer.pkl`` written with ``--save-replay-buffer``
        :param truncate_last_traj: ignored
        """
        super().load_replay_buffer(path)

    def learn(self, *args: Any, **kwargs: Any) -> ZooTRPOReplay:  # type: ignore[override]
        try:
            super().learn(*args, **kwargs)
        except RuntimeError as error:
            if str(error).startswith("Non-finite") and not isinstance(error, ValueError):
                raise TrainingDivergedError(str(error)) from error
            raise
        return self


# ---------------------------------------------------------------------------------------------
# Optuna search space
# ---------------------------------------------------------------------------------------------


def sample_trpo_replay_params(
    trial: optuna.Trial, n_actions: int, n_envs: int, additional_args: dict[str, Any]
) -> dict[str, Any]:
    """
    The ``-optimize`` search space of TRPOReplay (the zoo's sampler signature). Every range contains the
    paper's value (n_steps 1000, 3 segments, K-FAC step 1e-2, KL radius 0.1, barrier 100, gamma 0.99,
    lambda 0.97, 100 critic steps at 1e-3, 10 policy steps, 64-64 tanh). Parameters are stored in the
    study under the names below; :func:`convert_trpo_replay_params` turns them into hyperparameters.

    ``n_steps`` is per environment, as the constructor's; the batch of one segment is ``n_steps * n_envs``.

    :param trial: the Optuna trial
    :param n_actions: size of a ``Box`` action space (unused)
    :param n_envs: number of environments (unused)
    :param additional_args: HER settings from the zoo (unused)
    :return: ``TRPOReplay`` keyword arguments
    """
    params = {
        "n_steps": trial.suggest_categorical("n_steps", [256, 512, 1000, 2048, 4096]),
        "replay_segments": trial.suggest_int("replay_segments", 1, 5),
        "learning_rate": trial.suggest_float("learning_rate", 1e-3, 1e-1, log=True),
        "kl_radius": trial.suggest_float("kl_radius", 0.01, 0.3, log=True),
        "barrier_coef": trial.suggest_float("barrier_coef", 10.0, 1000.0, log=True),
        # gamma in [0.95, 0.999], lambda in [0.8, 0.999]
        "one_minus_gamma": trial.suggest_float("one_minus_gamma", 0.001, 0.05, log=True),
        "one_minus_gae_lambda": trial.suggest_float("one_minus_gae_lambda", 0.001, 0.2, log=True),
        "n_vf_updates": trial.suggest_categorical("n_vf_updates", [25, 50, 100, 200]),
        "vf_learning_rate": trial.suggest_float("vf_learning_rate", 1e-4, 1e-2, log=True),
        "n_policy_updates": trial.suggest_categorical("n_policy_updates", [5, 10, 20]),
        "net_arch": trial.suggest_categorical("net_arch", list(NET_ARCHS)),
        "activation_fn": trial.suggest_categorical("activation_fn", list(ACTIVATIONS)),
    }
    hyperparams = convert_trpo_replay_params(params)
    # Shown in the zoo's report and in the study, as the zoo's own samplers do
    trial.set_user_attr("gamma", hyperparams["gamma"])
    trial.set_user_attr("gae_lambda", hyperparams["gae_lambda"])
    return hyperparams


def convert_trpo_replay_params(sampled_params: dict[str, Any]) -> dict[str, Any]:
    """
    Turn sampled parameters (as stored in an Optuna study) into ``TRPOReplay`` keyword arguments:
    ``one_minus_gamma`` -> ``gamma``, ``one_minus_gae_lambda`` -> ``gae_lambda``, and ``net_arch`` /
    ``activation_fn`` names -> ``policy_kwargs``. Other parameters are passed through; missing ones
    are left out (the hyperparameter file's or the constructor's values apply).

    ``policy_kwargs`` holds only the network; the policy's other arguments keep their defaults
    (observation normalisation inside the policy among them).

    :param sampled_params: ``trial.params``
    :return: the hyperparameters
    """
    hyperparams = dict(sampled_params)
    if "one_minus_gamma" in hyperparams:
        hyperparams["gamma"] = 1.0 - hyperparams.pop("one_minus_gamma")
    if "one_minus_gae_lambda" in hyperparams:
        hyperparams["gae_lambda"] = 1.0 - hyperparams.pop("one_minus_gae_lambda")
    policy_kwargs: dict[str, Any] = {}
    if "net_arch" in hyperparams:
        policy_kwargs["net_arch"] = NET_ARCHS[hyperparams.pop("net_arch")]
    if "activation_fn" in hyperparams:
        policy_kwargs["activation_fn"] = ACTIVATIONS[hyperparams.pop("activation_fn")]
    if policy_kwargs:
        hyperparams["policy_kwargs"] = policy_kwargs
    return hyperparams


# ---------------------------------------------------------------------------------------------
# Registration
# ---------------------------------------------------------------------------------------------


class DispatchingCheckpointCallback(BaseCallback):
    """
    Stands in for SB3's ``CheckpointCallback`` in the zoo: for a TRPOReplay model it writes the package's full
    checkpoints (model, replay buffer, RNG states, env; see :mod:`sb3_trpo_replay.checkpoint`), for any other
    algorithm SB3's own. Same arguments as SB3's.
    """

    def __init__(
        self, save_freq: int, save_path: str, name_prefix: str = "rl_model", *args: Any, verbose: int = 0, **kwargs: Any
    ):
        super().__init__(verbose)
        self._settings = (save_freq, save_path, name_prefix, args, kwargs)
        self.inner: BaseCallback | None = None

    def _init_callback(self) -> None:
        from stable_baselines3.common.callbacks import CheckpointCallback as SB3CheckpointCallback

        from sb3_trpo_replay.checkpoint import CheckpointCallback

        save_freq, save_path, name_prefix, args, kwargs = self._settings
        if isinstance(self.model, TRPOReplay):
            self.inner = CheckpointCallback(
                save_freq, save_path, name_prefix=name_prefix, keep_last=None, save_model_zip=True, verbose=self.verbose
            )
        else:
            self.inner = SB3CheckpointCallback(save_freq, save_path, name_prefix, *args, verbose=self.verbose, **kwargs)  # type: ignore[misc]
        self.inner.init_callback(self.model)

    def _on_training_start(self) -> None:
        assert self.inner is not None
        self.inner.on_training_start(self.locals, self.globals)

    def _on_rollout_start(self) -> None:
        assert self.inner is not None
        self.inner.on_rollout_start()

    def _on_step(self) -> bool:
        assert self.inner is not None
        return self.inner.on_step()

    def _on_rollout_end(self) -> None:
        assert self.inner is not None
        self.inner.on_rollout_end()

    def _on_training_end(self) -> None:
        assert self.inner is not None
        self.inner.on_training_end()

    def update_child_locals(self, locals_: dict[str, Any]) -> None:
        if self.inner is not None:
            self.inner.update_locals(locals_)


def register(name: str = ALGO_NAME) -> None:
    """
    Register TRPOReplay in rl_zoo3 (idempotent): its class in ``rl_zoo3.utils.ALGOS``, its sampler and
    converter in ``rl_zoo3.hyperparams_opt``. The dicts are updated in place, so every zoo module that
    imported them (``train``, ``enjoy``, ``exp_manager``, ``record_video``) sees the new entry.

    :param name: the algorithm's name in the zoo
    :raises ImportError: when rl_zoo3 is not installed (``pip install 'sb3-trpo-replay[zoo]'``)
    """
    try:
        from rl_zoo3 import hyperparams_opt, utils
    except ImportError as error:
        raise ImportError(
            f"the RL-Zoo is not installed ({error}); install it with: pip install -c constraints.txt -e '.[zoo]'"
        ) from error

    from rl_zoo3 import exp_manager

    # The zoo's --save-freq: full checkpoints (exact resume) for TRPOReplay, SB3's for every other algorithm
    exp_manager.CheckpointCallback = DispatchingCheckpointCallback  # type: ignore[misc, assignment]
    utils.ALGOS[name] = ZooTRPOReplay
    # The MinAtar tasks of hyperparams/trpo_replay.yml (registered only when the `minatar` package is installed)
    from sb3_trpo_replay.minatar import register_minatar_envs

    register_minatar_envs()
    hyperparams_opt.HYPERPARAMS_SAMPLER[name] = sample_trpo_replay_params
    hyperparams_opt.HYPERPARAMS_CONVERTER[name] = convert_trpo_replay_params


def is_registered(name: str = ALGO_NAME) -> bool:
    """
    :param name: the algorithm's name in the zoo
    :return: whether :func:`register` has registered it (False when rl_zoo3 is not installed)
    """
    try:
        from rl_zoo3 import hyperparams_opt, utils
    except ImportError:
        return False
    return (
        utils.ALGOS.get(name) is ZooTRPOReplay
        and hyperparams_opt.HYPERPARAMS_SAMPLER.get(name) is sample_trpo_replay_params
        and hyperparams_opt.HYPERPARAMS_CONVERTER.get(name) is convert_trpo_replay_params
    )
