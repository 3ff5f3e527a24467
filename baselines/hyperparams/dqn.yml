# DQN on the RLBasics envs, in rl-zoo3's format. gamma is each env's textbook discount (the
# exact truth uses it). "lin_X" decays linearly from X to 0 over n_timesteps.
# Measured against the exact optimum: README, "SB3 against the exact optimum".
RLBasics/GridWorld-v0:
  n_timesteps: !!float 15000
  policy: 'MlpPolicy'
  gamma: 0.9
  policy_kwargs: "dict(net_arch=[64])"
  learning_rate: lin_0.003
  buffer_size: 15000
  learning_starts: 1000
  batch_size: 128
  train_freq: 1
  gradient_steps: 1
  target_update_interval: 250
  exploration_fraction: 0.5
  exploration_final_eps: 0.2

RLBasics/CliffRoom-v0:
  n_timesteps: !!float 6000
  policy: 'MlpPolicy'
  gamma: 1.0
  policy_kwargs: "dict(net_arch=[])"
  learning_rate: lin_0.01
  buffer_size: 6000
  learning_starts: 1000
  batch_size: 128
  train_freq: 1
  gradient_steps: 1
  target_update_interval: 250
  exploration_fraction: 0.5
  exploration_final_eps: 0.2

RLBasics/RecyclingRobot-v0:
  n_timesteps: !!float 5000
  policy: 'MlpPolicy'
  gamma: 0.9
  policy_kwargs: "dict(net_arch=[])"
  learning_rate: lin_0.01
  buffer_size: 5000
  learning_starts: 1000
  batch_size: 128
  train_freq: 1
  gradient_steps: 1
  target_update_interval: 250
  exploration_fraction: 0.5
  exploration_final_eps: 0.2

# SB3's DQN fits Q with the Huber loss; next to the pit, TD errors exceed its threshold of
# 1 and the fixed point it settles at ranks state 9's actions wrongly (the smallest gap
# there is 0.019). Rewards scaled by 0.25 keep the errors in the quadratic part: the
# optimal policy is the same, and compare divides Q by 0.25 to judge it in the room's units.
# Behaviour is uniformly random throughout (off-policy Q-learning from random data).
RLBasics/RobotRoom-v0:
  n_timesteps: !!float 200000
  policy: 'MlpPolicy'
  gamma: 1.0
  env_wrapper:
    - baselines.wrappers.ScaleReward:
        scale: 0.25
  policy_kwargs: "dict(net_arch=[])"
  learning_rate: lin_0.005
  buffer_size: 200000
  learning_starts: 1000
  batch_size: 1024
  train_freq: 4
  gradient_steps: 1
  target_update_interval: 1000
  exploration_initial_eps: 1.0
  exploration_final_eps: 1.0

# The 10-armed bandit: one fresh agent per task, 1000 pulls each (the testbed's), γ = 0 (a
# pull's value is its reward). A linear Q on the constant observation is a table of arm
# values learned by Adam; ε decays from 1 to 0.05 over the first 100 pulls.
RLBasics/KArmedBandit-v0:
  n_timesteps: 1000
  policy: 'MlpPolicy'
  gamma: 0.0
  policy_kwargs: "dict(net_arch=[])"
  learning_rate: 0.02
  learning_starts: 10
  train_freq: 1
  batch_size: 64
  target_update_interval: 1
  exploration_fraction: 0.1
  exploration_final_eps: 0.05

# Géron's MDP: a linear Q on the one-hot state is a table. Rewards reach ±50 (q* up to 50):
# trained on rewards x 0.02 (Q̂ divided back before judging); unscaled, Q̂ overestimates by 70.
RLBasics/ThreeStateMDP-v0:
  n_timesteps: !!float 10000
  policy: 'MlpPolicy'
  gamma: 0.9
  env_wrapper:
    - baselines.wrappers.ScaleReward:
        scale: 0.02
  policy_kwargs: "dict(net_arch=[])"
  learning_rate: lin_0.02
  buffer_size: 10000
  learning_starts: 500
  batch_size: 64
  train_freq: 1
  gradient_steps: 1
  target_update_interval: 100
  exploration_fraction: 0.5
  exploration_final_eps: 0.2
