"""
Issue 31, item 3: do a few states' logits run away on the image task, and does ``max_logit`` stop it?

TRPOReplay's ``CnnPolicy`` (NatureCNN) with conv K-FAC (``precondition_conv=True``) on tests/test_cnn_policy.py's
``SideImageEnv`` (a bright square on one side of a 36x36 image; the action names the side; 20 steps an episode),
the test's settings (``n_steps=200``, ``n_vf_updates=10``, ``vf_batch_size=200``), tuning seeds. Per run: the
largest logit gap over the buffer's states after each update (``train/logit_gap_max``), its median, the KL after
the update, and the deterministic return over 20 episodes (out of 20) at the end.

    python docs/benchmarks/logits/measure.py --steps 6000 --seeds 100 101 102 --out docs/benchmarks/logits/image.json
"""

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.logger import configure

REPO = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(REPO / "tests"))
from test_cnn_policy import IMAGE_TASK, SideImageEnv  # noqa: E402

from sb3_trpo_replay import TRPOReplay  # noqa: E402

#: name: (kfac_kwargs beyond the defaults, policy_kwargs)
CASES = {
    "conv": ({"precondition_conv": True}, {}),
    "conv_max_logit10": ({"precondition_conv": True}, {"max_logit": 10.0}),
    "conv_exact": ({"precondition_conv": True, "kl_clip_estimate": "exact"}, {}),
    "conv_exact_max_logit10": ({"precondition_conv": True, "kl_clip_estimate": "exact"}, {"max_logit": 10.0}),
}
#: The commit measured, "+dirty" when the working tree differs from it
COMMIT = subprocess.run(
    ["git", "-C", str(REPO), "describe", "--always", "--dirty=+dirty", "--abbrev=40"], capture_output=True, text=True
).stdout.strip()
KEYS = ("train/logit_gap_max", "train/logit_gap_median", "train/kl")


class Record(BaseCallback):
    """The logger's values of every update (read at the start of the next rollout)."""

    def __init__(self) -> None:
        super().__init__()
        self.rows: list[dict[str, float]] = []

    def _on_rollout_start(self) -> None:
        if "train/kl" in self.logger.name_to_value:
            self.rows.append({key: float(self.logger.name_to_value[key]) for key in KEYS})

    def _on_training_end(self) -> None:  # (the last update: no rollout starts after it)
        self._on_rollout_start()

    def _on_step(self) -> bool:
        return True


def run(case: str, seed: int, steps: int) -> dict:
    kfac_kwargs, policy_kwargs = CASES[case]
    th.set_num_threads(1)
    kfac_kwargs = {"kl_clip": 0.03, **kfac_kwargs}
    model = TRPOReplay(
        "CnnPolicy", SideImageEnv(), seed=seed, kfac_kwargs=kfac_kwargs, policy_kwargs=policy_kwargs, **IMAGE_TASK
    )
    model.set_logger(configure(None, []))
    record = Record()
    start = time.perf_counter()
    error = None
    try:
        model.learn(steps, callback=record)
    except RuntimeError as exc:  # (a non-finite loss stops the run; the record says where)
        error = str(exc)
    seconds = time.perf_counter() - start
    mean_return, _ = evaluate_policy(model, SideImageEnv(), n_eval_episodes=20, deterministic=True)
    gaps = [row["train/logit_gap_max"] for row in record.rows]
    return {
        "case": case,
        "seed": seed,
        "steps": int(model.num_timesteps),
        "error": error,
        "return": float(mean_return),
        "logit_gap_max": max(gaps) if gaps else None,
        "logit_gap_max_last": gaps[-1] if gaps else None,
        "logit_gap_median_last": record.rows[-1]["train/logit_gap_median"] if record.rows else None,
        "kl_max": max(row["train/kl"] for row in record.rows) if record.rows else None,
        "seconds": seconds,
        "per_update": record.rows,
    }


def _text(value: float | None, digits: int = 1) -> str:
    """A number of the record, or "n/a" where the run stopped before its first update."""
    return "n/a" if value is None else f"{value:.{digits}f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[1])
    parser.add_argument("--steps", type=int, default=6000)
    parser.add_argument("--seeds", type=int, nargs="+", default=[100, 101, 102])
    parser.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    if any(seed < 100 for seed in args.seeds):
        parser.error("tuning seeds only (>= 100)")
    results = json.loads(args.out.read_text())["runs"] if args.out.is_file() else []
    done = {(r["case"], r["seed"]) for r in results}
    for seed in args.seeds:  # (seed-major, so that a cut-off measurement has every case of its first seeds)
        for case in args.cases:
            if (case, seed) in done:
                continue
            results.append(run(case, seed, args.steps))
            r = results[-1]
            print(
                f"{case:24s} seed {seed}: return {r['return']:5.1f}, max logit gap {_text(r['logit_gap_max'])}, "
                f"last {_text(r['logit_gap_max_last'])}, KL max {_text(r['kl_max'], 4)}, {r['seconds']:.0f} s, "
                f"error {r['error']}",
                flush=True,
            )
            header = {"command": " ".join(sys.argv), "commit": COMMIT, "steps": args.steps}
            args.out.write_text(json.dumps({**header, "runs": results}, indent=1) + "\n")
    for case in args.cases:
        rows = [r for r in results if r["case"] == case]
        gaps = [r["logit_gap_max"] for r in rows if r["logit_gap_max"] is not None]  # (None: stopped before an update)
        returns = np.median([r["return"] for r in rows])
        gap_text = f"{np.median(gaps):.1f} (max {max(gaps):.1f})" if gaps else "n/a (no update)"
        print(f"{case:24s} return median {returns:.1f}, max logit gap median {gap_text}")


if __name__ == "__main__":
    main()
