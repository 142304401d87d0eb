# Benchmark suites of sb3-trpo-replay: `python -m sb3_trpo_replay benchmark run --suite NAME`.
# See docs/benchmarks/README.md for the protocol, the results layout and the commands.
#
# Algorithms: trpo_replay (hyperparams/trpo_replay.yml, the paper's single set of hyper-parameters) and the
# baselines ppo, trpo, a2c, ddpg, td3, sac, built by RL-Zoo's ExperimentManager with the tuned entries of the
# installed rl_zoo3 package's own hyperparams/ALGO.yml (the -v4 entry serves a -v5 task). Nothing here changes a
# baseline's hyper-parameters: the suite only sets the budget (like `rl_zoo3.train -n`), the seeds and the tasks.
#
# An `algos` entry is ALGO, ALGO-VARIANT (a variant below) or a mapping
#   {algo: ALGO, variant: NAME, hyperparams: {...}, envs: [...]}
# Results go to RESULTS/SUITE/ALGO[-VARIANT]/ENV/seed_S/.

# Settings of every suite (a suite may override any of them)
defaults:
  eval_freq: 50000            # deterministic evaluation every 50k environment steps...
  n_eval_episodes: 5          # ... of 5 episodes
  n_final_eval_episodes: 10   # and one of 10 episodes after training
  eval_seed_offset: 10000     # evaluation env seed = training seed + 10000 (never a training seed)
  device: cpu
  verbose: 0
  save_model: true

# The paper's ablations of TRPOReplay (named hyper-parameter overrides over hyperparams/trpo_replay.yml)
variants:
  trpo_replay:
    rs1: {replay_segments: 1}                                  # no replay: the newest segment only
    rs3: {replay_segments: 3}                                  # the paper's default, named for the replay table
    rs5: {replay_segments: 5}                                  # the authors' released code
    state_independent_std: {policy_kwargs: {state_dependent_std: false}}  # learned std, not an actor output
    adam: {preconditioner: adam}                               # Adam instead of K-FAC
    no_barrier: {barrier_coef: 0.0}                            # no KL barrier (plain replayed policy gradient)

suites:
  core:
    description: TRPOReplay against SB3 PPO and sb3-contrib TRPO (RL-Zoo's tuned hyper-parameters) on three MuJoCo tasks
    n_timesteps: !!float 1e6
    seeds: [0, 1, 2]
    envs: [Hopper-v5, Walker2d-v5, HalfCheetah-v5]
    algos: [trpo_replay, ppo, trpo]

  replay:
    description: replay buffer of 3 policies against no replay (1 segment)
    n_timesteps: !!float 1e6
    seeds: [0, 1, 2]
    envs: [Hopper-v5, Walker2d-v5]
    algos: [trpo_replay-rs3, trpo_replay-rs1]
    reference: trpo_replay-rs3

  ddpg:
    description: TRPOReplay against SB3 DDPG (RL-Zoo's tuned hyper-parameters) at a 300k-step budget
    n_timesteps: !!float 3e5
    seeds: [0, 1, 2]
    envs: [Hopper-v5, Walker2d-v5]
    algos: [trpo_replay, ddpg]

  ablations:
    description: the paper's other ablations of TRPOReplay (5 segments, state-independent std, Adam, no barrier)
    n_timesteps: !!float 1e6
    seeds: [0, 1, 2]
    envs: [Hopper-v5, Walker2d-v5]
    algos: [trpo_replay, trpo_replay-rs5, trpo_replay-state_independent_std, trpo_replay-adam, trpo_replay-no_barrier]
    reference: trpo_replay

  smoke:
    description: a quick check of the whole pipeline (a few thousand steps; the numbers mean nothing)
    n_timesteps: 3000
    seeds: [0]
    envs: [Pendulum-v1, CartPole-v1]
    algos: [trpo_replay, ppo, trpo]
    eval_freq: 1000
    n_eval_episodes: 2
    n_final_eval_episodes: 3
