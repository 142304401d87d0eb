HalfCheetah-v5:
  barrier_coef: 100.0
  gae_lambda: 0.97
  gamma: 0.99
  kl_radius: 0.1
  learning_rate: 0.01
  n_policy_updates: 10
  n_steps: 1000
  n_timesteps: 1000000.0
  n_vf_updates: 100
  policy: MlpPolicy
  policy_kwargs: dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh,
    min_std=0.2, max_std=5.0, normalize_observations=True)
  replay_segments: 3
  vf_batch_size: 1000
  vf_learning_rate: 0.001
