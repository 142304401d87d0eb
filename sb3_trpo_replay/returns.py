"""
Returns and advantages of the multi-policy buffer as pure functions of float32 arrays of shape
``(segments, steps, envs)``: TD errors, GAE with its TD(lambda) returns, and V-trace (Espeholt et al. 2018)
relative to each step's behaviour policy. The buffer stores the segments and builds the bootstrap values (a
time-out's terminal observation, each segment's last one); these functions only compute.

The backward recursions run over time-major rows (one contiguous row of every segment and env per step) with
in-place float32 ufuncs; the element-wise products that do not depend on the recursion are taken over the whole
buffer first, each in the same order of operations as step by step (tests/test_vtrace.py checks them against
the step-by-step loops bit for bit).
"""

from __future__ import annotations

import numpy as np

__all__ = ["ADVANTAGE_ESTIMATORS", "backward_recursion", "gae", "td_errors", "vtrace", "vtrace_recursion"]

#: The estimators of the returns and advantages this module computes: :func:`gae` and :func:`vtrace`
ADVANTAGE_ESTIMATORS = ("gae", "vtrace")

#: The largest log-ratio ``log pi - log mu`` that V-trace exponentiates (beyond it the weights are truncated anyway)
MAX_LOG_RATIO = 50.0


def _time_major(x: np.ndarray) -> np.ndarray:
    """``(segments, steps, envs)`` -> contiguous ``(steps, segments * envs)``."""
    return np.ascontiguousarray(np.swapaxes(x, 0, 1)).reshape(x.shape[1], -1)


def _segment_major(rows: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """The inverse of :func:`_time_major` for an array of ``shape`` ``(segments, steps, envs)``."""
    return np.ascontiguousarray(np.swapaxes(rows.reshape(shape[1], shape[0], shape[2]), 0, 1))


def backward_recursion(terms: np.ndarray, decay: np.ndarray) -> np.ndarray:
    """``x_t = terms_t + decay_t * x_{t+1}`` backwards over the steps of ``(segments, steps, envs)`` arrays,
    ``x`` zero after each segment's last step (float32, the same operations as step by step)."""
    term_rows, decay_rows = _time_major(terms), _time_major(decay)
    out = np.empty_like(term_rows)
    carry, scratch = np.zeros_like(term_rows[0]), np.empty_like(term_rows[0])
    for step in range(len(term_rows) - 1, -1, -1):
        np.multiply(decay_rows[step], carry, out=scratch)
        carry = np.add(term_rows[step], scratch, out=out[step])
    return _segment_major(out, terms.shape)


def vtrace_recursion(rho_deltas: np.ndarray, traces: np.ndarray, discounts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """V-trace's ``c_t = rho_deltas_t + traces_t * f_t`` with ``f_t = discounts_t * c_{t+1}``, backwards over the
    steps of ``(segments, steps, envs)`` arrays; returns ``(c, f)``."""
    rho_delta_rows, trace_rows, discount_rows = _time_major(rho_deltas), _time_major(traces), _time_major(discounts)
    corrections, futures = np.empty_like(rho_delta_rows), np.empty_like(rho_delta_rows)
    correction, scratch = np.zeros_like(rho_delta_rows[0]), np.empty_like(rho_delta_rows[0])
    for step in range(len(rho_delta_rows) - 1, -1, -1):
        future = np.multiply(discount_rows[step], correction, out=futures[step])
        np.multiply(trace_rows[step], future, out=scratch)
        correction = np.add(rho_delta_rows[step], scratch, out=corrections[step])
    return _segment_major(corrections, rho_deltas.shape), _segment_major(futures, rho_deltas.shape)


def td_errors(rewards: np.ndarray, values: np.ndarray, next_values: np.ndarray, gamma: float) -> np.ndarray:
    """``delta_t = r_t + gamma * V(s_{t+1}) - V(s_t)``, ``next_values`` already zero after a termination and the
    terminal observation's value after a time-out."""
    return rewards + gamma * next_values - values


def gae(deltas: np.ndarray, not_done: np.ndarray, gamma: float, gae_lambda: float) -> tuple[np.ndarray, np.ndarray]:
    """
    GAE(gamma, lambda) advantages ``A_t = delta_t + gamma * lambda * not_done_t * A_{t+1}``; returns
    ``(corrections, advantages)`` as :func:`vtrace` does, the corrections ``targets - V(s_t)`` of the TD(lambda)
    targets being the advantages themselves (SB3's ``RolloutBuffer``: ``returns = advantages + values``).
    """
    advantages = backward_recursion(deltas, gamma * gae_lambda * not_done)
    return advantages, advantages


def vtrace(
    deltas: np.ndarray,
    log_ratios: np.ndarray,
    not_done: np.ndarray,
    gamma: float,
    gae_lambda: float,
    rho_bar: float = 1.0,
    c_bar: float = 1.0,
) -> tuple[np.ndarray, np.ndarray]:
    """
    V-trace relative to each step's behaviour policy, with ``rho = min(rho_bar, pi / mu)`` and
    ``c = lambda * min(c_bar, pi / mu)`` (``log_ratios = log pi - log mu``); returns ``(corrections, advantages)``::

        v_t - V(s_t) = rho_t * delta_t + gamma * c_t * (v_{t+1} - V(s_{t+1}))       (corrections: targets v_t - V)
        A_t = delta_t + gamma * lambda * (v_{t+1} - V(s_{t+1}))                       (the advantages)

    ``A_t`` is the lambda-return of the action actually taken (its own ratio belongs to the policy term), with
    the later steps corrected by V-trace; on-policy (``pi = mu``, ``rho_bar, c_bar >= 1``) both reduce exactly to
    TD(lambda) and GAE.
    """
    ratios = np.exp(np.minimum(log_ratios, MAX_LOG_RATIO))
    rhos = np.minimum(rho_bar, ratios)
    traces = gae_lambda * np.minimum(c_bar, ratios)
    # futures_t = gamma * not_done_t * (v_{t+1} - V(s_{t+1})), the correction of step t + 1 carried back
    corrections, futures = vtrace_recursion(rhos * deltas, traces, gamma * not_done)
    return corrections, deltas + gae_lambda * futures
