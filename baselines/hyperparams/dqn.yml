# rl-zoo3 format. gamma is each env's textbook discount (the exact truth uses it).
RLBasics/GridWorld-v0:
  n_timesteps: !!float 5e4
  policy: 'MlpPolicy'
  gamma: 0.9
  learning_rate: !!float 1e-3
  buffer_size: 50000
  learning_starts: 1000
  batch_size: 64
  train_freq: 1
  gradient_steps: 1
  target_update_interval: 500
  exploration_fraction: 0.5
  exploration_final_eps: 0.1
  policy_kwargs: "dict(net_arch=[64, 64])"
