"""
The command line of sb3-trpo-replay, the top layer of the package (nothing else imports it).

- :mod:`~sb3_trpo_replay.cli.main`: ``python -m sb3_trpo_replay`` / ``trpo-replay``: the subcommands' parser
- :mod:`~sb3_trpo_replay.cli.base`: what a subcommand is (:class:`~sb3_trpo_replay.cli.base.Subcommand`)
- :mod:`~sb3_trpo_replay.cli.zoo`: ``zoo SCRIPT`` and ``train`` (RL-Zoo's scripts with TRPOReplay registered)
- :mod:`~sb3_trpo_replay.cli.resume`: ``resume RUN_DIR``
- :mod:`~sb3_trpo_replay.cli.benchmark`: ``benchmark run|report|list``

The modules import only the standard library and the light :mod:`sb3_trpo_replay.hyperparams` at the top, so
that ``--help`` answers without importing torch; a subcommand imports what it needs when it runs.
"""
