"""
The command line (``python -m sb3_trpo_replay`` / ``trpo-replay``), the top layer of the package: one module per
subcommand, each importing only the standard library and :mod:`sb3_trpo_replay.hyperparams` at the top, so that
``--help`` answers without importing torch.
"""
