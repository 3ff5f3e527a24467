# sb3-contrib's MaskablePPO (rl-zoo3: ppo_mask) on the RLBasics envs whose action sets
# depend on the state, in rl-zoo3's format. It samples from, and compare reads it out on,
# the available actions only (the env's action_masks()). "lin_X" decays linearly from X to
# 0 over n_timesteps. Measured against the exact optimum: docs/guides/sb3.md.

# Géron's MDP, tuned at γ = 0.95 (--gamma 0.95, or env_kwargs gamma = 0.95 in a sweep),
# where the optimal policy goes through the fire in s1 (Q* 1.1798 against 1.1208 for
# staying put). No gamma here: compare sets the one the truth uses (rl-zoo3 users add
# gamma: 0.95). Going through the fire beats staying only once s0 plays a0 with
# probability > 0.965 (exact, for a policy that stays in s1), so PPO first learns to stay
# in s1 and must unlearn it, and often locks on staying (P(stay) 0.999+). What gets it
# out:
# - episodes cut at 20 steps (truncated, so bootstrapped by the critic: the MDP is
#   unchanged) restart from the uniform start more often, so s0 is sampled and sharpened
#   sooner than in the 200-step episodes, where s1's self-loop fills the rollouts;
# - one-step advantages (gae_lambda 0): s1's moves are deterministic, so with the critic
#   they are nearly noise-free, where Monte Carlo returns carry s0's and s2's noise;
# - a small clip range (0.1): each update can make "stay" only a little likelier, so s1
#   does not lock while s0 is still stochastic;
# - a small entropy bonus in reward units (advantages not normalised, rewards x 0.02)
#   and a constant step size, so s1 can move back.
# Measured, γ = 0.95, seeds 0-4: optimal at 100k in 5 of 5 (held from 74k, 56k, 76k,
# 72k, 72k). The same entry with clip 0.3 and gae_lambda 0.95 at 60k: 3 of 5; with clip
# 0.15, gae_lambda 0: 4 of 5 (seed 2 stays put). Not better, on 1-3 seeds each: Adam
# (lr 0.01-0.05, annealed) or SGD (lr 0.2-4), ent_coef 0-0.004, 5-step episodes,
# normalised advantages, 16 envs, 150k-250k steps. At γ = 0.9 (the env's own: stay put
# in s1) this entry is optimal from 14k (seed 0) and 12k (seed 1) steps.
RLBasics/ThreeStateMDP-v0:
  n_timesteps: !!float 100000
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
  gae_lambda: 0.0
  clip_range: 0.1
  ent_coef: 0.001
  normalize_advantage: false

# Tic-tac-toe against the random opponent (γ = 1; the exact optimum wins 191/192, opening
# in a corner; the centre wins 95/96). A table (net_arch=[]) of move preferences, Monte
# Carlo advantages (gae_lambda 1: the return is the game's result). Not at the optimum:
# measured at 200k steps, seeds 0 and 1 both open in the centre and then play optimally in
# 99% of the positions they reach (greedy P(win) 95/96, normalised score 0.9873; their
# stochastic policies win 0.984); the issue's 16k steps gave 0.904. The corner's
# edge over the centre, 1/192, is what PPO does not resolve here. Not better (seed 0):
# lin_0.01 over 100k (P(win) 0.984), clip 0.1 with a constant step size (95/96 again),
# plus an entropy bonus (0.987), SGD (0.958).
RLBasics/TicTacToe-v0:
  n_timesteps: !!float 200000
  policy: 'MlpPolicy'
  n_envs: 8
  policy_kwargs: "dict(net_arch=[])"
  learning_rate: lin_0.03
  n_steps: 256
  batch_size: 512
  n_epochs: 10
  gae_lambda: 1.0
  ent_coef: 0.0
