!!python/object/apply:collections.OrderedDict
- - - advantage_estimator
    - vtrace
  - - barrier_coef
    - 100.0
  - - gae_lambda
    - 0.97
  - - gamma
    - 0.99
  - - importance_weighting
    - clip
  - - kfac_kwargs
    - kl_clip: 0.03
      momentum: 0.9
  - - kl_radius
    - 0.1
  - - learning_rate
    - 0.025
  - - min_segment_ess
    - 0.0
  - - n_policy_updates
    - 10
  - - n_steps
    - 1000
  - - n_timesteps
    - 1000000.0
  - - n_vf_updates
    - 100
  - - policy
    - MlpPolicy
  - - policy_kwargs
    - activation_fn: !!python/name:torch.nn.modules.activation.Tanh ''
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
  - - replay_segments
    - 3
  - - reset_momentum
    - true
  - - scale_rewards
    - true
  - - vf_batch_size
    - 1000
  - - vf_learning_rate
    - 0.001
