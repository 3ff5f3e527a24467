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
# Behaviour is uniformly random throughout (off-policy Q-learning from random data), from
# exploring starts (every episode begins in a uniformly random non-terminal state: the
# data covers states 8-10 evenly), with a small step size and frequent target copies.
# Issue 20 (seeds 0-4, this wrapper): optimal from 57.6k, 48k, 31.2k, 44.4k, 37.2k of 60k
# (median 44.4k); with a scratch wrapper's other random starts, from 46.8k, 48k, 32.4k,
# 44.4k, 33.6k. The entry before (lin_0.005, target every 1000, no exploring starts, 200k): from
# 180k-196k. Did not help (seeds 0-1): lin_0.005/0.002/0.001 at 100k (from 74k-100k: the
# step size is the noise floor); without exploring starts at 60k, lin_0.001 with targets
# every 250 or 500 and lin_0.0005 every 250 (1 of 2 each: state 9); SGD lin_1.0/2.0 (2 of 2,
# only from 50.4k-57.6k); exploring starts with lin_0.005 at 100k (no change). SB3's
# defaults at 60k: 0 of 5 (states 8 and 9).
RLBasics/RobotRoom-v0:
  n_timesteps: !!float 60000
  policy: 'MlpPolicy'
  gamma: 1.0
  env_wrapper:
    - baselines.wrappers.ExploringStarts
    - baselines.wrappers.ScaleReward:
        scale: 0.25
  policy_kwargs: "dict(net_arch=[])"
  learning_rate: lin_0.001
  buffer_size: 60000
  learning_starts: 1000
  batch_size: 1024
  train_freq: 4
  gradient_steps: 1
  target_update_interval: 250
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

# Géron's MDP: a linear Q on the one-hot state is a table. Rewards reach ±50 (q* up to 54):
# trained on rewards x 0.02 (Q̂ divided back before judging); unscaled, Q̂ overestimates by 70.
# Tuned at γ = 0.95 (--gamma 0.95, or env_kwargs gamma = 0.95 with this gamma replaced:
# sweeps/deep.toml), where the optimum goes through the fire in s1 (Q* 1.1798 against
# 1.1208 for staying put): at a fixed point s1 ranks its actions right once Q̂(s1, a2) > 0
# (staying is worth γ max Q̂(s1)), so what matters is fitting each target network closely:
# 256 samples a batch, one gradient step every 4 env steps, the target copied every 100 of
# them, the step size annealed from 0.01 to 0 over 60k steps. Measured, seeds 0-4, γ = 0.95:
# optimal at 60k in 5 of 5, held from 57.6k, 56.4k, 54k, 55.2k, 58.8k (as the step size
# nears 0); γ = 0.9: 5 of 5, from 0, 1.2k, 1.2k, 1.2k, 0 (the untrained table ranks s0
# and s1 right by chance in seeds 0 and 4). Q̂ overestimates everywhere (V̂(s2) 56-59 for
# 53.9).
# The same at 40k steps: 4 of 5 at γ = 0.95 (from 35.2k, 31.2k, 39.2k, 24k; seed 3 stays
# put in s1), 5 of 5 at 0.9. The entry before (10k steps, batch 64, a gradient step per env
# step, target every 100, lin_0.02): 3 of 5 at γ = 0.95 (from 9.2k-10k of 10k), 5 of 5 at
# 0.9 (4k-7.2k). Not better at γ = 0.95 (10k steps on seeds 0 and 4, the old entry's
# failures, unless noted): 20k steps (seed 0 fails), target every 50 with batch 128 and
# lin_0.03 (0 of 2), 3-step returns (0 of 2: Q̂(s1, a2) -1.2 and -2.1), Polyak targets
# (tau 0.01 every step) with batch 256 (0 of 2), uniformly random behaviour with batch 256
# (1 of 2), batch 256 alone (1 of 2), SGD at lin_1.0 (seeds 0-4: 3 of 5). SB3's defaults
# (60k steps, unscaled rewards): 5 of 5 at γ = 0.95, from 31.2k-32.4k, but for the wrong
# reason: they overestimate by ~20 (Q̂(s1, a2) 20 for 1.18, V̂(s2) 70-81 for 53.9), and the
# same overestimation sends all 5 through the fire at γ = 0.9 (0 of 5; Q̂(s1, a2) 12.5 for
# -4.88). At the old 10k budget they were 0 of 5 at γ = 0.95, 5 of 5 at 0.9.
RLBasics/ThreeStateMDP-v0:
  n_timesteps: !!float 60000
  policy: 'MlpPolicy'
  gamma: 0.9
  env_wrapper:
    - baselines.wrappers.ScaleReward:
        scale: 0.02
  policy_kwargs: "dict(net_arch=[])"
  learning_rate: lin_0.01
  buffer_size: 60000
  learning_starts: 500
  batch_size: 256
  train_freq: 4
  gradient_steps: 1
  target_update_interval: 400
  exploration_fraction: 0.5
  exploration_final_eps: 0.2

# Tic-tac-toe against the random opponent, γ = 1: a table of Q (net_arch=[]) learned by
# Adam, ε-greedy from 1 to 0.05 over the first half; the step size annealed from 0.005, a
# gradient step every 16 env steps on 512 samples, the target copied every 2000. The root
# choice is the hard part: a corner is worth 191/192 = 0.99479, the centre 95/96 (a gap of
# 0.0052), and the root's values are estimated from the opponent's replies after each
# opening, so they need many games there. Issue 20 (seeds 0-4): at 400k steps 4 of 5 hold
# the exact optimum (greedy P(win) 191/192, an optimal move in every position its own play
# reaches) from 376k, 376k, 360k, 384k; seed 1 ends at 381/384 (a corner, one reply wrong).
# At 200k: 3 of 5 (seeds 1, 2, 4 from 164k, 196k, 192k; seeds 0 and 3 open in the centre,
# 95/96). Not better at 200k: batch 512 every 4 steps with lin_0.01 (seed 0 only, 14 min),
# batch 128 with lin_0.005 (1 of 2), the same with final ε 0.1 (seed 1 fails), exploring
# starts half the time (seeds 0 and 3: 95/96 and 381/384). SB3's defaults (seed 0, 200k):
# 0.966.
RLBasics/TicTacToe-v0:
  n_timesteps: !!float 400000
  policy: 'MlpPolicy'
  gamma: 1.0
  policy_kwargs: "dict(net_arch=[])"
  learning_rate: lin_0.005
  buffer_size: 400000
  learning_starts: 1000
  batch_size: 512
  train_freq: 16
  gradient_steps: 1
  target_update_interval: 2000
  exploration_fraction: 0.5
  exploration_final_eps: 0.05
