# TRPOReplay hyperparameters, in RL-Zoo format (one top-level key per Gymnasium env id).
#
# Read by `python -m sb3_trpo_replay train --env ENV_ID` (and `make train ENV=ENV_ID`):
#   n_timesteps  total environment steps (`--n-timesteps` on the command line overrides it)
#   policy       policy class name
#   n_envs       number of parallel environments (default 1)
#   everything else is passed as a keyword argument to TRPOReplay(...); `policy_kwargs` and
#   `kfac_kwargs` may be given as strings such as "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]))",
#   evaluated with only `dict`, `nn` (torch.nn) and `th` (torch) in scope, as the zoo does.
#
# The paper uses ONE set of hyperparameters for all tasks and TRPOReplay's constructor defaults
# are that set, so the MuJoCo entries only give the budget and the policy.
# Observations are normalised inside the policy (policy kwarg `normalize_observations=True`,
# the default): do not add the zoo's `normalize: true` (VecNormalize) here.

# MuJoCo (Gymnasium v5 tasks), 1M steps each
Ant-v5: &mujoco-defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'

HalfCheetah-v5:
  <<: *mujoco-defaults

Hopper-v5:
  <<: *mujoco-defaults

Humanoid-v5:
  <<: *mujoco-defaults

HumanoidStandup-v5:
  <<: *mujoco-defaults

InvertedPendulum-v5:
  <<: *mujoco-defaults

InvertedDoublePendulum-v5:
  <<: *mujoco-defaults

Pusher-v5:
  <<: *mujoco-defaults

Reacher-v5:
  <<: *mujoco-defaults

Swimmer-v5:
  <<: *mujoco-defaults

Walker2d-v5:
  <<: *mujoco-defaults

# Classic control: quick sanity checks, not part of the paper's benchmark
Pendulum-v1:
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  n_envs: 1

CartPole-v1:
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  n_steps: 500
