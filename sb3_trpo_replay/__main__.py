"""``python -m sb3_trpo_replay ...``: see :mod:`sb3_trpo_replay.cli`."""

from sb3_trpo_replay.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
