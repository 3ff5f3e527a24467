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
# Carlo advantages (gae_lambda 1: the return is the game's result). Under a random
# continuation the centre is the better opening (0.693 against the corner's 0.607), so PPO
# first learns the centre; the corner is better only once the replies after it are nearly
# perfect. What gets it there: 32 envs (rollouts of 8,192 steps, so each update moves the
# empty board's preferences by one clipped step while the rarely reached positions get 4x
# the data of 8 envs), a large step size annealed to 0 (lin_0.2) with 20 epochs, and 600k
# steps. Measured, seeds 0-4: greedy P(win) exactly 191/192, optimal in every position its
# own play reaches, in 4 of 5 (held from 528k, 420k, 456k and 468k; about 5 minutes a
# seed on a free core); seed 3 opens in the centre (95/96). reached_optimum stays False:
# it asks for the optimal move in all 2,423 positions, most of which this play never
# reaches. At 400k: 3 of 5 (seeds 2 and 3 not). Not better (seed 0, 200k): 8 envs with
# lin_0.03 (the old entry: 95/96 from the centre on seeds 0 and 1), lin_0.1/lin_0.2 with
# 20 epochs (379/384), entropy schedules decaying from 0.05-0.2 to 0 by 50-100% of the run
# (all open in the centre: any entropy bonus favours it), constant ent_coef 0.003-0.1,
# clip 0.05, 3 epochs, SGD; 64 envs at 400k: 2 of 4.
RLBasics/TicTacToe-v0:
  n_timesteps: !!float 600000
  policy: 'MlpPolicy'
  n_envs: 32
  policy_kwargs: "dict(net_arch=[])"
  learning_rate: lin_0.2
  n_steps: 256
  batch_size: 512
  n_epochs: 20
  gae_lambda: 1.0
  ent_coef: 0.0
