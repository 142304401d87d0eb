!!python/object/apply:collections.OrderedDict
- - - ent_coef
    - 0.01
  - - env_wrapper
    - - sb3_trpo_replay.minatar.MinAtarImage
  - - n_envs
    - 16
  - - n_timesteps
    - 500000
  - - policy
    - CnnPolicy
  - - policy_kwargs
    - dict(optimizer_class=RMSpropTFLike, optimizer_kwargs=dict(eps=1e-5), features_extractor_class=__import__('sb3_trpo_replay.minatar',
      fromlist=['MinAtarCNN']).MinAtarCNN)
  - - vf_coef
    - 0.25
