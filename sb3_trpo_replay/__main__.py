"""``python -m sb3_trpo_replay ...``: see :mod:`sb3_trpo_replay.cli.main`."""

from sb3_trpo_replay.cli.main import main

if __name__ == "__main__":
    raise SystemExit(main())
