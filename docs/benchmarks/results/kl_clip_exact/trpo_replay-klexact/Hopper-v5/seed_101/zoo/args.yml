!!python/object/apply:collections.OrderedDict
- - - algo
    - trpo_replay
  - - benchmark_suite
    - kl_clip_exact
  - - conf_file
    - /work/screen31/docs/benchmarks/results/kl_clip_exact/trpo_replay-klexact/Hopper-v5/seed_101/zoo/trpo_replay.yml
  - - device
    - cpu
  - - env
    - Hopper-v5
  - - eval_freq
    - -1
  - - hyperparams
    - kfac_kwargs:
        kl_clip: 0.03
        kl_clip_estimate: exact
  - - n_timesteps
    - 300000
  - - seed
    - 101
  - - vec_env
    - dummy
  - - verbose
    - 0
  - - zoo_entry
    - Hopper-v5
