# rl-zoo3 format. gamma is each env's textbook discount (the exact truth uses it).
RLBasics/RecyclingRobot-v0:
  n_timesteps: !!float 5e4
  policy: 'MlpPolicy'
  gamma: 0.9
  n_envs: 8
  n_steps: 128
  batch_size: 256
  n_epochs: 10
  learning_rate: !!float 3e-4
