!!python/object/apply:collections.OrderedDict
- - - algo
    - trpo_replay
  - - benchmark_suite
    - barrier
  - - conf_file
    - /work/eval-1/docs/benchmarks/results/barrier/trpo_replay-lr5_klc1_nobarrier/Walker2d-v5/seed_101/zoo/trpo_replay.yml
  - - device
    - cpu
  - - env
    - Walker2d-v5
  - - eval_freq
    - -1
  - - hyperparams
    - barrier_coef: 0.0
      kfac_kwargs:
        kl_clip: 1.0
      learning_rate: 0.05
  - - n_timesteps
    - 300000
  - - seed
    - 101
  - - vec_env
    - dummy
  - - verbose
    - 0
  - - zoo_entry
    - Walker2d-v5
