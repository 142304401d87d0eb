# Benchmark suites of sb3-trpo-replay: `python -m sb3_trpo_replay benchmark run --suite NAME`.
# See docs/benchmarks/README.md for the protocol, the results layout and the commands.
#
# Algorithms: trpo_replay (hyperparams/trpo_replay.yml: TRPOReplay's defaults, the paper's single set of
# hyper-parameters with the corrections the tuning suites chose; trpo_replay-paper is the paper's exact set) and the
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
    # `base: paper`: the variant changes the paper's recipe (the `paper` variant below), whatever TRPOReplay's
    # defaults are; without `base`, a variant overrides the trpo_replay.yml entry (the defaults)
    rs1: {base: paper, replay_segments: 1}         # no replay: the newest segment only
    rs3: {base: paper, replay_segments: 3}         # the paper's default, named for the replay table
    rs5: {base: paper, replay_segments: 5}         # the authors' released code
    state_independent_std: {base: paper, policy_kwargs: {state_dependent_std: false}}  # learned std, not an actor output
    adam: {base: paper, preconditioner: adam}      # Adam instead of K-FAC
    no_barrier: {base: paper, barrier_coef: 0.0}   # no KL barrier (plain replayed policy gradient)
    # The paper's exact recipe, spelled out (sb3_trpo_replay.PAPER_KWARGS): stays the paper whatever the defaults
    paper:
      importance_weighting: none
      advantage_estimator: gae
      reset_momentum: false
      scale_rewards: false
      min_segment_ess: 0.0
      n_vf_updates: 100
      kfac_kwargs: {kl_clip: 0.01, momentum: 0.9}
      policy_kwargs: {min_std: 0.2, max_std: 5.0, std_init: 1.0, std_parametrization: sigmoid, state_dependent_std: true}
    # Off-policy corrections of the replayed segments (issue 11), screened in the `tuning` suite, each a change
    # of the paper's recipe. The one chosen at 1M steps, geppo_logstd_rs_vt_kl3_sistd_std05_vf30 (`tuning1m`'s
    # second stage), is now TRPOReplay's defaults (sb3_trpo_replay.CORRECTIONS). Each name lists its changes from
    # the paper: trunc = truncated importance weights min(1, pi/mu) on the score function, logstd = clamped
    # log-std head (not absorbing at the floor), rs = reward scaling, vt = V-trace targets and advantages,
    # geppo = GePPO's clipped surrogate, mr = K-FAC momentum reset each iteration, kl3 / kl10 = K-FAC kl_clip
    # 0.03 / 0.1 (larger steps; the paper's is 0.01)
    trunc: {base: paper, importance_weighting: truncated}
    trunc_logstd: {base: paper, importance_weighting: truncated, policy_kwargs: {std_parametrization: log_clamp}}
    trunc_logstd_rs: {base: paper, importance_weighting: truncated, scale_rewards: true, policy_kwargs: {std_parametrization: log_clamp}}
    trunc_logstd_rs_vt:
      base: paper
      importance_weighting: truncated
      advantage_estimator: vtrace
      scale_rewards: true
      policy_kwargs: {std_parametrization: log_clamp}
    geppo_logstd_rs_vt:
      base: paper
      importance_weighting: clip
      advantage_estimator: vtrace
      scale_rewards: true
      policy_kwargs: {std_parametrization: log_clamp}
    trunc_logstd_rs_vt_mr:
      base: paper
      importance_weighting: truncated
      advantage_estimator: vtrace
      scale_rewards: true
      reset_momentum: true
      policy_kwargs: {std_parametrization: log_clamp}
    trunc_logstd_rs_vt_kl3:
      base: paper
      importance_weighting: truncated
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp}
    # lr3 = policy step size 0.03: with kl_clip 0.03 the K-FAC clip rarely binds after the first 50k steps
    # (kfac_step_scale 1, KL per iteration ~0.01 on Walker2d), so the step size itself limits the steps
    trunc_logstd_rs_vt_lr3_kl3:
      base: paper
      learning_rate: 0.03
      importance_weighting: truncated
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp}
    trunc_logstd_rs_vt_lr3_kl10:
      base: paper
      learning_rate: 0.03
      importance_weighting: truncated
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.1}
      policy_kwargs: {std_parametrization: log_clamp}
    trunc_logstd_rs_vt_kl3_mr:
      base: paper
      importance_weighting: truncated
      advantage_estimator: vtrace
      scale_rewards: true
      reset_momentum: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp}
    geppo_logstd_rs_vt_kl3:
      base: paper
      importance_weighting: clip
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp}
    # the same without replay (1 segment) and with the authors' 5
    trunc_logstd_rs_vt_kl3_rs1:
      base: paper
      replay_segments: 1
      importance_weighting: truncated
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp}
    trunc_logstd_rs_vt_kl3_rs5:
      base: paper
      replay_segments: 5
      importance_weighting: truncated
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp}
    # lin = the policy step size decays linearly to 0 (with the clip set at the initial step, every step shrinks)
    trunc_logstd_rs_vt_kl3_lin:
      base: paper
      learning_rate: lin_1e-2
      importance_weighting: truncated
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp}
    # minstd05 = a lower std floor, 0.05
    trunc_logstd_rs_vt_kl3_minstd05:
      base: paper
      importance_weighting: truncated
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, min_std: 0.05}
    # sistd = a learned state-independent std (the paper's trainable covariance is state-dependent)
    trunc_logstd_rs_vt_kl3_sistd:
      base: paper
      importance_weighting: truncated
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false}
    # on top of the state-independent std (the best so far on Walker2d at 300k)
    trunc_logstd_rs_vt_kl3_sistd_rs1:
      base: paper
      replay_segments: 1
      importance_weighting: truncated
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false}
    geppo_logstd_rs_vt_kl3_sistd:
      base: paper
      importance_weighting: clip
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false}
    trunc_logstd_rs_vt_kl3_sistd_lin:
      base: paper
      learning_rate: lin_1e-2
      importance_weighting: truncated
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false}
    logstd_rs_vt_kl3_sistd:  # without the truncated weights
      base: paper
      importance_weighting: none
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false}
    trunc_logstd_rs_kl3_sistd:  # without V-trace
      base: paper
      importance_weighting: truncated
      advantage_estimator: gae
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false}
    # the critic fit is half of train()'s time (100 Adam minibatches of 1000 = 33 passes over the 3 segments):
    # a third of it, if it learns as well, is also the throughput lever of issue 13
    trunc_logstd_rs_vt_kl3_sistd_vf30:
      base: paper
      n_vf_updates: 30
      importance_weighting: truncated
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false}
    # 2 envs of 500 steps (the same 1000 steps per segment): the other throughput lever (2 envs in subprocesses)
    trunc_logstd_rs_vt_kl3_sistd_2envs:
      base: paper
      n_envs: 2
      n_steps: 500
      importance_weighting: truncated
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false}
    # twice the step size: at 1M steps on HalfCheetah the candidate moves ~0.01 nats per iteration, a tenth of
    # kl_radius, while its std shrinks steadily (lr3_kl3 lost with the state-dependent std, not tried with this one)
    trunc_logstd_rs_vt_kl3_sistd_lr2:
      base: paper
      learning_rate: 0.02
      importance_weighting: truncated
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false}
    # levers of issue 11 not screened before the choice, on the chosen set (added after `tuning1m`): the full
    # importance ratio, dropping a replayed segment whose ESS is below 0.9 from the policy term, twice the step
    # size (the KL per iteration stays near 0.004, far inside the 0.1 radius), a third of the critic's minibatches
    ratio_logstd_rs_vt_kl3_sistd:
      base: paper
      importance_weighting: ratio
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false}
    geppo_logstd_rs_vt_kl3_sistd_ess90:
      base: paper
      min_segment_ess: 0.9
      importance_weighting: clip
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false}
    geppo_logstd_rs_vt_kl3_sistd_lr2:
      base: paper
      learning_rate: 0.02
      importance_weighting: clip
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false}
    geppo_logstd_rs_vt_kl3_sistd_vf30:
      base: paper
      n_vf_updates: 30
      importance_weighting: clip
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false}
    # clip4 = GePPO's clip_range 0.4: with 3 segments its interval is 0.4 * 2 / 4 = 0.2 around pi_old / mu, the
    # width that 1 segment gets from 0.2 (on Hopper-v5 at 1M the 1-segment runs move the policy 3x further per
    # iteration, KL 0.012 against 0.004, and score higher)
    geppo_logstd_rs_vt_kl3_sistd_clip4:
      base: paper
      clip_range: 0.4
      importance_weighting: clip
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false}
    # the other levers of issue 11 on the chosen set: K-FAC momentum reset each iteration (mr), the barrier on
    # KL(behaviour_k || pi) of every stored segment with radius kl_radius * (age + 1) (beh), a lower std floor
    # (minstd05: 0.05 instead of 0.2); each was screened only on the truncated-weights sets before, or not at all
    geppo_logstd_rs_vt_kl3_sistd_mr:
      base: paper
      reset_momentum: true
      importance_weighting: clip
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false}
    geppo_logstd_rs_vt_kl3_sistd_beh:
      base: paper
      barrier_kl_states: behaviour
      importance_weighting: clip
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false}
    geppo_logstd_rs_vt_kl3_sistd_minstd05:
      base: paper
      importance_weighting: clip
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false, min_std: 0.05}
    # 2 envs of 500 steps (the same 1000 steps per segment), RL-Zoo TRPO's own 2 envs: the throughput lever of
    # issue 13 (1.1-1.2x TRPO's steps/s in the speed report, against 0.9-1.1x with 1 env), if it learns as well
    geppo_logstd_rs_vt_kl3_sistd_2envs:
      base: paper
      n_envs: 2
      n_steps: 500
      importance_weighting: clip
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false}
    # half the new data per update (n_steps 500): replay should pay most where each update sees little fresh data
    # (GePPO's setting: smaller batches, more frequent updates); 3 segments then fit 1500 samples against 500
    geppo_logstd_rs_vt_kl3_sistd_n500:
      base: paper
      n_steps: 500
      importance_weighting: clip
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false}
    geppo_logstd_rs_vt_kl3_sistd_n500_rs1:
      base: paper
      n_steps: 500
      replay_segments: 1
      importance_weighting: clip
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false}
    # akl2 = lr_target_kl 0.02: the step size adapts so that each iteration moves ~0.02 nats (the chosen set moves
    # ~0.003 with 3 segments, its 1-segment runs ~0.012-0.02; K-FAC's kl_clip never binds with GePPO's clipping)
    geppo_logstd_rs_vt_kl3_sistd_akl2:
      base: paper
      lr_target_kl: 0.02
      importance_weighting: clip
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false}
    # The std, not the trust region, is what binds the chosen set (larger steps collapse it): an entropy term
    # alone (ent01) and with twice the step size (lr2_ent01). mr_lr25: the momentum reset with 2.5x the step size,
    # since with Baselines' convention a reset shrinks a steady direction's move over 10 steps to ~41%, so _mr
    # alone also took smaller steps (run last, at commit af9b2b1, whose training code for this set is main's).
    geppo_logstd_rs_vt_kl3_sistd_ent01:
      base: paper
      ent_coef: 0.01
      importance_weighting: clip
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false}
    geppo_logstd_rs_vt_kl3_sistd_lr2_ent01:
      base: paper
      learning_rate: 0.02
      ent_coef: 0.01
      importance_weighting: clip
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false}
    # std05: a lower initial std (0.5 for 1.0): the chosen set's std decays slowly (HalfCheetah-v5 0.95 at 50k
    # steps, 0.6 at 300k, 0.26 at 1M in `core`) while RL-Zoo's PPO starts at 0.135 (log_std_init -2)
    geppo_logstd_rs_vt_kl3_sistd_std05:
      base: paper
      importance_weighting: clip
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false, std_init: 0.5}
    # std05 and vf30 together: the two levers that beat the chosen set in the screen (1.31 and 1.07); vf30 is also
    # 0.3x the critic's cost per iteration (issue 13)
    geppo_logstd_rs_vt_kl3_sistd_std05_vf30:
      base: paper
      n_vf_updates: 30
      importance_weighting: clip
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false, std_init: 0.5}
    # the chosen set without replay (1 segment), for the `replay` suite
    geppo_logstd_rs_vt_kl3_sistd_std05_vf30_rs1:
      base: geppo_logstd_rs_vt_kl3_sistd_std05_vf30
      replay_segments: 1
    # Levers for the replay (issue 11's second item: 3 segments must beat 1 on Hopper-v5 too), each with 3 and 1
    # segments, on the chosen set (`tuning_replay`). lin: the policy step size decays linearly to 0 (Hopper-v5's
    # late decline: eval seed 2 scores 3516 at 300k and 1200 at 1M; with the truncated weights, lin lifted Hopper-v5
    # from 2422 to 3245 at 1M). minstd05: the floor 0.05 instead of 0.2 (with 3 segments the mean std reaches the
    # 0.2 floor at 492k-662k steps on Hopper-v5, with 1 segment at 811k-911k or never)
    geppo_logstd_rs_vt_kl3_sistd_std05_vf30_lin:
      base: geppo_logstd_rs_vt_kl3_sistd_std05_vf30
      learning_rate: lin_1e-2
    geppo_logstd_rs_vt_kl3_sistd_std05_vf30_lin_rs1:
      base: geppo_logstd_rs_vt_kl3_sistd_std05_vf30_lin
      replay_segments: 1
    # segadv: normalize_advantage "segment", each segment's advantages centred on its own mean (from 90k to 150k
    # steps of Hopper-v5, tuning seed 105, the chosen set's buffer-normalised advantages average -0.16 to -0.20 on
    # the newest segment and +0.12 to +0.14 on the oldest, replay/advantage_mean_age{k}: the shared critic's error
    # differs between the segments' policies). With 1 segment it is the same
    # computation as the chosen set's (a test checks it), so its 1-segment runs are _rs1's.
    geppo_logstd_rs_vt_kl3_sistd_std05_vf30_segadv:
      base: geppo_logstd_rs_vt_kl3_sistd_std05_vf30
      normalize_advantage: segment
    geppo_logstd_rs_vt_kl3_sistd_std05_vf30_minstd05:
      base: geppo_logstd_rs_vt_kl3_sistd_std05_vf30
      policy_kwargs: {min_std: 0.05}
    geppo_logstd_rs_vt_kl3_sistd_std05_vf30_minstd05_rs1:
      base: geppo_logstd_rs_vt_kl3_sistd_std05_vf30_minstd05
      replay_segments: 1
    # cb: the critic sees the behaviour policy, V(s, mu) with mu's mean and log-std as inputs (the authors' code fed
    # its critic the behaviour mean and std; issue 11's last lever of section 1 not tried before). With V-trace
    # (rho_bar = 1) each segment's targets have their own fixed point, the value of the policy min(mu_k, pi)
    # normalised, which one critic of s alone can only average over the segments (the shared critic's per-segment
    # bias that segadv removed only in the mean). With 1 segment the critic still sees mu (the policy before the
    # update), so its 1-segment runs are its own.
    geppo_logstd_rs_vt_kl3_sistd_std05_vf30_cb:
      base: geppo_logstd_rs_vt_kl3_sistd_std05_vf30
      policy_kwargs: {critic_sees_behaviour: true}
    geppo_logstd_rs_vt_kl3_sistd_std05_vf30_cb_rs1:
      base: geppo_logstd_rs_vt_kl3_sistd_std05_vf30_cb
      replay_segments: 1
    # std05 with the lower floor 0.05: at 1M steps (tuning1m, Hopper-v5 seed 101) std05's std sits at the 0.2
    # floor from 700k steps while its raw log-std drifts to -1.9..-2.3 (the floor is -1.61): the policy asks for
    # a std near 0.1-0.15 (RL-Zoo's PPO uses 0.135). At 300k steps the floor does not bind (the same computation
    # as std05), so this is a 1M-step candidate only.
    geppo_logstd_rs_vt_kl3_sistd_std05_minstd05:
      base: paper
      importance_weighting: clip
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false, std_init: 0.5, min_std: 0.05}
    geppo_logstd_rs_vt_kl3_sistd_mr_lr25:
      base: paper
      learning_rate: 0.025
      reset_momentum: true
      importance_weighting: clip
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false}
    # the ablation of geppo_logstd_rs_vt_kl3_sistd (the 1M leader; see `ablation11_geppo`)
    geppo_logstd_rs_kl3_sistd:  # without V-trace
      base: paper
      importance_weighting: clip
      advantage_estimator: gae
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false}
    geppo_logstd_vt_kl3_sistd:  # without reward scaling
      base: paper
      importance_weighting: clip
      advantage_estimator: vtrace
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false}
    geppo_logstd_rs_vt_sistd:  # K-FAC's KL clip at its default (0.01)
      base: paper
      importance_weighting: clip
      advantage_estimator: vtrace
      scale_rewards: true
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false}
    geppo_rs_vt_kl3_sistd:  # the paper's sigmoid bound of the std
      base: paper
      importance_weighting: clip
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {state_dependent_std: false}
    geppo_logstd_rs_vt_kl3_sistd_rs1:  # 1 segment (no replay)
      base: paper
      replay_segments: 1
      importance_weighting: clip
      advantage_estimator: vtrace
      scale_rewards: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false}
    trunc_logstd_rs_vt_kl3_sistd_mr:
      base: paper
      importance_weighting: truncated
      advantage_estimator: vtrace
      scale_rewards: true
      reset_momentum: true
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp, state_dependent_std: false}
    # beh = the barrier on KL(behaviour_k || pi) of every stored segment, radius kl_radius * (age + 1)
    trunc_logstd_rs_vt_kl3_beh:
      base: paper
      importance_weighting: truncated
      advantage_estimator: vtrace
      scale_rewards: true
      barrier_kl_states: behaviour
      kfac_kwargs: {kl_clip: 0.03}
      policy_kwargs: {std_parametrization: log_clamp}
    # The pre-registered evaluation (issue 28; docs/benchmarks/paper8_plan.md): the defaults (no `base`: these
    # override hyperparams/trpo_replay.yml's entry) minus one component at a time
    seg1: {replay_segments: 1}                      # no replay: the newest segment only
    seg5: {replay_segments: 5}                      # 5 segments instead of 3
    adamopt: {preconditioner: adam, kfac_kwargs: null}   # Adam instead of K-FAC (the defaults' step size, untuned)
    sdstd: {policy_kwargs: {state_dependent_std: true}}  # the std an output of the actor (the paper's), log_clamp, 0.5
    nobarrier: {barrier_coef: 0.0}                  # no KL barrier (with the defaults the same computation: the plan)
    # The trust region where it binds (the `barrier` suite, tuning seeds): a radius the steps reach, and a step size
    # large enough that the barrier, not K-FAC's clip, limits the step
    kr01: {kl_radius: 0.01}
    kr003: {kl_radius: 0.003}
    lr5_klc1: {learning_rate: 0.05, kfac_kwargs: {kl_clip: 1.0}}
    lr5_klc1_nobarrier: {learning_rate: 0.05, barrier_coef: 0.0, kfac_kwargs: {kl_clip: 1.0}}
    # K-FAC's clip from the exact Fisher-vector product instead of ACKTR's g^T d (issue 31, item 2)
    klexact: {kfac_kwargs: {kl_clip: 0.03, kl_clip_estimate: exact}}
    # K-FAC on the convolutions too (issue 31, item 4), and with the exact clip (item 2); MinAtar's entries.
    # convoff names the conv setting of every run until now (the CnnPolicy default when the screen began)
    convoff: {kfac_kwargs: {precondition_conv: false}}
    conv: {kfac_kwargs: {precondition_conv: true}}
    conv_klexact: {kfac_kwargs: {precondition_conv: true, kl_clip_estimate: exact}}

suites:
  core:
    description: TRPOReplay against SB3 PPO and sb3-contrib TRPO (RL-Zoo's tuned hyper-parameters) on three MuJoCo tasks
    n_timesteps: !!float 1e6
    seeds: [0, 1, 2, 3, 4]
    envs: [Hopper-v5, Walker2d-v5, HalfCheetah-v5]
    # trpo_replay is the constructor's defaults (hyperparams/trpo_replay.yml): the set chosen in `tuning1m`
    # (issue 11), geppo_logstd_rs_vt_kl3_sistd_std05_vf30; trpo_replay-geppo_logstd_rs_vt_kl3_sistd the set chosen
    # before it (the defaults until std05 and vf30 joined), trpo_replay-paper the paper's exact recipe
    # trpo_replay-geppo_logstd_rs_vt_kl3_sistd_std05_vf30_segadv: the defaults with the per-segment advantage
    # baseline, the lever `tuning_replay` chose (issue 11's second item), on the evaluation seeds; it lost to 1
    # segment on Hopper-v5 there (2447 against 3245), so the defaults stay
    algos:
      - trpo_replay
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd
      - trpo_replay-paper
      - ppo
      - trpo
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd_std05_vf30_segadv
    reference: trpo_replay

  replay:
    description: replay buffer of 3 policies against no replay (1 segment), with the paper's recipe and the chosen set
    n_timesteps: !!float 1e6
    seeds: [0, 1, 2, 3, 4]
    envs: [Hopper-v5, Walker2d-v5]
    # the paper's recipe (trpo_replay-rs3 is core's trpo_replay-paper), then the defaults, the set chosen in
    # `tuning1m` (its 3 segments are core's trpo_replay runs), then the set chosen before it (its 3 segments are
    # core's trpo_replay-geppo_logstd_rs_vt_kl3_sistd)
    algos:
      - trpo_replay-rs3
      - trpo_replay-rs1
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd_std05_vf30
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd_std05_vf30_rs1
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd_rs1
      # the defaults with the per-segment advantage baseline (its 3 segments are core's runs of the label; with 1
      # segment it is the same computation as trpo_replay-geppo_logstd_rs_vt_kl3_sistd_std05_vf30_rs1)
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd_std05_vf30_segadv
    reference: trpo_replay-geppo_logstd_rs_vt_kl3_sistd_std05_vf30

  ddpg:
    description: TRPOReplay (the paper's recipe) against SB3 DDPG (RL-Zoo's tuned hyper-parameters) at a 300k-step budget
    n_timesteps: !!float 3e5
    seeds: [0, 1, 2]
    envs: [Hopper-v5, Walker2d-v5]
    algos: [trpo_replay-paper, ddpg]

  ablations:
    description: the paper's other ablations of TRPOReplay (5 segments, state-independent std, Adam, no barrier)
    n_timesteps: !!float 1e6
    seeds: [0, 1, 2]
    envs: [Hopper-v5, Walker2d-v5]
    algos: [trpo_replay-paper, trpo_replay-rs5, trpo_replay-state_independent_std, trpo_replay-adam, trpo_replay-no_barrier]
    reference: trpo_replay-paper

  tuning:
    description: >-
      screening of the off-policy corrections of TRPOReplay (issue 11) at 300k steps on tuning seeds only
      (>= 100; the evaluation seeds 0-4 are not used here)
    n_timesteps: !!float 3e5
    seeds: [101, 102]
    envs: [Hopper-v5, Walker2d-v5, HalfCheetah-v5]
    # Only what was run (or is queued): planned variants that never ran are not listed. Dropped unrun when GePPO's
    # clipping won at 1M: trunc, trunc_logstd, trunc_logstd_rs, trunc_logstd_rs_vt_mr, trunc_logstd_rs_kl3_sistd
    # and the truncated-weights set with mr, rs1, lin, minstd05, beh, lr3_kl10, rs5, 2envs, lr2, vf30,
    # geppo_logstd_rs_vt; n500_rs1 once n500 lost (0.65); lr2_ent01 once ent01 lost Walker2d-v5 (0.45). Inert at 300k steps (the same computation as the chosen
    # set's runs, see docs/research.md): the chosen set with minstd05, left out (its std never falls below 0.46
    # there), and with beh, kept with its one run (Hopper-v5 seed 101 logs the same values at every iteration).
    algos:
      - trpo_replay-trunc_logstd_rs_vt
      - trpo_replay-trunc_logstd_rs_vt_kl3
      - trpo_replay-paper
      - trpo_replay-trunc_logstd_rs_vt_lr3_kl3
      - trpo_replay-trunc_logstd_rs_vt_kl3_sistd
      - trpo_replay-trunc_logstd_rs_vt_kl3_sistd_rs1
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd
      - trpo_replay-trunc_logstd_rs_vt_kl3_sistd_lin
      - trpo_replay-logstd_rs_vt_kl3_sistd
      - trpo_replay-geppo_logstd_rs_vt_kl3
      - trpo_replay-ratio_logstd_rs_vt_kl3_sistd
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd_ess90
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd_lr2
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd_vf30
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd_clip4
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd_mr
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd_beh
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd_2envs
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd_n500
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd_akl2
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd_ent01
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd_std05
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd_mr_lr25
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd_std05_vf30
    reference: trpo_replay-paper

  ablation11_geppo:
    description: >-
      the 1M leader geppo_logstd_rs_vt_kl3_sistd minus one change at a time (300k steps, tuning seeds; runs that
      are the same computation as a `tuning` run are copied from it)
    n_timesteps: !!float 3e5
    seeds: [101, 102]
    envs: [Hopper-v5, Walker2d-v5, HalfCheetah-v5]
    algos:
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd      # the candidate
      - trpo_replay-trunc_logstd_rs_vt_kl3_sistd      # truncated weights instead of GePPO's clipping
      - trpo_replay-logstd_rs_vt_kl3_sistd            # - any importance weighting
      - trpo_replay-geppo_logstd_rs_kl3_sistd         # - V-trace (GAE targets and advantages)
      - trpo_replay-geppo_logstd_vt_kl3_sistd         # - reward scaling
      - trpo_replay-geppo_logstd_rs_vt_sistd          # - K-FAC KL clip 0.03 (back to 0.01)
      - trpo_replay-geppo_rs_vt_kl3_sistd             # - log-clamp std (the paper's sigmoid bound)
      - trpo_replay-geppo_logstd_rs_vt_kl3            # - state-independent std (the paper's state-dependent one)
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd_rs1  # - replay (1 segment)
      - trpo_replay-paper                             # everything removed
    reference: trpo_replay-geppo_logstd_rs_vt_kl3_sistd

  tuning1m:
    description: >-
      the best screened candidates at 1M steps on 3 tuning seeds (>= 100); the one set chosen here is the one
      run on the evaluation seeds
    n_timesteps: !!float 1e6
    seeds: [101, 102, 103]
    envs: [Hopper-v5, Walker2d-v5, HalfCheetah-v5]
    algos:
      # the best of the 300k screen (mean over its 6 runs of return / yardstick); the paper's set at 1M is in
      # `core` (evaluation seeds), so it is not rerun here, and the state-dependent std lost the screen on Walker2d
      - trpo_replay-trunc_logstd_rs_vt_kl3_sistd
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd
      # third: level with the two in the screen's mean (1.00 against 1.01 and 0.97), and its step size decays
      # over the whole budget, so 300k steps say little about it at 1M (added after the sweep of the two began)
      - trpo_replay-trunc_logstd_rs_vt_kl3_sistd_lin
      # the first screened lever above the chosen set (mean ratio 1.07): a third of the critic's minibatch steps,
      # also 0.3x the critic's cost per iteration (issue 13)
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd_vf30
      # the best screened lever (1.31, ahead on all three tasks): the initial std 0.5 instead of 1.0
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd_std05
      # its floor binds at 1M (see the variant): the same with min_std 0.05
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd_std05_minstd05
      # the two together (added after their 1M runs began)
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd_std05_vf30
    reference: trpo_replay-trunc_logstd_rs_vt_kl3_sistd

  tuning_replay:
    description: >-
      levers that could make 3 segments beat 1 with the chosen set (issue 11's second item), each with 3 and 1
      segments, at 1M steps on 3 tuning seeds (>= 100)
    # The rule, written when 4 of the lever runs were in (Hopper-v5 seed 101 of lin and lin_rs1): a lever
    # replaces the defaults only if, on these seeds, (a) its 3 segments beat its 1 segment on Hopper-v5 and
    # Walker2d-v5, (b) its 3-segment mean ratio to the chosen set's over the two tasks is above 1.05, and (c) on
    # HalfCheetah-v5 (3 runs, only for a lever that passes (a) and (b)) it keeps at least 0.9 of the chosen set's
    # mean. The best such lever then runs on the evaluation seeds; none: the defaults stay.
    n_timesteps: !!float 1e6
    seeds: [101, 102, 103]
    envs: [Hopper-v5, Walker2d-v5]
    algos:
      # the chosen set (its 3-segment runs are tuning1m's geppo_logstd_rs_vt_kl3_sistd_std05_vf30) and without replay
      # (HalfCheetah-v5 only for the chosen set, copies of tuning1m's, and for the levers that could pass (a) and (b))
      - {algo: trpo_replay, variant: geppo_logstd_rs_vt_kl3_sistd_std05_vf30, envs: [Hopper-v5, Walker2d-v5, HalfCheetah-v5]}
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd_std05_vf30_rs1
      # lin failed (a) on Hopper-v5 (3514 against its 1 segment's 3556), so its Walker2d-v5 runs stopped after
      # seeds 101 (both) and 102 (3 segments), and it has no HalfCheetah-v5 runs
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd_std05_vf30_lin
      - trpo_replay-geppo_logstd_rs_vt_kl3_sistd_std05_vf30_lin_rs1
      # (added after the sweep began; its 1-segment runs are _rs1's, the same computation). minstd05 and
      # minstd05_rs1 were dropped unrun: segadv passed (a) and (b) first, and the runs went to its checks
      - {algo: trpo_replay, variant: geppo_logstd_rs_vt_kl3_sistd_std05_vf30_segadv, envs: [Hopper-v5, Walker2d-v5, HalfCheetah-v5]}
      # (added after segadv lost on the evaluation seeds, with the rule above unchanged and written before its first
      # run; Hopper-v5 first, Walker2d-v5 only if it passes (a) there, HalfCheetah-v5 only if it passes (a) and (b)).
      # cb failed (a) on Hopper-v5 (3218 against its 1 segment's 3497), so it has no Walker2d-v5 or HalfCheetah-v5 runs
      - {algo: trpo_replay, variant: geppo_logstd_rs_vt_kl3_sistd_std05_vf30_cb, envs: [Hopper-v5]}
      - {algo: trpo_replay, variant: geppo_logstd_rs_vt_kl3_sistd_std05_vf30_cb_rs1, envs: [Hopper-v5]}
    reference: trpo_replay-geppo_logstd_rs_vt_kl3_sistd_std05_vf30

  pixels:
    description: >-
      TRPOReplay's CnnPolicy on two MinAtar games (10x10 images, discrete actions; the `minatar` extra) against
      RL-Zoo's tuned Atari settings of PPO and A2C and sb3-contrib TRPO's defaults (the zoo has no TRPO Atari
      entry), all with MinAtar's wrapper and network
    n_timesteps: !!float 5e5
    # seed 2 added by issue 31 for every algorithm. trpo_replay is the MinAtar entry of hyperparams/trpo_replay.yml,
    # with conv K-FAC on since pixels_screen chose it; trpo_replay-convoff the entry with it off, as it was when
    # seeds 0 and 1 ran (those runs were labelled trpo_replay then; trpo_replay-convoff's are copies of them: the
    # same training key)
    seeds: [0, 1, 2]
    envs: [MinAtar/Breakout-v1, MinAtar/SpaceInvaders-v1]
    algos: [trpo_replay, trpo_replay-convoff, ppo, a2c, trpo]
    eval_freq: 25000

  # The pre-registered evaluation of issue 28 (docs/benchmarks/paper8_plan.md, frozen at the tag eval-1): seeds
  # 10-14 were never used; nothing is chosen on them
  paper8:
    description: >-
      the frozen defaults on the paper's eight MuJoCo tasks (Gymnasium -v5) against RL-Zoo PPO and TRPO, and the
      defaults without replay (1 segment), on fresh seeds (pre-registered, docs/benchmarks/paper8_plan.md).
      The plan's statistics and verdicts are in paper8_evaluation.md (docs/benchmarks/paper8/evaluate.py); what this
      suite's standard report adds is exploratory (its late return includes the evaluation at 60% of the budget, the
      plan's starts after it)
    n_timesteps: !!float 1e6
    seeds: [10, 11, 12]
    seeds_by_env:
      Hopper-v5: [10, 11, 12, 13, 14]
      Walker2d-v5: [10, 11, 12, 13, 14]
      HalfCheetah-v5: [10, 11, 12, 13, 14]
    envs: [Hopper-v5, Walker2d-v5, HalfCheetah-v5, Ant-v5, Humanoid-v5, HumanoidStandup-v5, Reacher-v5, Pusher-v5]
    # a task RL-Zoo has no entry for (PPO: Pusher; TRPO: HumanoidStandup, Reacher, Pusher) gets the zoo's MuJoCo
    # defaults, its `&mujoco-defaults` anchor, which is the Ant-v4 entry of ppo.yml and of trpo.yml
    zoo_fallback_entry: Ant-v4
    algos: [trpo_replay, trpo_replay-seg1, ppo, trpo]
    reference: trpo_replay

  components:
    description: >-
      the frozen defaults minus one component at a time on the three core tasks, fresh seeds (pre-registered,
      docs/benchmarks/paper8_plan.md; the defaults' runs are trained here, on the machine of the rest of their
      (task, seed) group, not copied from paper8's: the plan's amendment of 2026-12-25).
      The plan's statistics and verdicts are in paper8_evaluation.md (docs/benchmarks/paper8/evaluate.py); what this
      suite's standard report adds is exploratory (its late return includes the evaluation at 60% of the budget, the
      plan's starts after it)
    n_timesteps: !!float 1e6
    seeds: [10, 11, 12]
    envs: [Hopper-v5, Walker2d-v5, HalfCheetah-v5]
    algos: [trpo_replay, trpo_replay-adamopt, trpo_replay-seg5, trpo_replay-sdstd]
    reference: trpo_replay

  barrier:
    description: >-
      the KL barrier where it binds (a smaller radius; a larger step with K-FAC's clip out of the way, with and
      without the barrier), 300k steps on tuning seeds (pre-registered, docs/benchmarks/paper8_plan.md).
      The plan's statistics and verdicts are in paper8_evaluation.md (docs/benchmarks/paper8/evaluate.py); what this
      suite's standard report adds is exploratory (its late return includes the evaluation at 60% of the budget, the
      plan's starts after it)
    n_timesteps: !!float 3e5
    seeds: [101, 102]
    envs: [Hopper-v5, Walker2d-v5, HalfCheetah-v5]
    algos: [trpo_replay, trpo_replay-kr01, trpo_replay-kr003, trpo_replay-lr5_klc1, trpo_replay-lr5_klc1_nobarrier]
    reference: trpo_replay

  # Issue 31's MuJoCo screen of the exact clip. The rule, written before its first run (2026-12-25): if the clip
  # never binds in the klexact runs (docs/benchmarks/kl_clip_exact/binds.py: no iteration with a step scale below
  # 1), the two settings take the same steps and the exact one, which costs 1.27x per train() on Hopper
  # (kl_clip_exact/cost.txt), stays off for MuJoCo. Otherwise, per task, the metric is the mean over the seeds of
  # train_return_last_100k (as in pixels_screen), and the exact clip is recommended for MuJoCo only if its metric
  # is at least 1.05x the defaults' on 2 of the 3 tasks and at least 0.95x on the third. The MuJoCo defaults are
  # frozen by the evaluation (issue 28), so a recommendation waits for it. Run in a slot of a session where no
  # further sweep group was started, not beside the sweeps (so it does not slow them).
  kl_clip_exact:
    description: >-
      K-FAC's KL clip from the exact Fisher (kl_clip_estimate exact) against ACKTR's estimate, at the defaults,
      300k steps on tuning seeds (issue 31; never beside the evaluation's sweeps)
    n_timesteps: !!float 3e5
    seeds: [101, 102]
    envs: [Hopper-v5, Walker2d-v5, HalfCheetah-v5]
    algos: [trpo_replay, trpo_replay-klexact]
    reference: trpo_replay

  # Issue 31's MinAtar screen. The rule, written before its first run: per game, the metric is the mean over the
  # seeds of the mean training episode return over the last 100k steps (summary.json's train_return_last_100k:
  # hundreds of episodes or more, where the final evaluation has 10). Conv K-FAC (trpo_replay-conv) becomes
  # CnnPolicy's default only if its metric is at least 0.95x conv off's (trpo_replay-convoff, the default when the
  # screen began) on both games ("at least level" for a 2-seed screen). The exact clip (conv_klexact) costs more
  # per iteration, so it becomes the default for images only if it pays: at least 1.05x trpo_replay-conv's metric
  # on both games. Either way the `pixels` suite then
  # reruns on seeds 0-2 with the defaults that result. The logit gaps (train/logit_gap_max in progress.csv) of
  # these runs say whether a few states' logits run away (item 3). (convoff was first labelled trpo_replay, the
  # entry as it is; its first run, Breakout seed 100, finished under that label and is reused: the same training key.)
  pixels_screen:
    description: >-
      conv K-FAC on vs off, and the exact KL clip, for TRPOReplay's CnnPolicy on two MinAtar games, a 200k-step
      screen on tuning seeds (issue 31)
    n_timesteps: !!float 2e5
    seeds: [100, 101]
    envs: [MinAtar/Breakout-v1, MinAtar/SpaceInvaders-v1]
    algos: [trpo_replay-convoff, trpo_replay-conv, trpo_replay-conv_klexact]
    eval_freq: 25000
    reference: trpo_replay-convoff

  smoke:
    description: a quick check of the whole pipeline (a few thousand steps; the numbers mean nothing)
    n_timesteps: 3000
    seeds: [0]
    envs: [Pendulum-v1, CartPole-v1]
    algos: [trpo_replay, ppo, trpo]
    eval_freq: 1000
    n_eval_episodes: 2
    n_final_eval_episodes: 3
