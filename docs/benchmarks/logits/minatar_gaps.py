"""
Issue 31, item 3 on MinAtar: the largest logit gap (``train/logit_gap_max``) of each committed run of the
``pixels_screen`` suite, read from its ``progress.csv.gz``, and whether the exact clip's runs (conv_klexact) are the
conv runs again (every ``train/`` and ``rollout/`` column equal, and the K-FAC step scale never below 1: the clip
never bound).

    python docs/benchmarks/logits/minatar_gaps.py > docs/benchmarks/logits/minatar_gaps.txt
"""

from pathlib import Path

import pandas as pd

RESULTS = Path(__file__).resolve().parents[1] / "results" / "pixels_screen"


def progress(label: str, game: str, seed: str) -> pd.DataFrame:
    return pd.read_csv(RESULTS / label / game / seed / "progress.csv.gz")


def main() -> None:
    largest = 0.0
    for path in sorted(RESULTS.glob("*/*/seed_*/progress.csv.gz")):
        label, game, seed = path.parts[-4:-1]
        gap = float(pd.read_csv(path)["train/logit_gap_max"].max())
        largest = max(largest, gap)
        print(f"{label:26s} {game:26s} {seed}: largest logit gap {gap:.1f}")
    print(f"largest over all runs: {largest:.1f}")
    for path in sorted((RESULTS / "trpo_replay-conv_klexact").glob("*/seed_*")):
        game, seed = path.parts[-2:]
        conv, exact = progress("trpo_replay-conv", game, seed), progress("trpo_replay-conv_klexact", game, seed)
        columns = [c for c in conv.columns if c.startswith(("train/", "rollout/"))]
        equal = all(c in exact and conv[c].equals(exact[c]) for c in columns)
        scale = float(exact["train/kfac_step_scale"].min())
        same = "equal" if equal else "differ"
        print(f"conv_klexact {game} {seed}: the conv run's columns {same}, min step scale {scale:.3f}")


if __name__ == "__main__":
    main()
