MinAtar/SpaceInvaders-v1:
  env_wrapper:
  - sb3_trpo_replay.minatar.MinAtarImage
  n_timesteps: 500000
  policy: CnnPolicy
  policy_kwargs: dict(features_extractor_class=__import__('sb3_trpo_replay.minatar',
    fromlist=['MinAtarCNN']).MinAtarCNN)
