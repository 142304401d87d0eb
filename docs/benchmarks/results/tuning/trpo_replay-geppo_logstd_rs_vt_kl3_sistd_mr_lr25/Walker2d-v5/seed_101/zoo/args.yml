!!python/object/apply:collections.OrderedDict
- - - algo
    - trpo_replay
  - - benchmark_suite
    - tuning
  - - conf_file
    - /work/main/docs/benchmarks/results/tuning/trpo_replay-geppo_logstd_rs_vt_kl3_sistd_mr_lr25/Walker2d-v5/seed_101/zoo/trpo_replay.yml
  - - device
    - cpu
  - - env
    - Walker2d-v5
  - - eval_freq
    - -1
  - - hyperparams
    - advantage_estimator: vtrace
      importance_weighting: clip
      kfac_kwargs:
        kl_clip: 0.03
        momentum: 0.9
      learning_rate: 0.025
      min_segment_ess: 0.0
      n_vf_updates: 100
      policy_kwargs:
        activation_fn: !!python/name:torch.nn.modules.activation.Tanh ''
        max_std: 5.0
        min_std: 0.2
        net_arch:
          pi:
          - 64
          - 64
          vf:
          - 64
          - 64
        normalize_observations: true
        state_dependent_std: false
        std_init: 1.0
        std_parametrization: log_clamp
      reset_momentum: true
      scale_rewards: true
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
