# TRPOReplay hyperparameters, in RL-Zoo format (one top-level key per Gymnasium env id).
#
# Read by the RL-Zoo itself: `python -m sb3_trpo_replay zoo train --algo trpo_replay --env ENV_ID`
# (this file is its default --conf-file), `python -m sb3_trpo_replay train --env ENV_ID` and `make train`
# (the same, with this project's defaults), and `--conf-file hyperparams/trpo_replay.yml` of any zoo
# command with trpo_replay registered. See docs/zoo.md.
#   n_timesteps  total environment steps (`-n` on the command line overrides it)
#   policy       policy class name (MlpPolicy, or MultiInputPolicy for Dict observations)
#   n_envs       number of parallel environments (default 1)
#   everything else is a keyword argument of TRPOReplay(...). `policy_kwargs` may be a string such as
#   "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)", evaluated by the zoo (with
#   `nn` = torch.nn in scope); `kfac_kwargs` must be a YAML mapping (the zoo evaluates no other string).
#   `learning_rate`, `clip_range`, `vf_learning_rate` and `kl_radius` may be zoo schedule strings (`lin_1e-2`).
#
# The paper uses ONE set of hyperparameters for all tasks (its table). TRPOReplay's constructor defaults are that
# set with eight corrections chosen by the benchmarks (sb3_trpo_replay.CORRECTIONS; docs/trpo_replay.md): GePPO's
# clipped surrogate on the replayed segments, V-trace targets and advantages, reward scaling, K-FAC kl_clip 0.03,
# 30 critic minibatch steps instead of 100, and a clamped, state-independent log-std starting at 0.5. The MuJoCo
# entries below are the defaults, every value written out so that every run's config.yml records it. The paper's exact recipe is sb3_trpo_replay.PAPER_KWARGS, and the
# `paper` variant of hyperparams/benchmark_suites.yml (`--algo trpo_replay-paper` in a benchmark suite).
# Other K-FAC settings (kfac_kwargs) are left to the constructor's defaults, ACKTR's.
# Observations are normalised inside the policy (policy kwarg `normalize_observations=True`, saved with
# the model): do NOT add the zoo's `normalize: true` (VecNormalize) here.
#
# Box2D (LunarLander-v3, LunarLanderContinuous-v3) needs the `box2d` extra:
#   pip install -c constraints.txt -e ".[box2d]"

# MuJoCo (Gymnasium v5 tasks), 1M steps each: the paper's hyper-parameters (Kangin & Pugeault, table of the
# experiments section) and the corrections (the anchor is reused by every other entry)
Ant-v5: &defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  n_steps: 1000                    # TIMESTEPS_PER_BATCH
  replay_segments: 3               # RBP_CAPACITY
  learning_rate: !!float 1e-2      # PL_STEP_SIZE (K-FAC step)
  n_policy_updates: 10             # N_ITER_PL_UPDATE
  kl_radius: 0.1                   # DELTA
  barrier_coef: 100.0              # alpha
  gamma: 0.99
  gae_lambda: 0.97
  vf_learning_rate: !!float 1e-3   # VF_STEP_SIZE
  n_vf_updates: 30                 # N_ITER_VF_UPDATE (the paper: 100)
  vf_batch_size: 1000
  # the corrections (the paper: none, gae, false, kl_clip 0.01; n_vf_updates above, std_init below)
  importance_weighting: clip       # GePPO's clipped surrogate around each segment's behaviour policy
  advantage_estimator: vtrace      # V-trace targets and advantages
  scale_rewards: true              # rewards / running std of the discounted return
  kfac_kwargs:
    kl_clip: 0.03
  # 64-64 tanh actor and critic, std bounded to [MIN_COV_EL, MAX_COV_EL], running observation normalisation;
  # the std a clamped log-std, state-independent, starting at 0.5 (the paper: sigmoid bound, an output of the
  # actor, starting at 1.0)
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh, min_std=0.2, max_std=5.0, std_init=0.5, std_parametrization='log_clamp', state_dependent_std=False, normalize_observations=True)"

HalfCheetah-v5:
  <<: *defaults

Hopper-v5:
  <<: *defaults

Humanoid-v5:
  <<: *defaults

HumanoidStandup-v5:
  <<: *defaults

InvertedPendulum-v5:
  <<: *defaults

InvertedDoublePendulum-v5:
  <<: *defaults

Pusher-v5:
  <<: *defaults

Reacher-v5:
  <<: *defaults

Swimmer-v5:
  <<: *defaults

Walker2d-v5:
  <<: *defaults

# Classic control: quick sanity checks, not part of the paper's benchmark
Pendulum-v1:
  <<: *defaults
  n_timesteps: !!float 1e5

CartPole-v1:
  <<: *defaults
  n_timesteps: !!float 1e5
  n_steps: 500

# Box2D (the `box2d` extra), not part of the paper's benchmark
LunarLander-v3:
  <<: *defaults
  n_timesteps: !!float 1e6

LunarLanderContinuous-v3:
  <<: *defaults
  n_timesteps: !!float 1e6

# MinAtar (the `minatar` extra: `pip install -c constraints.txt -e ".[minatar]"`): five Atari games on 10x10
# images, cheap on a CPU; not part of the paper's benchmark. The tasks are registered by importing
# sb3_trpo_replay.minatar (`zoo`, `train` and the benchmark do it). MinAtarImage makes the boolean grid an SB3
# image (uint8, channel-first), MinAtarCNN is MinAtar's network (SB3's NatureCNN needs 36x36 images).
# The paper's step sizes and trust region; fewer passes over the 3 segments than the paper's MuJoCo set
# because each pass is a CNN forward and backward over 3000 images (10 policy steps and 100 critic minibatches
# of 1000 would make a step of the env cost ~50 image passes): 5 policy steps, 20 critic minibatches of 250.
MinAtar/Breakout-v1: &minatar
  n_timesteps: !!float 5e5
  policy: 'CnnPolicy'
  env_wrapper:
    - sb3_trpo_replay.minatar.MinAtarImage
  n_envs: 4
  n_steps: 250                     # 4 envs x 250 = the paper's 1000 steps per segment
  replay_segments: 3
  learning_rate: !!float 1e-2
  n_policy_updates: 5
  kl_radius: 0.1
  barrier_coef: 100.0
  gamma: 0.99
  gae_lambda: 0.97
  vf_learning_rate: !!float 1e-3
  n_vf_updates: 20
  vf_batch_size: 250
  importance_weighting: clip       # the corrections of the MuJoCo set (the std ones do not apply: discrete actions)
  advantage_estimator: vtrace
  scale_rewards: true
  kfac_kwargs:
    kl_clip: 0.03
    precondition_conv: true        # K-FAC on the convolutions too (docs/benchmarks/pixels_screen.md; the default)
  # RL-Zoo evaluates this string in its own module: __import__ names the class without any registration
  policy_kwargs: "dict(features_extractor_class=__import__('sb3_trpo_replay.minatar', fromlist=['MinAtarCNN']).MinAtarCNN)"

MinAtar/SpaceInvaders-v1:
  <<: *minatar
