"""
Whether K-FAC's KL clip ever bound in the runs of the ``kl_clip_exact`` suite: per run, how many iterations logged a
mean step scale (``train/kfac_step_scale``, the mean over the iteration's K-FAC steps of the factor the clip put on
the step) below 1, and the smallest. Where neither estimate ever binds, the two settings take the same steps, so on
one machine they train bit for bit alike (docs/benchmarks/kl_clip_exact/inert_check.txt checks the first 20k steps).

    python docs/benchmarks/kl_clip_exact/binds.py > docs/benchmarks/kl_clip_exact/binds.txt
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from sb3_trpo_replay.benchmark.logs import read_progress

COLUMN = "train/kfac_step_scale"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--results", type=Path, default=Path("docs/benchmarks/results/kl_clip_exact"))
    args = parser.parse_args()
    print(f"# {COLUMN} per run of {args.results} (iterations below 1 / logged iterations, the smallest)")
    for summary_path in sorted(args.results.glob("*/*/seed_*/summary.json")):
        run_dir = summary_path.parent
        summary = json.loads(summary_path.read_text())
        frame = read_progress(str(run_dir))
        if frame is None or COLUMN not in frame:
            print(f"{run_dir.relative_to(args.results)}: no {COLUMN}")
            continue
        scales = frame[COLUMN].dropna()
        estimate = summary.get("config", {}).get("hyperparams", {}).get("kfac_kwargs", {}).get("kl_clip_estimate", "kfac")
        reused = " (reused: " + summary["reused_from"]["run_id"] + ")" if summary.get("reused_from") else ""
        print(
            f"{run_dir.relative_to(args.results)}: estimate {estimate}, {int((scales < 1.0).sum())} / {len(scales)} "
            f"below 1, min {scales.min():.4f}{reused}"
        )


if __name__ == "__main__":
    main()
