# sb3-contrib's MaskablePPO (rl-zoo3: ppo_mask) on the RLBasics envs whose action sets
# depend on the state, in rl-zoo3's format. It samples from, and compare reads it out on,
# the available actions only (the env's action_masks()). "lin_X" decays linearly from X to
# 0 over n_timesteps. Measured against the exact optimum: docs/guides/sb3.md.

# Géron's MDP at γ = 0.95 (--gamma 0.95, or env_kwargs gamma = 0.95 in a sweep), where the
# optimal policy goes through the fire in s1 (Q* 1.1798 against 1.1208 for staying put).
# No gamma here: compare sets the one the truth uses (rl-zoo3 users add gamma: 0.95).
# Going through the fire beats staying only once s0 plays a0 with probability > 0.965, so
# PPO first learns to stay in s1 and must unlearn it. Episodes cut at 20 steps (truncated,
# bootstrapped by the critic: the MDP is unchanged) restart from the uniform start more
# often, so s0 is sampled and sharpened sooner; a small entropy bonus in reward units
# (advantages not normalised, rewards x 0.02) keeps s1 from locking on "stay".
RLBasics/ThreeStateMDP-v0:
  n_timesteps: !!float 60000
  policy: 'MlpPolicy'
  n_envs: 8
  env_wrapper:
    - gymnasium.wrappers.TimeLimit:
        max_episode_steps: 20
    - baselines.wrappers.ScaleReward:
        scale: 0.02
  policy_kwargs: "dict(net_arch=[])"
  learning_rate: 0.05
  n_steps: 64
  batch_size: 256
  n_epochs: 10
  gae_lambda: 0.95
  clip_range: 0.3
  ent_coef: 0.001
  normalize_advantage: false
