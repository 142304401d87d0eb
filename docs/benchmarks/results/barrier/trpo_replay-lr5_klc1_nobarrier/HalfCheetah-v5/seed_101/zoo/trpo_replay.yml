HalfCheetah-v5:
  advantage_estimator: vtrace
  barrier_coef: 100.0
  gae_lambda: 0.97
  gamma: 0.99
  importance_weighting: clip
  kfac_kwargs:
    kl_clip: 0.03
  kl_radius: 0.1
  learning_rate: 0.01
  n_policy_updates: 10
  n_steps: 1000
  n_timesteps: 1000000.0
  n_vf_updates: 30
  policy: MlpPolicy
  policy_kwargs: dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh,
    min_std=0.2, max_std=5.0, std_init=0.5, std_parametrization='log_clamp', state_dependent_std=False,
    normalize_observations=True)
  replay_segments: 3
  scale_rewards: true
  vf_batch_size: 1000
  vf_learning_rate: 0.001
