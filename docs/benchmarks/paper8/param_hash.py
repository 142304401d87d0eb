"""
The SHA-256 of TRPOReplay's parameters (policy, critic and observation statistics) after a short training run:
two settings, or two commits, with the same hash compute bit for bit the same.

    python docs/benchmarks/paper8/param_hash.py                        # the defaults, Hopper-v5, 5000 steps, seed 101
    python docs/benchmarks/paper8/param_hash.py --variant nobarrier    # a variant of hyperparams/benchmark_suites.yml
    python docs/benchmarks/paper8/param_hash.py --paper --env Pendulum-v1 --steps 4000
    python docs/benchmarks/paper8/param_hash.py --bare                 # TRPOReplay("MlpPolicy", env): no entry

Each run builds the agent from the task's entry of hyperparams/trpo_replay.yml (as the benchmark runner does), with
one torch thread; the hash covers every tensor of the policy's state dict, in order, as raw bytes.
"""

from __future__ import annotations

import argparse
import hashlib

import gymnasium as gym
import torch as th


def parameter_hash(model) -> str:  # type: ignore[no-untyped-def]
    digest = hashlib.sha256()
    for name, tensor in model.policy.state_dict().items():
        digest.update(name.encode())
        digest.update(tensor.detach().cpu().contiguous().numpy().tobytes())
    return digest.hexdigest()


def main() -> None:
    from sb3_trpo_replay import PAPER_KWARGS, TRPOReplay
    from sb3_trpo_replay.benchmark.suites import _variant_overrides, load_suites_file
    from sb3_trpo_replay.hyperparams import (
        default_hyperparams_file,
        eval_expression,
        get_env_hyperparams,
        load_hyperparams_file,
        merge_overrides,
    )

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="Hopper-v5")
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--seed", type=int, default=101)
    parser.add_argument("--variant", default=None, help="a trpo_replay variant of hyperparams/benchmark_suites.yml")
    parser.add_argument("--paper", action="store_true", help="sb3_trpo_replay.PAPER_KWARGS, not the task's entry")
    parser.add_argument("--bare", action="store_true", help="the constructor's defaults, not the task's entry")
    args = parser.parse_args()
    th.set_num_threads(1)
    if args.paper:
        kwargs = dict(PAPER_KWARGS)
    elif args.bare:
        kwargs = {}
    else:
        path = default_hyperparams_file()
        entry = get_env_hyperparams(load_hyperparams_file(path), args.env, path)
        if args.variant:
            variants = load_suites_file()["variants"]
            entry = merge_overrides(entry, _variant_overrides(variants, "trpo_replay", args.variant, "param_hash"))
        kwargs = {k: v for k, v in entry.items() if k not in ("n_timesteps", "policy", "n_envs")}
        for key in ("policy_kwargs", "kfac_kwargs"):
            if isinstance(kwargs.get(key), str):
                kwargs[key] = eval_expression(key, kwargs[key])
    model = TRPOReplay("MlpPolicy", gym.make(args.env), seed=args.seed, device="cpu", **kwargs)
    model.learn(args.steps)
    label = "PAPER_KWARGS" if args.paper else "constructor defaults" if args.bare else (args.variant or "defaults")
    print(f"{args.env} {args.steps} steps seed {args.seed} {label}: {parameter_hash(model)}")


if __name__ == "__main__":
    main()
