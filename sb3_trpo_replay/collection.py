"""
Helpers of the collection stage (Algorithm 1, steps 1-2): checks that stop a NaN or inf from the env before it
reaches the buffer, the note added to an exception raised by an env, the time-outs' terminal observations, and
the running statistics of the discounted return that reward scaling divides by (VecNormalize's rule, bit for bit).
"""

import warnings
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.running_mean_std import RunningMeanStd
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

#: The largest batch that :func:`fold_batch` folds (NumPy sums fewer than 8 float64 values one after the other)
MAX_FOLD_BATCH = 7


def check_finite(name: str, values: Any, step: int, num_timesteps: int, env_index: int | None = None) -> None:
    """Stop with a clear error before a NaN or inf from the env reaches the buffer."""
    if isinstance(values, np.ndarray) and (values.dtype.kind != "f" or np.isfinite(values).all()):
        return  # one vectorised check in the common case; the details below only on failure
    items = values.items() if isinstance(values, dict) else [(None, values)]
    for key, array in items:
        array = np.asarray(array)
        if not np.issubdtype(array.dtype, np.floating):
            continue
        bad_rows = ~np.isfinite(array.reshape(len(array), -1)).all(axis=1)
        if bad_rows.any():
            idx = int(np.flatnonzero(bad_rows)[0]) if env_index is None else env_index
            what = name if key is None else f"{name} '{key}'"
            raise ValueError(
                f"Non-finite {what} from env index {idx} at rollout step {step} "
                f"(num_timesteps={num_timesteps}): {array[bad_rows][0]!r}. "
                "Training stopped before it reached the buffer; check the environment or its wrappers."
            )


def checked_step(
    env: VecEnv, actions: np.ndarray, action_space: spaces.Space, step: int, num_timesteps: int
) -> tuple[Any, np.ndarray, np.ndarray, list[dict[str, Any]], dict[int, Any]]:
    """
    ``env.step(actions)`` (clipped to a ``Box``), checked: an exception raised by an env gets a note saying which
    env and when (:func:`note_env_error`), and a NaN or inf in an observation, a reward or a time-out's terminal
    observation stops with a clear error before it reaches the buffer. Returns the step's outputs and the terminal
    observations of its time-outs (:func:`timeout_observations`).
    """
    try:
        new_obs, rewards, dones, infos = env.step(clip_actions(actions, action_space))
    except Exception as error:
        note_env_error(error, step, num_timesteps)
        raise
    check_finite("observation", new_obs, step, num_timesteps)
    check_finite("reward", rewards, step, num_timesteps)
    return new_obs, rewards, dones, infos, timeout_observations(dones, infos, step, num_timesteps)


def clip_actions(actions: np.ndarray, action_space: spaces.Space) -> np.ndarray:
    """The actions the env gets: clipped to a ``Box`` (``np.clip``'s values, without its dispatch overhead)."""
    if isinstance(action_space, spaces.Box):
        return np.minimum(np.maximum(actions, action_space.low), action_space.high)
    return actions


def timeout_observations(dones: np.ndarray, infos: list[dict[str, Any]], step: int, num_timesteps: int) -> dict[int, Any]:
    """
    The terminal observations of the envs whose episode was truncated (a time-out), by env index: the buffer
    bootstraps them with the current critic at every reuse (SB3's GH #633), so they are checked as observations.
    """
    terminal_observations = {}
    for idx, done in enumerate(dones):
        terminal_obs = infos[idx].get("terminal_observation")
        if done and terminal_obs is not None and infos[idx].get("TimeLimit.truncated", False):
            check_finite("terminal observation", batch_of_one(terminal_obs), step, num_timesteps, idx)
            terminal_observations[idx] = terminal_obs
    return terminal_observations


def warn_if_normalised_twice(vec_normalize: VecNormalize | None, normalize_observations: bool, scale_rewards: bool) -> None:
    """A warning when both VecNormalize and the policy normalise the observations, or both scale the rewards."""
    if vec_normalize is not None and vec_normalize.norm_obs and normalize_observations:
        warnings.warn(
            "Observations are normalised twice: by VecNormalize(norm_obs=True) and by the policy "
            "(normalize_observations=True). Use VecNormalize(norm_obs=False, norm_reward=False), no VecNormalize, or "
            "policy_kwargs=dict(normalize_observations=False).",
            UserWarning,
        )
    if vec_normalize is not None and vec_normalize.norm_reward and scale_rewards:
        warnings.warn(
            "Rewards are scaled twice: by VecNormalize(norm_reward=True) and by TRPOReplay (scale_rewards=True, "
            "applied at every reuse of the raw rewards). Use VecNormalize(norm_reward=False) or scale_rewards=False.",
            UserWarning,
        )


def batch_of_one(obs: Any) -> Any:
    """One observation (a terminal one) as a batch of one, as the env returns batches."""
    if isinstance(obs, dict):
        return {key: np.asarray(value)[None] for key, value in obs.items()}
    return np.asarray(obs)[None]


def note_env_error(error: Exception, step: int, num_timesteps: int) -> None:
    """Add to an exception raised inside ``VecEnv.step`` which env raised it and when (type kept as is)."""
    env_index = None
    traceback = error.__traceback__
    while traceback is not None:  # DummyVecEnv.step_wait steps its envs in a loop over ``env_idx``
        if traceback.tb_frame.f_code.co_name == "step_wait" and "env_idx" in traceback.tb_frame.f_locals:
            env_index = traceback.tb_frame.f_locals["env_idx"]
        traceback = traceback.tb_next
    where = "an env" if env_index is None else f"env index {env_index}"
    note = (
        f"TRPOReplay: raised by {where} at rollout step {step} (num_timesteps={num_timesteps}); "
        "the partial segment was discarded and nothing was written to disk"
    )
    if hasattr(error, "add_note"):
        error.add_note(note)


def update_return_rms(
    rms: RunningMeanStd, discounted_returns: np.ndarray, rewards: np.ndarray, dones: np.ndarray, gamma: float
) -> np.ndarray:
    """
    Fold the discounted return of every env into ``rms`` (as VecNormalize does).

    :return: the discounted returns to pass to the next call (a new array if the number of envs changed)
    """
    if discounted_returns.shape != rewards.shape:
        discounted_returns = np.zeros(rewards.shape, dtype=np.float64)
    discounted_returns = discounted_returns * gamma + rewards
    if len(rewards) <= MAX_FOLD_BATCH:
        fold_batch(rms, discounted_returns.tolist())
    else:
        rms.update(discounted_returns)
    discounted_returns[dones.astype(bool)] = 0.0
    return discounted_returns


def fold_batch(rms: RunningMeanStd, values: list[float]) -> None:
    """
    ``rms.update(np.array(values))`` bit for bit for a batch of at most ``MAX_FOLD_BATCH`` values, in Python floats:
    NumPy's per-call overhead (``np.mean``, ``np.var``, the moments' arithmetic) is most of a collection step's
    reward scaling. The same IEEE operations in the same order: NumPy's ``add.reduce`` of fewer than 8 float64
    values adds them one after the other, starting from 0.0; ``np.var`` sums the squared deviations from the mean
    the same way; ``update_from_moments`` as written in SB3 (a test checks it against ``update`` bit for bit).
    """
    n = len(values)
    total = 0.0
    for value in values:
        total += value
    batch_mean = total / n
    squares = 0.0
    for value in values:
        deviation = value - batch_mean
        squares += deviation * deviation
    batch_var = squares / n
    mean, var, count = float(rms.mean), float(rms.var), rms.count
    delta = batch_mean - mean
    tot_count = count + n
    # numpy float64 scalars, as update() leaves them
    rms.mean = np.float64(mean + delta * n / tot_count)  # type: ignore[assignment]
    rms.var = np.float64((var * count + batch_var * n + delta * delta * count * n / tot_count) / tot_count)  # type: ignore[assignment]
    rms.count = n + count
