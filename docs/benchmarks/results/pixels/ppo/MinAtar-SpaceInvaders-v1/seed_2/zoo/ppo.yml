MinAtar/SpaceInvaders-v1:
  batch_size: 256
  clip_range: lin_0.1
  ent_coef: 0.01
  env_wrapper:
  - sb3_trpo_replay.minatar.MinAtarImage
  learning_rate: lin_2.5e-4
  n_envs: 8
  n_epochs: 4
  n_steps: 128
  n_timesteps: 500000
  policy: CnnPolicy
  policy_kwargs: dict(features_extractor_class=__import__('sb3_trpo_replay.minatar',
    fromlist=['MinAtarCNN']).MinAtarCNN)
  vf_coef: 0.5
