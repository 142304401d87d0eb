!!python/object/apply:collections.OrderedDict
- - - algo
    - trpo_replay
  - - benchmark_suite
    - pixels
  - - conf_file
    - /work/screen31/docs/benchmarks/results/pixels/trpo_replay-convoff/MinAtar-Breakout-v1/seed_2/zoo/trpo_replay.yml
  - - device
    - cpu
  - - env
    - MinAtar/Breakout-v1
  - - eval_freq
    - -1
  - - hyperparams
    - kfac_kwargs:
        kl_clip: 0.03
        precondition_conv: false
  - - n_timesteps
    - 500000
  - - seed
    - 2
  - - vec_env
    - dummy
  - - verbose
    - 0
  - - zoo_entry
    - MinAtar/Breakout-v1
