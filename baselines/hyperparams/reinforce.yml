# Géron's REINFORCE (deck 002; compare --algo reinforce), by env id. An env without an
# entry gets Géron's values: n_iterations 150, n_episodes_per_update 10, n_max_steps 200,
# learning_rate 0.01 (Nadam), hidden_units 5, activation relu, init keras, and on an env
# without an exact truth gamma 0.95. On an env with one, the discount is the env's own
# (--gamma to judge under another): no gamma in those entries. The budget (n_timesteps)
# defaults to the most the updates can take (150 x 10 x 200 = 300,000 steps); a run ends
# after n_iterations updates or on the first update past the budget. Measured against the
# exact optimum: docs/guides/reinforce.md.

# The deck's run, spelled out.
CartPole-v1:
  n_iterations: 150
  n_episodes_per_update: 10
  n_max_steps: 200
  gamma: 0.95
  learning_rate: 0.01
  hidden_units: 5
  activation: relu
  init: keras

# Géron's values reach the exact optimal policy's greedy choice in every state (seeds 0-4)
# but leave the stochastic policy short of the 1% the verdict asks: normalised score 0.9897,
# 0.9847, 0.9793, 0.8651, 0.9801 after 150 updates (seeds 0-4). Step size 0.03: optimal in
# 4 of 5 within 100 updates (from 44k, 48k, 48k, -, 76k steps; seed 3 still 0.977 after 150
# updates). Step size 0.05: optimal in 5 of 5, from 28k, 28k, 28k, 56k, 44k steps.
RLBasics/RecyclingRobot-v0:
  n_iterations: 100
  learning_rate: 0.05
