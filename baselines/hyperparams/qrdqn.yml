# sb3-contrib's QR-DQN on the RLBasics envs, in rl-zoo3's format. compare reads its Q̂ as
# the mean of its quantiles (what it acts greedily on) and judges it like DQN's. "lin_X"
# decays linearly from X to 0 over n_timesteps. Measured against the exact optimum:
# docs/guides/sb3.md.

# Géron's MDP: DQN's entry as it was before issue 20 (10k steps; a linear Q on the one-hot
# state, rewards x 0.02) with 25 quantiles. No gamma here: compare sets the one the truth
# uses (rl-zoo3 users add it).
# Measured at γ = 0.9 (the env's own): optimal from 6.5k (seed 0) and 1k (seed 1) steps.
# At γ = 0.95 it is not: Q̂ underestimates going through the fire in s1 by 3-5 (Q*
# 1.1798, a gap of 0.059 to staying put), at 10k steps (seeds 0-1) and at 40k with
# uniformly random behaviour and lin_0.01 (seed 0).
RLBasics/ThreeStateMDP-v0:
  n_timesteps: !!float 10000
  policy: 'MlpPolicy'
  env_wrapper:
    - baselines.wrappers.ScaleReward:
        scale: 0.02
  policy_kwargs: "dict(net_arch=[], n_quantiles=25)"
  learning_rate: lin_0.02
  buffer_size: 10000
  learning_starts: 500
  batch_size: 64
  train_freq: 1
  gradient_steps: 1
  target_update_interval: 100
  exploration_fraction: 0.5
  exploration_final_eps: 0.2
