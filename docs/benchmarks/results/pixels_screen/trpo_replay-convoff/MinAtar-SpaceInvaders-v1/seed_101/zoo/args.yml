!!python/object/apply:collections.OrderedDict
- - - algo
    - trpo_replay
  - - benchmark_suite
    - pixels_screen
  - - conf_file
    - /work/screen31/docs/benchmarks/results/pixels_screen/trpo_replay-convoff/MinAtar-SpaceInvaders-v1/seed_101/zoo/trpo_replay.yml
  - - device
    - cpu
  - - env
    - MinAtar/SpaceInvaders-v1
  - - eval_freq
    - -1
  - - hyperparams
    - kfac_kwargs:
        kl_clip: 0.03
        precondition_conv: false
  - - n_timesteps
    - 200000
  - - seed
    - 101
  - - vec_env
    - dummy
  - - verbose
    - 0
  - - zoo_entry
    - MinAtar/SpaceInvaders-v1
