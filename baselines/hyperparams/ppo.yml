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
# 10), and state 9 is rarely visited once the policy is good. Long rollouts, Monte Carlo
# advantages (gae_lambda 1) and a learning rate annealed to 0 get every state right.
RLBasics/RobotRoom-v0:
  n_timesteps: !!float 1000000
  policy: 'MlpPolicy'
  gamma: 1.0
  n_envs: 16
  policy_kwargs: "dict(net_arch=[])"
  learning_rate: lin_0.02
  n_steps: 256
  batch_size: 1024
  n_epochs: 20
  gae_lambda: 1.0
  ent_coef: 0.0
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
