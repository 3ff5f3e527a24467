# PPO on the RLBasics envs, in rl-zoo3's format. gamma is each env's textbook discount (the
# exact truth uses it). "lin_X" decays linearly from X to 0 over n_timesteps.
# Measured against the exact optimum: README, "SB3 against the exact optimum".
RLBasics/GridWorld-v0:
  n_timesteps: !!float 60000
  policy: 'MlpPolicy'
  gamma: 0.9
  n_envs: 16
  policy_kwargs: "dict(net_arch=[64, 64])"
  learning_rate: lin_0.001
  n_steps: 64
  batch_size: 256
  n_epochs: 10
  gae_lambda: 0.95
  ent_coef: 0.01
  clip_range: 0.2

RLBasics/CliffRoom-v0:
  n_timesteps: !!float 30000
  policy: 'MlpPolicy'
  gamma: 1.0
  n_envs: 16
  policy_kwargs: "dict(net_arch=[])"
  learning_rate: lin_0.01
  n_steps: 64
  batch_size: 256
  n_epochs: 10
  gae_lambda: 0.95
  ent_coef: 0.0
  clip_range: 0.2

RLBasics/RecyclingRobot-v0:
  n_timesteps: !!float 60000
  policy: 'MlpPolicy'
  gamma: 0.9
  n_envs: 16
  policy_kwargs: "dict(net_arch=[])"
  learning_rate: lin_0.01
  n_steps: 64
  batch_size: 256
  n_epochs: 10
  gae_lambda: 0.95
  ent_coef: 0.0
  clip_range: 0.2

# The hardest: the smallest gap between best and second-best Q* is 0.018 (states 5, 9,
# 10), and state 9 is rarely visited once the policy is good. Worse, under the policies on
# the way "Up" is the better action in 9 (exact Q^π: −0.42 at the start, −0.08 at 30k), so
# π(Up|9) is 0.94 by the time the sign turns (+0.017 at the optimum). Exploring starts keep
# the critic accurate in states 8-10 (value error 0.05 against 0.34 at 200k), the entropy
# bonus keeps state 9 from collapsing, one-step-ish advantages (gae_lambda 0.8) cut the noise.
# Issue 20 (seeds 0-4, this wrapper): optimal from 200k, 250k, 461k, 200k, 250k of 500k
# (median 250k); with a scratch wrapper's other random starts, from 120k, 240k, 300k, 120k,
# 190k. The entry before (1M, 16 x 256, 20 epochs, gae_lambda 1, no bonus, no exploring
# starts): 1 of 5 in the deep sweep; with exploring starts: from 180k/200k (seeds 0, 1). At
# 200k every setting tried failed seed 1 in state 9 (gae_lambda 0-1, ent_coef 0-0.03,
# lin_0.005, clip 0.1/0.05, 64 envs, SGD lin_0.2-1.0); at 300k seed 1 still fails.
# SB3's defaults at 500k: seed 0 not optimal (state 9).
RLBasics/RobotRoom-v0:
  n_timesteps: !!float 500000
  policy: 'MlpPolicy'
  gamma: 1.0
  n_envs: 32
  env_wrapper:
    - baselines.wrappers.ExploringStarts
  policy_kwargs: "dict(net_arch=[])"
  learning_rate: lin_0.02
  n_steps: 128
  batch_size: 1024
  n_epochs: 10
  gae_lambda: 0.8
  ent_coef: 0.02
  clip_range: 0.2

# The 10-armed bandit: one fresh agent per task, 1000 pulls each (the testbed's), γ = 0. A
# linear softmax policy on the constant observation is the gradient bandit with a learned
# baseline (the critic); short rollouts let it improve 50 times in 1000 pulls.
RLBasics/KArmedBandit-v0:
  n_timesteps: 1000
  policy: 'MlpPolicy'
  gamma: 0.0
  n_envs: 1
  policy_kwargs: "dict(net_arch=[])"
  learning_rate: 0.05
  n_steps: 20
  batch_size: 20
  n_epochs: 10
  gae_lambda: 1.0
  ent_coef: 0.0

# Deck 001's LQ system: the actor is linear (pi=[]), so its mean action *is* a control law
# u = θ1 x + θ2 and is judged exactly; the critic needs a hidden layer for the quadratic V.
# Costs reach 10^3 per step early on, so SB3's gradient clipping (max_grad_norm 0.5) stalls
# the actor; it is switched off. Measured (J*/J, exact, 200k steps): seeds 0/1/2 =
# 0.9995 / 0.9892 / 0.9942; with batch 500, ent_coef 0.02 and 150k steps they were
# 0.9968 / 0.9994 / 0.9656, and the entry before that (100k, clipping on, log_std_init -1,
# clip 0.2, λ 0.95, 10 epochs) gave 0.9668 on seed 0.
RLBasics/LinearQuadratic-v0:
  n_timesteps: !!float 200000
  policy: 'MlpPolicy'
  gamma: 1.0
  n_envs: 8
  policy_kwargs: "dict(net_arch=dict(pi=[], vf=[64, 64]), log_std_init=0.0)"
  learning_rate: lin_0.03
  n_steps: 250
  batch_size: 1000
  n_epochs: 20
  gae_lambda: 1.0
  ent_coef: 0.03
  clip_range: lin_0.3
  max_grad_norm: !!float 1e9

# Géron's MDP: maskable-ppo.yml's entry for plain PPO, which samples all three actions
# everywhere (s1's a1 and s2's a0, a2 do what an available action of that state does; the
# greedy policy is judged on the available actions, the stochastic one as the env executes
# it). Tuned at γ = 0.95 (--gamma 0.95, or env_kwargs gamma = 0.95 with this gamma replaced:
# sweeps/deep.toml), where the optimal policy goes through the fire in s1; what gets PPO
# there is maskable-ppo.yml's list (20-step truncated episodes, one-step advantages, clip
# 0.1, a small entropy bonus in reward units, a constant step size). Measured, seeds 0-4:
# optimal at 100k in 5 of 5 at γ = 0.95, held from 100k (the last evaluation only: at
# P(fire in s1) 0.73; run on to 150k, seed 0 holds from 99k), 56k, 78k, 72k and 80k, the
# stochastic policies within 0.4% of the optimum; at γ = 0.9 in 5 of 5, from 14k, 12k, 14k,
# 14k and 16k (s1's "stay" split over a0 and its stand-in a1). SB3's defaults (one env,
# 2048-step rollouts, 100k steps): 0 of 5 at γ = 0.95 (all stay put in s1, P(fire)
# 0.0002-0.08), 1 of 5 at 0.9 (seed 3 from 48k; the others' stochastic scores 0.918-0.989).
RLBasics/ThreeStateMDP-v0:
  n_timesteps: !!float 100000
  policy: 'MlpPolicy'
  gamma: 0.9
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
