MinAtar/Breakout-v1:
  advantage_estimator: vtrace
  barrier_coef: 100.0
  env_wrapper:
  - sb3_trpo_replay.minatar.MinAtarImage
  gae_lambda: 0.97
  gamma: 0.99
  importance_weighting: clip
  kfac_kwargs:
    kl_clip: 0.03
    precondition_conv: true
  kl_radius: 0.1
  learning_rate: 0.01
  n_envs: 4
  n_policy_updates: 5
  n_steps: 250
  n_timesteps: 500000.0
  n_vf_updates: 20
  policy: CnnPolicy
  policy_kwargs: dict(features_extractor_class=__import__('sb3_trpo_replay.minatar',
    fromlist=['MinAtarCNN']).MinAtarCNN)
  replay_segments: 3
  scale_rewards: true
  vf_batch_size: 250
  vf_learning_rate: 0.001
